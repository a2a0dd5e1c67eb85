"""Per-step cost of the loop's own work: reading the contacts, observing, recording.

Runs a scenario for a short simulated time (the loop's ``timing.split_ms`` of that run
is printed too), then, on the last step's state, times in one process and
alternating, round after round:

- ``contacts``: ``DartSimulator.contacts()`` (DART's contacts read once into a
  ContactSet) against ``per_sample_contacts`` below — the reading it replaced, one
  ContactSample with its own array copies per DART contact;
- ``observe``: ``ControlLoop._observe`` against ``per_sample_observe`` (the measured
  normal forces summed sample by sample, contact by contact);
- ``record``: ``ControlLoop._record`` and ``TraceRecorder.commit`` against
  ``per_sample_record`` (the row's values gathered per sample, per frame and per
  contact in Python lists, the recorder fed lists) and the same commit.

The ``per_sample_*`` functions are the code of the loop before the trace row was
built from arrays, kept here as the reference; they produce the same numbers
(``tests/control/test_row.py`` checks it on real steps). Alternating in one process
makes the ratios comparable on a loaded machine; the 10th percentile (``p10``) is
the figure least disturbed by other processes.

    uv run python tools/bench_record.py [scenarios/walk.toml] [--duration 3.0] [--rounds 30] [--repeat 200]

Prints one JSON document on stdout. Not a test: figures depend on the machine.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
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
from lqpscen.sim.world import GROUND_NAME, ContactSample  # noqa: E402
from lqpscen.tasks import Observation  # noqa: E402
from lqpscen.trace.writer import TraceWriter  # noqa: E402
from lqpscen.walk.support import zmp_from_point_forces  # noqa: E402


# ------------------------------------------------------------------ the reference path
def per_sample_contacts(sim: Any) -> list[ContactSample]:
    """DART's contacts as one ContactSample each, with array copies (the reading the
    contact set replaced)."""
    samples = []
    for contact in sim.world.getLastCollisionResult().getContacts():
        first, second = contact.collisionObject1, contact.collisionObject2
        a, b = sim._label(first), sim._label(second)
        names = sim._names
        if a[1] >= b[1]:
            samples.append(
                ContactSample(
                    names[a[0]], names[b[0]], np.array(contact.point), np.array(contact.force)
                )
            )
        else:
            samples.append(
                ContactSample(
                    names[b[0]], names[a[0]], np.array(contact.point), -np.array(contact.force)
                )
            )
    return samples


def per_sample_observe(loop: ControlLoop, contacts: list[ContactSample]) -> Observation:
    bodies = {n: c.body for n, c in loop.program.contacts.items()}
    fz = dict.fromkeys(bodies, 0.0)
    for c in contacts:
        for name, body in bodies.items():
            if c.body == body:
                fz[name] += float(c.force[2])
    return Observation(objects={}, contact_fz=fz)


def _points(loop: ControlLoop, frame: str, offsets: np.ndarray) -> np.ndarray:
    pose = loop.robot.frame_pose(frame)
    if len(offsets) == 1 and not offsets.any():
        return pose.translation.reshape(1, 3)
    return pose.translation + offsets @ pose.rotation.T


def per_sample_record(
    loop: ControlLoop,
    t: float,
    state: Any,
    tau: Any,
    solution: Any,
    command: Any,
    contacts: list[ContactSample],
    status: int,
) -> None:
    robot, program = loop.robot, loop.program
    schema = loop.recorder.schema
    observation = program.observation
    ground = [c for c in contacts if c.other == GROUND_NAME]
    zmp = (
        zmp_from_point_forces([c.point for c in ground], [c.force for c in ground], loop._ground)
        if ground
        else None
    )
    task_error: list[float] = []
    task_weight: list[float] = []
    task_level: list[int] = []
    for task in command.tasks.values():
        term = task.term
        if term is None:
            task_error.append(math.nan)
        else:
            e = term.error.ravel(order="K")
            task_error.append(math.sqrt(e.dot(e)))
        task_weight.append(task.weight)
        task_level.append(task.level)
    sim_force = {c.body: np.zeros(3) for c in program.contacts.values()}
    for c in contacts:
        f = sim_force.get(c.body)
        if f is not None:
            f += c.force
    cslots = program.contacts.values()
    points = [_points(loop, c.spec.frame, c.spec.points) for c in cslots]
    # the slip watch's centres, as the old code computed them (their cost is the point)
    _centres = {n: p.mean(axis=0) for n, p in zip(program.contacts, points, strict=True)}
    loop.checks.watch(t, command.contacts, dict(zip(program.contacts, points, strict=True)))
    contact_forces = solution.contact_forces if solution is not None else {}
    no_force = np.full(3, np.nan)
    loop.recorder.record(
        t,
        q=robot.joint_positions(state),
        v=robot.joint_velocities(state),
        tau=tau,
        base=(state.q[:3], state.q[3:7]) if robot.floating_base else loop._fixed_base,
        com=robot.com(),
        zmp=zmp,
        task_error=task_error,
        task_weight=task_weight,
        task_level=task_level,
        frames=[robot.frame_pose(f).translation for f in schema.frames],
        objects=[observation.objects[o][:2] for o in schema.objects],
        contact_active=[1.0 if cmd.active else 0.0 for cmd in command.contacts.values()],
        contact_fz=[observation.contact_fz.get(n, 0.0) for n in program.contacts],
        contact_points=points,
        qp_force=[
            contact_forces[n].sum(axis=0) if n in contact_forces else no_force
            for n in program.contacts
        ],
        sim_force=[sim_force[c.body] for c in cslots],
        closure_force=[
            solution.closure_forces[n][:3]
            if solution is not None and command.closures[n].active
            else np.zeros(3)
            for n in schema.closures
        ],
        push=loop._push_values(t) if loop._push_at else None,
        status=status,
        iterations=solution.iterations if solution is not None else None,
        solve_ms=solution.solve_ms if solution is not None else None,
    )


# ------------------------------------------------------------------ timing
def _stats(us: list[float]) -> dict[str, float]:
    a = np.asarray(us)
    return {
        "median_us": round(float(np.median(a)), 2),
        "p10_us": round(float(np.percentile(a, 10)), 2),
        "p90_us": round(float(np.percentile(a, 90)), 2),
        "rounds": len(us),
    }


def _per_call(fn: Callable[[], object], repeat: int) -> float:
    t0 = time.perf_counter()
    for _ in range(repeat):
        fn()
    return (time.perf_counter() - t0) / repeat * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", nargs="?", default="scenarios/walk.toml")
    parser.add_argument("--duration", type=float, default=3.0)
    parser.add_argument("--rounds", type=int, default=30, help="alternations of old and new")
    parser.add_argument("--repeat", type=int, default=200, help="calls per timing")
    args = parser.parse_args()
    captured: dict[str, Any] = {}
    record = ControlLoop._record

    def keep(loop: ControlLoop, *step: Any) -> None:
        captured["loop"], captured["step"] = loop, step
        record(loop, *step)

    ControlLoop._record = keep  # type: ignore[method-assign]
    close = DartSimulator.close
    DartSimulator.close = lambda self: None  # type: ignore[method-assign]  # kept for the replays
    with tempfile.TemporaryDirectory() as tmp:
        out = run_scenario(
            spec.load(Path(args.scenario)),
            Path(tmp) / "run",
            options=RunOptions(duration=args.duration),
            recording=False,
            plots=False,
        )
        ControlLoop._record = record  # type: ignore[method-assign]
        DartSimulator.close = close  # type: ignore[method-assign]
        loop: ControlLoop = captured["loop"]
        t, state, tau, solution, command, _, status = captured["step"]
        sim = loop.sim
        contact_set = sim.contacts()  # those of the last step
        samples = list(contact_set)
        loop.robot.update(state)
        # the run's writer is closed: a fresh one, without a journal, takes the rows
        loop.recorder.writer = TraceWriter(loop.recorder.schema.columns, {})
        commit = loop.recorder.commit

        # each replayed step one control period later, so that the slip watch's window
        # slides as in a run (at a fixed time it would only grow)
        clock = iter(range(1, 1 << 62))
        dt = loop.program.settings.dt

        def later() -> float:
            return float(t + next(clock) * dt)

        pairs: dict[str, tuple[Callable[[], object], Callable[[], object]]] = {
            "contacts": (lambda: per_sample_contacts(sim), sim.contacts),
            "observe": (
                lambda: per_sample_observe(loop, samples),
                lambda: loop._observe(contact_set),
            ),
            "record": (
                lambda: (
                    per_sample_record(
                        loop, later(), state, tau, solution, command, samples, status
                    ),
                    commit(1.0),
                ),
                lambda: (
                    loop._record(later(), state, tau, solution, command, contact_set, status),
                    commit(1.0),
                ),
            ),
        }
        times: dict[str, dict[str, list[float]]] = {k: {"before": [], "after": []} for k in pairs}
        for r in range(args.rounds):
            for name, (before, after) in pairs.items():
                order = (("before", before), ("after", after))
                for label, fn in order if r % 2 == 0 else order[::-1]:
                    times[name][label].append(_per_call(fn, args.repeat))
        sim.close()
    report: dict[str, Any] = {
        "scenario": args.scenario,
        "duration_s": args.duration,
        "load_average": os.getloadavg()[0],
        "contact_samples": len(samples),
        "run_split_ms": {k: round(v["median"], 4) for k, v in out.result.split_ms.items()},
    }
    for name, both in times.items():
        before, after = _stats(both["before"]), _stats(both["after"])
        report[name] = {
            "before": before,
            "after": after,
            "ratio_median": round(after["median_us"] / before["median_us"], 3),
            "ratio_p10": round(after["p10_us"] / before["p10_us"], 3),
        }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
