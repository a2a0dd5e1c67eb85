"""Ctrl-C and SIGTERM during a run: noted, acted on at a safe point.

While a run holds :func:`stop_on_signals`, SIGINT and SIGTERM only set
:attr:`StopRequest.reason`. The control loop checks it between two control steps
(a step is never cut in half: the trace's last row is a whole step) and ends the run
as ``interrupted``; while the outputs are written, a request skips the plots and the
recording but the trace and ``summary.json`` are finished. A second signal changes
nothing: every phase after it is bounded in time. Off the main thread no handler is
installed (signals are the caller's).
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType


class StopRequest:
    """Why the run was asked to stop (the signal's name), or None."""

    def __init__(self) -> None:
        self.reason: str | None = None


@contextmanager
def stop_on_signals(request: StopRequest | None = None) -> Iterator[StopRequest]:
    """Route SIGINT/SIGTERM to ``request`` (a new one by default) while inside."""
    state = request if request is not None else StopRequest()

    def handler(signum: int, frame: FrameType | None) -> None:
        if state.reason is None:
            state.reason = signal.Signals(signum).name

    try:
        old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    except ValueError:  # not in the main thread
        yield state
        return
    try:
        yield state
    finally:
        for s, h in old.items():
            signal.signal(s, h)
