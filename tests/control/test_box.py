"""The box experiment against DART (paper §5.2, ``scenarios/box.toml``), shortened:
through the grasp and the first part of the lift. The closures (eq. 8) must hold the box (their forces carry its weight), the
box must move with the hands, and the robot must not fall or slip."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lqpscen import spec
from lqpscen.cli import main
from lqpscen.model import Robot
from lqpscen.trace.reader import Trace

from .conftest import SCENARIOS  # type: ignore[import-not-found]

SCENARIO = spec.load(SCENARIOS / "box.toml")
_BOX = SCENARIO.world.object("box")
assert _BOX is not None and _BOX.mass is not None
MASS = float(_BOX.mass)  # kg
G = -float(SCENARIO.simulation.gravity[2])
#: the earliest grasp: the lift event's `after` condition (s)
AFTER = next(
    c.after
    for e in SCENARIO.events
    if e.grasp and e.when is not None
    for c in getattr(e.when, "all", [e.when])
    if hasattr(c, "after")
)
CLOSURES = ("l_hand-box.left_handle", "r_hand-box.right_handle")


@pytest.fixture(scope="module")
def box_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("box")
    args = ["run", str(SCENARIOS / "box.toml"), "--out", str(out), "--quiet", "--no-recording"]
    assert main([*args, "--no-plots", "--duration", "2.2"]) == 0
    return out


def _grasp_time(trace: Trace) -> float:
    times = [e["time"] for e in trace.events if any("grasp " in a for a in e["actions"])]
    assert times, f"no grasp fired: {trace.events}"
    return float(times[0])


def test_the_grasp_fires_and_is_recorded(box_run: Path) -> None:
    trace = Trace.load(box_run)
    t_grasp = _grasp_time(trace)
    # the trigger: after AFTER and both hands at their handle, which they are by then
    assert AFTER - 1e-9 <= t_grasp < AFTER + 0.2
    assert json.loads(trace.metadata["closures"]) == {
        CLOSURES[0]: "l_hand",
        CLOSURES[1]: "r_hand",
    }
    summary = json.loads((box_run / "summary.json").read_text())
    assert summary["status"] == "ok"
    actions = [a for e in summary["events"] for a in e["actions"]]
    assert sum(a.startswith("grasp box.") for a in actions) == 2


def test_the_closures_carry_the_box(box_run: Path) -> None:
    """Once the box is off the table the forces the hands apply on it (−f) sum to its
    weight (plus m a, small here). (Before the grasp the recorder writes 0 for
    inactive closures: that part checks the trace layout, not the physics.)"""
    trace = Trace.load(box_run)
    t = trace.time
    t_grasp = _grasp_time(trace)
    fz = sum(trace.array(f"closure/{c}/z") for c in CLOSURES)
    np.testing.assert_array_equal(fz[t < t_grasp - 1e-9], 0.0)
    lifted = t > t_grasp + 0.2
    assert lifted.any()
    np.testing.assert_allclose(-fz[lifted], MASS * G, rtol=0.1)
    # the simulator lifted it: the box is off the table, so only the hands can hold it
    z = trace.array("object/box/z")
    assert z[-1] - z[0] > 0.01


def test_the_box_moves_with_the_hands(box_run: Path) -> None:
    trace = Trace.load(box_run)
    t = trace.time
    after = t >= _grasp_time(trace)
    box = np.stack([trace.array(f"object/box/{a}") for a in "xyz"], axis=1)[after]
    hands = 0.5 * sum(
        np.stack([trace.array(f"frame/{h}/{a}") for a in "xyz"], axis=1)[after]
        for h in ("l_hand", "r_hand")
    )
    moved_box = box - box[0]
    moved_hands = hands - hands[0]
    assert np.linalg.norm(moved_hands[-1]) > 0.01  # the lift has begun
    np.testing.assert_allclose(moved_box, moved_hands, atol=3e-3)
    # and the box stays level (the wrists keep their orientation)
    qx, qy = trace.array("object/box/qx")[-1], trace.array("object/box/qy")[-1]
    assert np.degrees(2 * np.arcsin(np.hypot(qx, qy))) < 2.0


def test_the_robot_neither_falls_nor_slips(box_run: Path) -> None:
    trace = Trace.load(box_run)
    assert trace.array("base/z").min() > 0.5
    for col in trace.columns:
        if col.startswith("contact/") and "/p" in col and col.endswith("/x"):
            base = col[:-2]
            xy = np.stack([trace.array(f"{base}/x"), trace.array(f"{base}/y")], axis=1)
            assert np.linalg.norm(xy - xy[0], axis=1).max() < 5e-3, base
    # the feet carry robot and box once it is lifted
    fz = trace.array("contact/left_foot/fz") + trace.array("contact/right_foot/fz")
    robot_mass = Robot.icub().total_mass
    assert np.median(fz[-100:]) == pytest.approx((robot_mass + MASS) * G, rel=0.05)


def test_the_robot_bends_to_reach_the_box(box_run: Path) -> None:
    """Paper §4.3: the box is low and far, so the robot bends its back to grasp it (the
    chest turned at least 0.35 rad forward from upright at the grasp, the back-upright
    weight being low), and straightens up once the weights have slid back."""
    from lqpscen.compile.setup import load_robot
    from lqpscen.maths.rotations import matrix_to_quat, quat_to_rotvec
    from lqpscen.model.state import State

    trace = Trace.load(box_run)
    robot = load_robot(SCENARIO)
    base = [trace.array(f"base/{c}") for c in ("x", "y", "z", "qx", "qy", "qz", "qw")]
    joints = [trace.array(f"q/{j}") for j in robot.joint_names]

    def chest(k: int) -> np.ndarray:
        q = np.array([c[k] for c in base] + [c[k] for c in joints])
        robot.update(State(q, np.zeros(robot.nv_robot)))
        return np.asarray(robot.frame_pose("chest").rotation)

    upright = chest(0)

    def lean(t: float) -> np.ndarray:
        k = int(np.searchsorted(trace.time, t - 1e-9))
        return quat_to_rotvec(matrix_to_quat(chest(k) @ upright.T))

    at_grasp = lean(_grasp_time(trace))
    assert at_grasp[1] >= 0.35  # forward, about the world y axis (the robot faces +x)
    assert abs(at_grasp[0]) < 0.05 and abs(at_grasp[2]) < 0.05  # neither sideways nor turned
    assert np.linalg.norm(lean(trace.time[-1])) < 0.5 * at_grasp[1]  # straightening up


def test_the_table_carries_the_box_until_the_lift_and_that_is_an_instant(box_run: Path) -> None:
    """The trace's ``env_force/box``: the table's force on the box is its weight while it
    rests there (the robot not touching it), zero once lifted; the held box leaving the
    table is an instant of the torque-continuity classification."""
    from lqpscen.trace.continuity import held_rows, instants

    trace = Trace.load(box_run)
    t = trace.time
    t_grasp = _grasp_time(trace)
    env = np.stack([trace.array(f"env_force/box/{a}") for a in "xyz"], axis=1)
    resting = (t > 0.1) & (t < t_grasp - 0.1)  # settled, hands not on it yet
    weight = np.broadcast_to([0.0, 0.0, MASS * G], env[resting].shape)
    np.testing.assert_allclose(env[resting], weight, atol=0.01 * MASS * G)
    lifted = t > t_grasp + 0.2
    np.testing.assert_array_equal(env[lifted], 0.0)
    held = held_rows(trace)["box"]
    assert not held[t < t_grasp - 1e-9].any() and held[t >= t_grasp].all()
    off = [i for i in instants(trace) if i.what == "held box contact off"]
    assert len(off) == 1 and t_grasp <= off[0].time < t_grasp + 0.2
