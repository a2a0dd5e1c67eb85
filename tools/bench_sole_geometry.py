"""The simulated feet's collision geometry: what DART's step costs with it, closed loop.

DART's step grows with the number of contact points it reports (three rows of its
boxed LCP per point, each row a unit-impulse pass over the robot's body nodes, twice
per substep with split impulse; docs/performance.md, "Other robots' step"). TALOS's
ankle links collide with a mesh (``ankle_X_collision.stl``: 308 triangles, of which 28
touch the flat bottom of the foot): ODE reports one point per triangle in the ground,
~30 per flat foot, where the iCub's sole box gives 4. This tool runs the scenario
closed loop, in one process, ``--rounds`` times each way in alternating order:

- ``mesh``: the run as it is (the URDF's collision meshes);
- ``sole_box``: each profile foot's collision shape replaced, in the simulator only, by
  a box of the profile's sole (``RobotProfile.soles``: its rectangle, bottom face in
  the sole's plane, 1 cm thick) — ODE then reports 4 points per flat foot.

It prints one JSON document: per run the real-time factor of the loop, the step's
median and its split (``summary.json``'s ``timing``), the DART contacts per substep
at the end of each control step (median, max) and the torque steps and velocity reversals of the continuity check.
The ``sole_box`` variant changes the simulated robot, hence the motion: it measures
what the geometry costs, it is not the scenario's behaviour.

    uv run python tools/bench_sole_geometry.py [scenarios/talos_walk.toml] [--duration 3]
        [--rounds 2] [--keep DIR]

Not a test: figures depend on the machine and its load (printed with each run).
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import dartpy as dart  # noqa: E402
import numpy as np  # noqa: E402

import lqpscen.control.run as control_run  # noqa: E402
from lqpscen import api  # noqa: E402
from lqpscen.model.robot import Robot  # noqa: E402
from lqpscen.sim.dartsim import DartSimulator  # noqa: E402
from lqpscen.spec import models as sm  # noqa: E402

_BOX_HEIGHT = 0.01  # m: the box's thickness above the sole's plane
_MAKE_SIMULATOR = control_run.make_simulator


def _sole_boxes(sim: DartSimulator, robot: Robot) -> int:
    """Replace the collision shape of every body with a profile sole by a box of that
    sole, in ``sim``'s own copy of the robot; the number of bodies changed."""
    soles = robot.profile.soles if robot.profile is not None else {}
    skeleton = sim.robot_skeleton
    changed = 0
    for body_name, sole in soles.items():
        body = skeleton.getBodyNode(body_name)
        if body is None or body.getNumShapeNodes() != 1:
            raise SystemExit(f"{body_name}: expected one collision shape in DART's model")
        node = body.getShapeNode(0)
        node.setShape(dart.dynamics.BoxShape(np.array([sole.length, sole.width, _BOX_HEIGHT])))
        pose = dart.math.Isometry3()
        x, y, z = sole.offset
        pose.set_translation(np.array([x, y, z + 0.5 * _BOX_HEIGHT]))
        node.setRelativeTransform(pose)
        changed += 1
    if changed == 0:
        raise SystemExit("the robot's profile has no soles: nothing to replace")
    return changed


class _Counting:
    """Makes the run's simulator (with the variant's feet) and counts the contact points
    DART reports at the end of each control step (the loop reads them once per step)."""

    def __init__(self, variant: str) -> None:
        self.variant = variant
        self.contacts: list[int] = []

    def make(self, scenario: sm.Scenario, robot: Robot) -> DartSimulator:
        sim = _MAKE_SIMULATOR(scenario, robot)
        if self.variant == "sole_box":
            _sole_boxes(sim, robot)
        read = sim.contacts
        counts = self.contacts

        def counted() -> Any:
            found = read()
            counts.append(len(found))
            return found

        sim.contacts = counted  # type: ignore[method-assign]
        return sim


def one_run(scenario: sm.Scenario, variant: str, duration: float, out: Path) -> dict[str, Any]:
    counting = _Counting(variant)
    control_run.make_simulator = counting.make  # type: ignore[assignment]
    try:
        run = api.run(scenario, out, duration=duration)
    finally:
        control_run.make_simulator = _MAKE_SIMULATOR  # type: ignore[assignment]
    summary = run.summary
    timing = summary["timing"]
    continuity = summary.get("continuity") or {}
    contacts = np.asarray(counting.contacts or [0])
    return {
        "variant": variant,
        "status": summary["status"],
        "load_1min": round(os.getloadavg()[0], 2),
        "real_time_factor": round(float(summary["real_time_factor"]), 3),
        "step_ms_median": round(float(timing["step_ms"]["median"]), 3),
        "split_ms_median": {k: round(float(v["median"]), 3) for k, v in timing["split_ms"].items()},
        "contacts_per_step": {"median": float(np.median(contacts)), "max": int(contacts.max())},
        "torque_step_max_nm": (continuity.get("torque_step") or {}).get("elsewhere", {}).get("max"),
        "velocity_reversal_max_rad_s": (continuity.get("velocity_reversal") or {})
        .get("elsewhere", {})
        .get("max"),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", nargs="?", default="scenarios/talos_walk.toml")
    parser.add_argument("--duration", type=float, default=3.0, help="s simulated per run")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument(
        "--keep", type=Path, default=None, help="keep the run directories under this directory"
    )
    args = parser.parse_args()
    scenario = api.validate(args.scenario)
    runs: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            order = ("mesh", "sole_box") if r % 2 == 0 else ("sole_box", "mesh")
            for variant in order:
                out = (args.keep or Path(tmp)) / f"{variant}-{r}"
                runs.append(one_run(scenario, variant, args.duration, out))
    by = {v: [x for x in runs if x["variant"] == v] for v in ("mesh", "sole_box")}
    ratio = float(np.median([x["step_ms_median"] for x in by["sole_box"]])) / float(
        np.median([x["step_ms_median"] for x in by["mesh"]])
    )
    print(
        json.dumps(
            {
                "scenario": args.scenario,
                "duration_s": args.duration,
                "runs": runs,
                "step_ratio_sole_box_over_mesh": round(ratio, 3),
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
