"""DART's step on a real run, replayed open loop: what it costs and what changes it.

A run's simulator sees only its torques: the trace's ``tau/*`` (float64, exact) held over
each control period reproduce the run's states bit for bit when applied to the same
simulator from the same initial state (checked here against the trace's ``q/*`` and
``base/*``). This tool runs the scenario once (recording off; or reads ``--run DIR``),
then replays its torques through :func:`lqpscen.control.run.make_simulator` — the run's
own simulator — once per variant, timing per control step the Python around DART
(``state()``, the ideal actuation's ``command`` → ``set_torques``) and per substep ``World.step``; with ``--collision`` a
separate pass also times ``World.checkCollision`` alone after every substep, and counts
the contacts; ``world_step_by_contacts`` bins ``World.step``'s times by the number of
contacts its substep reported. Each variant's states are compared with the baseline replay's: bit-identical,
or the largest difference of the joint positions (rad) and base position (m).

Variants (``--variants``, comma-separated; each changes one thing from the run's
simulator): ``baseline``; ``immobile`` (the ground's and the fixed objects' skeletons
marked immobile); ``no_split_impulse``; ``pgs`` (DART's PGS boxed-LCP solver instead of
Dantzig); ``dantzig_only`` (Dantzig without the PGS fallback); ``fcl``, ``bullet``,
``dart`` (another collision detector).

    uv run python tools/bench_dart_step.py [scenarios/walk.toml] [--duration 8] [--run DIR]
        [--variants baseline,immobile] [--rounds 2] [--collision]

Scenarios with pushes, grasps or non-ideal actuation are refused (their simulator gets
more than torques). Prints one JSON document; not a test (figures depend on the machine).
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

import dartpy as dart  # noqa: E402
import numpy as np  # noqa: E402

from lqpscen import api  # noqa: E402
from lqpscen.control.realism import make_actuation  # noqa: E402
from lqpscen.control.run import compile_scenario, make_simulator  # noqa: E402
from lqpscen.sim.dartsim import DartSimulator  # noqa: E402
from lqpscen.spec import models as sm  # noqa: E402
from lqpscen.spec.pushes import scenario_pushes  # noqa: E402
from lqpscen.trace.reader import Trace  # noqa: E402

FloatArray = np.ndarray
_FAR = 1e3  # m or rad: a replay beyond this has diverged


def _immobile(sim: DartSimulator) -> None:
    world = sim.world
    for i in range(world.getNumSkeletons()):
        skel = world.getSkeleton(i)
        if skel.getNumDofs() == 0:
            skel.setMobile(False)


def _no_split_impulse(sim: DartSimulator) -> None:
    sim.world.getConstraintSolver().setSplitImpulseEnabled(False)


def _pgs_alone(sim: DartSimulator) -> None:
    # dartpy constructs neither solver: the PGS is the world's fallback, made primary
    solver = sim.world.getConstraintSolver()
    pgs = solver.getSecondaryBoxedLcpSolver()
    solver.setSecondaryBoxedLcpSolver(None)
    solver.setBoxedLcpSolver(pgs)


def _dantzig_only(sim: DartSimulator) -> None:
    sim.world.getConstraintSolver().setSecondaryBoxedLcpSolver(None)


def _detector(kind: str) -> Callable[[DartSimulator], None]:
    def apply(sim: DartSimulator) -> None:
        make = {
            "fcl": dart.collision.FCLCollisionDetector,
            "bullet": dart.collision.BulletCollisionDetector,
            "dart": dart.collision.DARTCollisionDetector,
        }
        sim.world.getConstraintSolver().setCollisionDetector(make[kind]())

    return apply


VARIANTS: dict[str, Callable[[DartSimulator], None] | None] = {
    "baseline": None,
    "immobile": _immobile,
    "no_split_impulse": _no_split_impulse,
    "pgs": _pgs_alone,
    "dantzig_only": _dantzig_only,
    "fcl": _detector("fcl"),
    "bullet": _detector("bullet"),
    "dart": _detector("dart"),
}


def _stats(us: list[float]) -> dict[str, float]:
    a = np.asarray(us)
    return {
        "median_us": round(float(np.median(a)), 2),
        "p10_us": round(float(np.percentile(a, 10)), 2),
        "p95_us": round(float(np.percentile(a, 95)), 2),
        "calls": int(a.size),
    }


def _by_contacts(us: list[float], contacts: list[int], width: int = 10) -> list[dict[str, Any]]:
    """``World.step``'s times binned by the number of contacts its substep reported
    (bins ``width`` wide): the step's cost against the contact count."""
    t = np.asarray(us)
    n = np.asarray(contacts[: len(t)])
    rows: list[dict[str, Any]] = []
    for lo in range(0, int(n.max(initial=0)) + 1, width):
        sel = (n >= lo) & (n < lo + width)
        if sel.any():
            rows.append(
                {
                    "contacts": f"{lo}-{lo + width - 1}",
                    "substeps": int(sel.sum()),
                    "median_us": round(float(np.median(t[sel])), 2),
                    "p10_us": round(float(np.percentile(t[sel], 10)), 2),
                }
            )
    return rows


