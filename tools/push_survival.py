"""The largest push a scenario survives, beside the capture-point bound of its stance.

For each scenario and direction, a 0.1 s constant push at the base (``root_link``) is
added at ``--at`` (s) and the run continues for ``--settle`` s; the impulse ``I`` (N·s,
the force is ``I / 0.1`` N) is bisected between one the run survives and one it does
not, to ``--tol`` N·s. *Survives* means the run ends ``ok``: no fall (the base stays
above its fall height), the QP solved, every number finite, and no kept contact without
load for longer than ``--contact-lost`` s (default 0.5 s: a foot may lift for a moment
and come down again, as a pushed robot's does; the scenarios' own check, 0.02 s, is
``--contact-lost 0.02``). Bisection assumes survival is monotonic in the impulse.

The bound (lqpscen/walk/capture.py) is that of the stance at the push instant, read
from an unpushed run's trace: the mass, the CoM and its velocity (ξ = c + ċ/ω), the
contacts carrying load and their points; ``impulsive`` is ``m ω d`` (the issue's
capture-point bound: no controller that keeps its feet survives more with an
instantaneous push), ``finite`` the same bound for a 0.1 s constant push (the ZMP can
already work during the push, so it is higher). Prints one JSON object.

    uv run python tools/push_survival.py [--tol 0.2] \\
        scenarios/stand.toml:1.0 scenarios/walk_flat.toml:2.9:lateral

Each argument is ``SCENARIO[:AT[:DIRECTIONS]]`` (DIRECTIONS: ``lateral``, ``frontal``
or ``lateral,frontal``, the default). Runs are sequential, one thread each.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np  # noqa: E402

from lqpscen import api  # noqa: E402
from lqpscen.control.result import RunOptions  # noqa: E402
from lqpscen.control.run import run_scenario  # noqa: E402
from lqpscen.spec import models as sm  # noqa: E402
from lqpscen.trace.columns import contact_points_of  # noqa: E402
from lqpscen.trace.reader import Trace  # noqa: E402
from lqpscen.walk.capture import push_bound  # noqa: E402

DIRECTIONS = {"lateral": (0.0, 1.0), "frontal": (1.0, 0.0)}  # +y: to the left; +x: forwards
PUSH_DURATION = 0.1  # s
LOADED = 0.02  # share of the total normal force from which a contact supports


CONTACT_LOST = {"time": 0.5}  # s, set from --contact-lost


def _run(scenario: sm.Scenario, duration: float, push: sm.Push | None, at: float) -> Any:
    sc = scenario.model_copy(deep=True)
    if push is not None:
        sc.events.append(sm.Event(name="probe", at=at, push=[push]))
    with tempfile.TemporaryDirectory() as tmp:
        out = run_scenario(
            sc,
            Path(tmp) / "run",
            options=RunOptions(duration=duration, contact_lost_time=CONTACT_LOST["time"]),
            recording=False,
            plots=False,
        )
        trace = Trace.load(out.trace) if push is None else None
    return out.result, trace


def stance_bound(
    scenario: sm.Scenario, at: float, direction: tuple[float, float]
) -> dict[str, Any]:
    """The capture-point bound of the unpushed run's stance at ``at`` (s)."""
    _, trace = _run(scenario, at + 0.05, None, at)
    k = int(np.argmin(np.abs(trace.time - at)))
    dt = float(trace.time[1] - trace.time[0])
    com = np.array([trace.array(f"com/{a}")[k] for a in "xyz"])
    vel = np.array(
        [(trace.array(f"com/{a}")[k + 1] - trace.array(f"com/{a}")[k - 1]) / (2 * dt) for a in "xy"]
    )
    fz = {c: trace.array(f"contact/{c}/fz")[k] for c in contact_points_of(trace.columns)}
    total = sum(max(f, 0.0) for f in fz.values())
    support = [c for c, f in fz.items() if f >= LOADED * total]
    points = np.array(
        [
            [trace.array(f"contact/{c}/p{i}/{a}")[k] for a in "xy"]
            for c in support
            for i in contact_points_of(trace.columns)[c]
        ]
    )
    mass = float(trace.metadata["robot_mass"])
    bound = push_bound(
        mass,
        com,
        scenario.simulation.ground.height,
        points,
        direction,
        duration=PUSH_DURATION,
        gravity=-float(scenario.simulation.gravity[2]),
        com_velocity=vel,
    )
    return {
        "support": support,
        "mass": mass,
        "com_height": bound.com_height,
        "omega": bound.omega,
        "com_velocity": vel.tolist(),
        "distance": bound.distance,
        "impulsive": bound.impulse,
        "finite": bound.finite,
    }


