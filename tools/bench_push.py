"""Per-step cost of pushes, unused and used.

Runs ``scenarios/stand.toml`` (no push) and the same scenario with two pushes acting
during the whole run (a force at the base and a body-axes force and torque on the
chest), and times at every control step what pushes add: the loop's trace values
(``ControlLoop._push_values``) and, per integration step, the simulator's wrench update
(``DartSimulator._apply_pushes``); and the simulator's whole ``step`` for comparison.
Without pushes neither function is called: what remains is a test of an empty
container per control step.

    uv run python tools/bench_push.py [--duration 0.5]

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
from lqpscen.sim.dartsim import DartSimulator  # noqa: E402
from lqpscen.spec import models as sm  # noqa: E402


def timed(fn: Callable[..., Any], into: list[float]) -> Callable[..., Any]:
    """``fn`` that appends each call's wall time (µs) to ``into``."""

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        out = fn(*args, **kwargs)
        into.append((time.perf_counter() - t0) * 1e6)
        return out

    return wrapper


def _stats(us: list[float]) -> dict[str, float]:
    if not us:
        return {"calls": 0}
    a = np.asarray(us)
    return {
        "median_us": round(float(np.median(a)), 2),
        "p95_us": round(float(np.percentile(a, 95)), 2),
        "calls": len(us),
    }


def measure(scenario: sm.Scenario, duration: float) -> dict[str, Any]:
    values: list[float] = []
    apply: list[float] = []
    steps: list[float] = []
    saved = (ControlLoop._push_values, DartSimulator._apply_pushes, DartSimulator.step)
    ControlLoop._push_values = timed(saved[0], values)  # type: ignore[method-assign]
    DartSimulator._apply_pushes = timed(saved[1], apply)  # type: ignore[method-assign]
    DartSimulator.step = timed(saved[2], steps)  # type: ignore[method-assign]
    try:
        with tempfile.TemporaryDirectory() as tmp:
            out = run_scenario(
                scenario,
                Path(tmp) / "run",
                options=RunOptions(duration=duration),
                recording=False,
                plots=False,
            )
    finally:
        ControlLoop._push_values, DartSimulator._apply_pushes, DartSimulator.step = saved  # type: ignore[method-assign]
    return {
        "status": out.result.status,
        "push_values (per control step)": _stats(values),
        "apply_pushes (per integration step)": _stats(apply),
        "simulator step (per control step)": _stats(steps),
        "control step_ms median": float(np.median(out.result.step_ms)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=0.5)
    args = parser.parse_args()
    stand = spec.load(Path("scenarios/stand.toml"))
    pushed = stand.model_copy(deep=True)
    pushed.events.append(
        sm.Event(
            name="bench",
            at=0.0,
            push=[
                sm.Push(
                    name="base", body="root_link", force=[0.0, 5.0, 0.0], duration=args.duration
                ),
                sm.Push(
                    name="chest",
                    body="chest",
                    force=[2.0, 0.0, 0.0],
                    torque=[0.0, 0.0, 0.5],
                    point=[0.0, 0.05, 0.0],
                    frame="body",
                    duration=args.duration,
                    profile="half_sine",
                ),
            ],
        )
    )
    report = {
        "unused (stand.toml)": measure(stand, args.duration),
        "used (two pushes acting at every step)": measure(pushed, args.duration),
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