def torques_of(trace: Trace, joints: list[str]) -> FloatArray:
    return np.column_stack([trace.array(f"tau/{j}") for j in joints])


def replay(
    scenario: sm.Scenario,
    taus: FloatArray,
    variant: str,
    *,
    collision: bool = False,
) -> dict[str, Any]:
    """Apply ``taus`` (steps × na) to the run's simulator with ``variant``; times and states."""
    program = compile_scenario(scenario)
    robot = program.robot
    sim = make_simulator(scenario, robot)
    try:
        change = VARIANTS[variant]
        if change is not None:
            change(sim)
        sim.reset(program.initial_state)
        actuation = make_actuation(program, sim)  # ideal: τ clamped at the limits, held
        world = sim.world
        n = program.substeps
        states_us: list[float] = []
        torques_us: list[float] = []
        world_us: list[float] = []
        collide_us: list[float] = []
        contacts: list[int] = []
        qs = np.empty((len(taus), robot.model.nq))
        vs = np.empty((len(taus), robot.model.nv))
        option = world.getConstraintSolver().getCollisionOption()
        skeleton = sim.robot_skeleton
        diverged: float | None = None
        clock = time.perf_counter
        for k, tau in enumerate(taus):
            t0 = clock()
            state = sim.state()
            t1 = clock()
            t2 = clock()
            actuation.command(tau, None)
            t3 = clock()
            states_us.append((t1 - t0) * 1e6)
            torques_us.append((t3 - t2) * 1e6)
            qs[k], vs[k] = state.q, state.v
            for j in range(n):
                t4 = clock()
                world.step(False)
                world_us.append((clock() - t4) * 1e6)
                if collision:
                    result = dart.collision.CollisionResult()
                    t5 = clock()
                    world.checkCollision(option, result)
                    collide_us.append((clock() - t5) * 1e6)
                    contacts.append(result.getNumContacts())
                else:
                    contacts.append(world.getLastCollisionResult().getNumContacts())
                # a variant whose physics departs from the run's may throw the robot away
                # open loop; ODE aborts the process on a body beyond its range
                positions = skeleton.getPositions()
                if not np.all(np.abs(positions) < _FAR):
                    diverged = (k * n + j + 1) * sim.time_step
                    break
            if diverged is not None:
                qs, vs = qs[:k], vs[:k]
                break
        out: dict[str, Any] = {
            "state": _stats(states_us),
            "command_set_torques": _stats(torques_us),
            "world_step": _stats(world_us),
            "contacts": {
                "median": float(np.median(contacts)),
                "max": int(np.max(contacts)),
                "mean": round(float(np.mean(contacts)), 2),
            },
            "world_step_by_contacts": _by_contacts(world_us, contacts),
        }
        if collision:
            out["check_collision"] = _stats(collide_us)
        if diverged is not None:
            out["diverged_at_s"] = round(diverged, 4)
        return {"times": out, "q": qs, "v": vs}
    finally:
        sim.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", nargs="?", default="scenarios/walk.toml")
    parser.add_argument("--duration", type=float, default=None)
    parser.add_argument("--run", type=Path, default=None, help="a run directory of it")
    parser.add_argument("--variants", default="baseline")
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--collision", action="store_true", help="time checkCollision too")
    args = parser.parse_args()
    scenario = api.validate(args.scenario)
    if scenario_pushes(scenario) or any(ev.grasp or ev.release for ev in scenario.events):
        raise SystemExit(f"{args.scenario}: pushes or grasps act on the simulator; not replayable")
    if not scenario.actuation.is_ideal:
        raise SystemExit(f"{args.scenario}: non-ideal actuation; not replayable")
    variants = [v.strip() for v in args.variants.split(",") if v.strip()]
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        raise SystemExit(f"unknown variant(s) {unknown}; valid: {', '.join(VARIANTS)}")
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = args.run
        if run_dir is None:
            run_dir = Path(tmp) / "run"
            api.run(scenario, run_dir, duration=args.duration)
        trace = Trace.load(run_dir / "trace.parquet")
    joints = trace.joints
    taus = torques_of(trace, joints)
    if args.duration is not None:
        taus = taus[: int(round(args.duration / scenario.controller.dt))]
    reference: dict[str, Any] | None = None
    results: dict[str, Any] = {}
    for r in range(args.rounds):
        for v in variants if r % 2 == 0 else variants[::-1]:
            got = replay(scenario, taus, v, collision=args.collision)
            if reference is None or v == "baseline":
                if reference is None and v != "baseline":
                    reference = replay(scenario, taus, "baseline")
                elif reference is None:
                    reference = got
            entry = results.setdefault(v, {"rounds": []})
            entry["rounds"].append(got["times"])
            m = min(len(got["q"]), len(reference["q"]))  # a diverged replay is shorter
            dq = np.abs(got["q"][:m] - reference["q"][:m])
            dv = np.abs(got["v"][:m] - reference["v"][:m])
            entry["identical_to_baseline"] = bool(
                len(got["q"]) == len(reference["q"])
                and np.array_equal(got["q"], reference["q"])
                and np.array_equal(got["v"], reference["v"])
            )
            differs = np.flatnonzero((dq.max(axis=1) > 0) | (dv.max(axis=1) > 0))
            entry["first_difference_s"] = (
                None if differs.size == 0 else round(float(differs[0]) * scenario.controller.dt, 4)
            )
            entry["max_dq_joints_rad"] = float(dq[:, 7:].max())
            entry["max_dq_base_m"] = float(dq[:, :3].max())
            entry["max_dv_joints_rad_s"] = float(dv[:, 6:].max())
    # the baseline replay against the run itself (are the trace's states reproduced?)
    ref_q = reference["q"] if reference is not None else None
    run_check: dict[str, Any] = {}
    if ref_q is not None:
        q_trace = np.column_stack([trace.array(f"q/{j}") for j in joints])
        base = np.column_stack([trace.array(f"base/{a}") for a in ("x", "y", "z")])
        n = min(len(q_trace), len(ref_q))
        run_check = {
            "steps": n,
            "joints_identical": bool(np.array_equal(q_trace[:n], ref_q[:n, 7:])),
            "base_identical": bool(np.array_equal(base[:n], ref_q[:n, :3])),
            "max_dq_joints_rad": float(np.abs(q_trace[:n] - ref_q[:n, 7:]).max()),
        }
    print(
        json.dumps(
            {
                "scenario": args.scenario,
                "steps": len(taus),
                "load_1min": round(os.getloadavg()[0], 2),
                "replay_vs_run": run_check,
                "variants": results,
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