def survives(
    scenario: sm.Scenario,
    at: float,
    settle: float,
    direction: tuple[float, float],
    impulse: float,
    body: str,
) -> tuple[bool, str]:
    force = [impulse / PUSH_DURATION * u for u in (*direction, 0.0)]
    push = sm.Push(body=body, force=force, duration=PUSH_DURATION)
    duration = min(at + settle, scenario.scenario.duration)
    result, _ = _run(scenario, duration, push, at)
    kind = "ok" if result.failure is None else result.failure.kind
    return result.failure is None, kind


def bisect(
    scenario: sm.Scenario,
    at: float,
    settle: float,
    direction: tuple[float, float],
    start: float,
    tol: float,
    body: str,
    log: list[dict[str, Any]],
) -> tuple[float, float | None, str]:
    """(largest impulse survived, smallest failed or None, the failure kind there)."""
    lo, hi, why = 0.0, None, ""
    probe = start
    for _ in range(6):  # find a failing impulse
        ok, kind = survives(scenario, at, settle, direction, probe, body)
        log.append({"impulse": probe, "survived": ok, "outcome": kind})
        if not ok:
            hi, why = probe, kind
            break
        lo, probe = probe, 2.0 * probe
    if hi is None:
        return lo, None, ""
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        ok, kind = survives(scenario, at, settle, direction, mid, body)
        log.append({"impulse": mid, "survived": ok, "outcome": kind})
        if ok:
            lo = mid
        else:
            hi, why = mid, kind
    return lo, hi, why


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("cases", nargs="+", help="SCENARIO[:AT[:DIRECTIONS]]")
    parser.add_argument("--tol", type=float, default=0.2, help="bisection resolution (N·s)")
    parser.add_argument("--settle", type=float, default=2.0, help="run time after the push (s)")
    parser.add_argument("--body", default="root_link", help="the pushed body (a robot frame)")
    parser.add_argument(
        "--contact-lost", type=float, default=0.5, help="longest unloaded kept contact (s)"
    )
    args = parser.parse_args(argv)
    CONTACT_LOST["time"] = args.contact_lost
    table: list[dict[str, Any]] = []
    for case in args.cases:
        parts = case.split(":")
        path = Path(parts[0])
        at = float(parts[1]) if len(parts) > 1 and parts[1] else 1.0
        names = parts[2].split(",") if len(parts) > 2 else list(DIRECTIONS)
        scenario = api.validate(path)
        for name in names:
            direction = DIRECTIONS[name]
            wall = time.perf_counter()
            bound = stance_bound(scenario, at, direction)
            start = max(0.5 * bound["impulsive"], 1.0)
            log: list[dict[str, Any]] = []
            lo, hi, why = bisect(
                scenario, at, args.settle, direction, start, args.tol, args.body, log
            )
            row = {
                "scenario": path.name,
                "direction": name,
                "at": at,
                "body": args.body,
                "contact_lost_time": args.contact_lost,
                "duration": PUSH_DURATION,
                "survived": lo,
                "failed": hi,
                "failure": why,
                "bound": bound,
                "ratio_impulsive": lo / bound["impulsive"] if bound["impulsive"] > 0 else None,
                "ratio_finite": lo / bound["finite"] if bound["finite"] > 0 else None,
                "probes": log,
                "wall_s": time.perf_counter() - wall,
            }
            print(
                f"{path.name} {name}: survives {lo:.2f} N·s (fails at {hi} N·s: {why}); "
                f"capture-point bound {bound['impulsive']:.2f} N·s impulsive, "
                f"{bound['finite']:.2f} N·s for 0.1 s",
                file=sys.stderr,
            )
            table.append(row)
    print(json.dumps(table, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
