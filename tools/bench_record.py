"""Per-step cost of recording the trace row in a real run.

Runs a scenario for a short simulated time and times, at every control step, the
loop's recording (``ControlLoop._record``: gathering the values and filling the
row) and the hand-over of the row to the writer (``TraceWriter.append``). The
rest of the step (model, QP, simulator) is not counted. With ``--replay N`` the
last step's recording is then repeated N times on the final state: the same work
without the step-to-step noise of a shared machine.

    uv run python tools/bench_record.py [scenarios/walk_flat.toml] [--duration 1.0] [--replay 3000]

Prints one JSON document on stdout. Not a test: figures depend on the machine.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from lqpscen import spec  # noqa: E402
from lqpscen.control.loop import ControlLoop  # noqa: E402
from lqpscen.control.result import RunOptions  # noqa: E402
from lqpscen.control.run import run_scenario  # noqa: E402
from lqpscen.trace.writer import TraceWriter  # noqa: E402


def timed(
    fn: Callable[..., Any], into: list[float], last: list[Any] | None = None
) -> Callable[..., Any]:
    """``fn`` that appends each call's wall time (µs) to ``into`` and, with ``last``,
    keeps the last call's arguments."""

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        if last is not None:
            last[:] = [args, kwargs]
        t0 = time.perf_counter()
        out = fn(*args, **kwargs)
        into.append((time.perf_counter() - t0) * 1e6)
        return out

    return wrapper


def _stats(us: list[float]) -> dict[str, float]:
    a = np.asarray(us)
    return {
        "median_us": round(float(np.median(a)), 2),
        "p10_us": round(float(np.percentile(a, 10)), 2),
        "p95_us": round(float(np.percentile(a, 95)), 2),
        "steps": len(us),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", nargs="?", default="scenarios/walk_flat.toml")
    parser.add_argument("--duration", type=float, default=1.0)
    parser.add_argument("--replay", type=int, default=0)
    args = parser.parse_args()
    record: list[float] = []
    append: list[float] = []
    last: list[Any] = []
    original = ControlLoop._record
    ControlLoop._record = timed(original, record, last)  # type: ignore[method-assign]
    TraceWriter.append = timed(TraceWriter.append, append)  # type: ignore[method-assign]
    with tempfile.TemporaryDirectory() as tmp:
        run_scenario(
            spec.load(Path(args.scenario)),
            Path(tmp) / "run",
            options=RunOptions(duration=args.duration),
            recording=False,
            plots=False,
        )
    total = [r + a for r, a in zip(record, append, strict=True)]
    report: dict[str, Any] = {
        "scenario": args.scenario,
        "record": _stats(record),
        "append": _stats(append),
        "record_plus_append": _stats(total),
    }
    if args.replay:
        replay: list[float] = []
        step_args, step_kwargs = last
        for _ in range(args.replay):
            t0 = time.perf_counter()
            original(*step_args, **step_kwargs)
            replay.append((time.perf_counter() - t0) * 1e6)
        report["record_replayed"] = _stats(replay)
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
