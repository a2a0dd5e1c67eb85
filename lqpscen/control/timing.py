"""Where a run's control steps spend their wall time (``summary.json``'s
``timing.split_ms``).

Each control step is cut into consecutive parts by ``perf_counter_ns`` marks
(about 0.1 µs each, so timing every step costs nothing measurable):

- ``model``: the controller's model updated at the measured state (``Robot.update``
  and the observation of held objects);
- ``tasks``: the events, the behaviours and the task terms (eq. 11) of the program;
- ``assembly``: the QP levels built from the terms and the constraints (eqs. 1–8),
  and the solution read back;
- ``solve``: the solver itself (screening and PIQP), every level;
- ``simulation``: reading the simulator's state and contacts, setting the torques
  and stepping it;
- ``recording``: the trace row (values, then its commit);
- ``other``: the rest of the step (failure checks, events to the trace writer).

The marks go into one preallocated int64 array, one row per step; the medians and
95th percentiles are computed once, at the end.
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

#: the parts of a step, in the order of the summary
PARTS = ("model", "tasks", "assembly", "solve", "simulation", "recording", "other")
_INDEX = {name: i for i, name in enumerate(PARTS)}


class StepTimes:
    """Nanoseconds per part (:data:`PARTS`) for up to ``capacity`` steps."""

    def __init__(self, capacity: int) -> None:
        self._ns: NDArray[np.int64] = np.zeros((max(capacity, 0), len(PARTS)), dtype=np.int64)
        self._row: NDArray[np.int64] = np.zeros(len(PARTS), dtype=np.int64)
        self.steps = 0
        self._last = time.perf_counter_ns()

    def start(self) -> None:
        """Begin a step: the following :meth:`mark` calls time its parts."""
        self._row[:] = 0
        self._last = time.perf_counter_ns()

    def mark(self, part: str) -> None:
        """Charge the time since the last mark (or :meth:`start`) to ``part``."""
        now = time.perf_counter_ns()
        self._row[_INDEX[part]] += now - self._last
        self._last = now

    def add(self, part: str, ns: int, taken_from: str) -> None:
        """Move ``ns`` of the time charged to ``taken_from`` to ``part`` (a part timed
        inside another, e.g. the solver inside the controller's call)."""
        ns = min(max(int(ns), 0), int(self._row[_INDEX[taken_from]]))
        self._row[_INDEX[part]] += ns
        self._row[_INDEX[taken_from]] -= ns

    def commit(self) -> None:
        """End a step: its row is kept (steps beyond the capacity are dropped)."""
        if self.steps < self._ns.shape[0]:
            self._ns[self.steps] = self._row
            self.steps += 1

    def summary(self) -> dict[str, dict[str, float]]:
        """``{part: {"median": ms, "p95": ms}}`` over the committed steps (NaN if none)."""
        ms = self._ns[: self.steps] * 1e-6
        out: dict[str, dict[str, float]] = {}
        for i, part in enumerate(PARTS):
            if self.steps:
                col = ms[:, i]
                out[part] = {
                    "median": float(np.median(col)),
                    "p95": float(np.percentile(col, 95)),
                }
            else:
                out[part] = {"median": float("nan"), "p95": float("nan")}
        return out
