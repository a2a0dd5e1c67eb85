"""``lqpscen recover RUN``: the trace (and summary) of a run that was killed.

A run killed by SIGKILL, the OOM killer or a power cut leaves ``RUN/trace.journal``
(:mod:`lqpscen.trace.journal`) and no ``trace.parquet``. This command writes the
trace from the journal (:func:`lqpscen.trace.recover.recover_run`) and, unless the run
directory has one already (it is never overwritten), ``summary.json`` with
``status = "failed"`` and ``failure = {"kind": "killed", "time": <the last time
recorded, s>, "message": ...}``; ``steps`` and ``sim_time`` count the recorded steps,
``wall_time`` and ``timing`` come from the trace's ``step_ms`` and ``solver/solve_ms``
columns, and a ``recovered`` object says from what (``{"journal", "rows",
"dropped_bytes"}``).

Exit codes: 0 recovered (or nothing to recover: the run has its trace), 2 nothing
can be recovered (no journal, a journal without its header, a run still writing it,
a trace and a journal that disagree; the message says which).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from lqpscen.commands.app import EXIT_OK, EXIT_USAGE, app

if TYPE_CHECKING:
    from lqpscen.trace.recover import Recovery

#: ``summary.json``'s ``failure.kind`` for a run recovered from its journal.
KILLED = "killed"


def killed_summary(recovery: Recovery) -> dict[str, Any]:
    """The ``summary.json`` of a run recovered from its journal (module docstring)."""
    import numpy as np

    from lqpscen.control.result import Failure, RunResult
    from lqpscen.trace.continuity import continuity_of
    from lqpscen.trace.journal import JOURNAL_FILE

    trace = recovery.trace
    steps = len(trace)
    t = trace.time
    last = float(t[-1]) if steps else 0.0
    try:
        dt = float(trace.metadata["dt"])
    except (KeyError, ValueError):
        dt = float(t[1] - t[0]) if steps > 1 else 0.0

    def finite(column: str) -> list[float]:
        if column not in trace:
            return []
        values = trace.array(column)
        return [float(v) for v in values[np.isfinite(values)]]

    step_ms, solve_ms = finite("step_ms"), finite("solver/solve_ms")
    message = (
        f"the run ended without finishing (killed, out of memory, or a power cut) after "
        f"{steps} recorded steps, the last at t={last:.3f} s; its trace was recovered "
        f"from {JOURNAL_FILE} by `lqpscen recover`"
    )
    result = RunResult(
        scenario=trace.metadata.get("scenario", recovery.run.name),
        status="failed",
        failure=Failure(KILLED, last, message),
        sim_time=steps * dt,
        wall_time=math.fsum(step_ms) / 1e3,
        steps=steps,
        step_ms=step_ms,
        solve_ms=solve_ms,
        continuity=continuity_of(trace).to_dict(),
    )
    summary = result.summary()
    summary["events"] = [dict(e) for e in trace.events]
    summary["recovered"] = {
        "journal": JOURNAL_FILE,
        "rows": recovery.journal_rows,
        "dropped_bytes": recovery.dropped_bytes,
    }
    return summary


@app.command("recover")
def recover_command(
    run: Annotated[
        Path, typer.Argument(help="Run directory of a killed run (with trace.journal).")
    ],
) -> int:
    """Write the trace.parquet (and summary.json) of a killed run from its journal.
    Exit 0 recovered or nothing to recover, 2 nothing can be recovered."""
    from lqpscen.errors import TraceError
    from lqpscen.trace.durable import write_bytes_atomically
    from lqpscen.trace.recover import recover_run

    try:
        recovery = recover_run(run)
    except TraceError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    if recovery.action == "nothing_to_do":
        print(
            f"{recovery.run}: has its {recovery.trace_path.name} and no journal: nothing to recover"
        )
        return EXIT_OK
    if recovery.action == "removed_leftover_journal":
        print(
            f"{recovery.run}: {recovery.trace_path.name} holds every row of the journal "
            f"({recovery.journal_rows}); removed the leftover journal"
        )
        return EXIT_OK
    trace = recovery.trace
    span = f"t = 0 to {trace.time[-1]:.3f} s" if len(trace) else "no steps"
    print(f"{recovery.trace_path}: recovered {len(trace)} rows ({span})")
    if recovery.dropped_bytes:
        print(f"  dropped {recovery.dropped_bytes} bytes at the journal's end: {recovery.stopped}")
    summary_path = recovery.run / "summary.json"
    if summary_path.exists():
        print(f"{summary_path}: kept (the run had written it)")
        return EXIT_OK
    text = json.dumps(killed_summary(recovery), indent=2) + "\n"
    try:
        write_bytes_atomically(summary_path, text.encode("utf-8"), overwrite=False)
    except TraceError:  # written meanwhile by someone else: theirs stays
        print(f"{summary_path}: kept (written meanwhile)")
        return EXIT_OK
    print(f'{summary_path}: status "failed", failure.kind "{KILLED}"')
    return EXIT_OK
