"""The scenarios of the whole-body kinds against DART, shortened: look (gaze), bimanual
(relative_frame and force on grasps), balance_momentum (momentum), lean_on_table (a
hand contact carrying load, the CoM support constraint)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lqpscen.cli import main
from lqpscen.trace.reader import Trace

from .conftest import SCENARIOS  # type: ignore[import-not-found]


def _run(path: Path, out: Path, duration: float) -> Trace:
    args = ["run", str(path), "--out", str(out), "--quiet", "--no-recording", "--no-plots"]
    assert main([*args, "--duration", str(duration)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok", summary.get("failure")
    return Trace.load(out)


def _xyz(trace: Trace, prefix: str) -> np.ndarray:
    return np.stack([trace.array(f"{prefix}/{a}") for a in "xyz"], axis=1)


def test_look_follows_the_falling_ball(tmp_path: Path) -> None:
    """The ball falls 1.2 m (its direction from the head sweeps > 1 rad); once the head
    has turned to it (0.3 s), the gaze error stays below 0.15 (≈ 8.6°) while it falls
    and ends below 0.06 (it has landed)."""
    trace = _run(SCENARIOS / "look.toml", tmp_path, 0.65)
    t, err = trace.time, trace.array("task/look/error")
    head, ball = _xyz(trace, "frame/head"), _xyz(trace, "object/ball")
    d = ball - head
    d /= np.linalg.norm(d, axis=1)[:, None]
    assert float(np.arccos(np.clip(d[0] @ d[-1], -1, 1))) > 1.0
    assert err[0] > 0.4  # it starts looking elsewhere
    assert err[t >= 0.3].max() < 0.15
    assert err[-1] < 0.06
    # torques continuous (docs/simulation.md) until the ball lands (its velocity
    # steps at the ground, and with it the gaze's reference rate)
    lands = t[np.argmax(ball[:, 2] < ball[:, 2].min() + 1e-3)]
    tau = np.stack([trace.array(c) for c in trace.columns if c.startswith("tau/")], axis=1)
    assert np.abs(np.diff(tau, axis=0))[t[1:] < lands - 0.01].max() < 1.0


def test_bimanual_carries_and_squeezes_the_box(tmp_path: Path) -> None:
    """The right hand, driven only by the relative_frame task, reaches its handle (the
    grasp's distance condition); the hands stay 0.25 m apart; once held, the squeeze
    tasks set the closures' internal force (±15 N along y) while their vertical forces
    carry the 3 kg box, which rises."""
    trace = _run(SCENARIOS / "bimanual.toml", tmp_path, 1.2)
    grasps = [e["time"] for e in trace.events if any("grasp " in a for a in e["actions"])]
    assert grasps and grasps[0] < 1.0
    t = trace.time
    held = t > grasps[0] + 0.05
    gap = np.linalg.norm(_xyz(trace, "frame/l_hand") - _xyz(trace, "frame/r_hand"), axis=1)
    np.testing.assert_allclose(gap[t > 0.8], 0.25, atol=3e-3)
    left = _xyz(trace, "closure/l_hand-box.left_handle")
    right = _xyz(trace, "closure/r_hand-box.right_handle")
    np.testing.assert_allclose(left[held, 1], 15.0, atol=0.5)
    np.testing.assert_allclose(right[held, 1], -15.0, atol=0.5)
    np.testing.assert_allclose(-(left[held, 2] + right[held, 2]), 3.0 * 9.81, rtol=0.1)
    z = trace.array("object/box/z")
    assert z[-1] - z[0] > 0.005


def test_momentum_regulation_calms_a_fast_arm_swing(tmp_path: Path) -> None:
    """The same arm swing with the angular-momentum task at its weight and at 0 (where
    it only records L): regulated, the peak |L| is under a fifth and the ZMP strays
    under half as far from the CoM's projection; both swing the arms alike."""
    text = (SCENARIOS / "balance_momentum.toml").read_text()
    off = tmp_path / "off.toml"
    on_text = text.split("[tasks.angular_momentum]")
    off.write_text(on_text[0] + "[tasks.angular_momentum]" + on_text[1].replace(
        "weight = 0.5", "weight = 0.0"
    ))  # fmt: skip
    on = _run(SCENARIOS / "balance_momentum.toml", tmp_path / "on", 0.4)
    free = _run(off, tmp_path / "off", 0.4)
    peak = {}
    for name, tr in (("on", on), ("off", free)):
        peak[name] = (
            tr.array("task/angular_momentum/error").max(),
            np.nanmax(np.abs(tr.array("zmp/x") - tr.array("com/x"))),
            tr.array("q/l_shoulder_pitch").min(),
        )
    assert peak["off"][0] > 0.5  # kg·m²/s: the swing makes momentum
    assert peak["on"][0] < 0.2 * peak["off"][0]
    assert peak["on"][1] < 0.5 * peak["off"][1]
    assert peak["on"][2] == pytest.approx(peak["off"][2], abs=0.05)


def test_leaning_on_the_table_reaches_farther(tmp_path: Path) -> None:
    """The right hand's contact carries ≥ 30 N (the force task asks 40 N) and the left
    hand gets farther forward than in the same scenario with the right hand held above
    the table (no hand contact): the support polygon reaches to the fingertips, so the
    CoM goes past the toes, which com_support forbids with the feet alone."""
    path = SCENARIOS / "lean_on_table.toml"
    text = path.read_text()
    event = text[
        text.index('[[events]]\nname = "hand_down"') : text.index('[[events]]\nname = "reach"')
    ]
    no_support = tmp_path / "no_support.toml"
    no_support.write_text(
        text.replace(event, "").replace("[0.288, -0.17, 0.522]", "[0.288, -0.17, 0.58]")
    )
    lean = _run(path, tmp_path / "lean", 2.0)
    free = _run(no_support, tmp_path / "free", 2.0)
    t = lean.time
    made = t > 1.05  # the contact is made at 0.7 s over 0.3 s
    assert lean.array("qp_force/right_hand/z")[made].min() >= 30.0
    # DART reports the table's force too; its contact flickers to 0 at isolated steps
    assert np.percentile(lean.array("sim_force/right_hand/z")[made], 5) >= 30.0
    np.testing.assert_array_equal(free.array("contact/right_hand/active"), 0)
    reach, reach_free = lean.array("frame/l_hand/x")[-1], free.array("frame/l_hand/x")[-1]
    assert reach > reach_free + 0.04
    assert lean.array("com/x").max() > free.array("com/x").max() + 0.03


def test_reach_around_keeps_off_the_pole(tmp_path: Path) -> None:
    """The hand reaches its target on the far side of the pole (within 1.5 cm) and the
    hand, wrist and forearm stay d_safe from the pole at every recorded step — the
    distances recomputed from the trace's states with the scenario's own term."""
    from lqpscen import spec
    from lqpscen.compile.program import Program
    from lqpscen.compile.setup import load_robot
    from lqpscen.constraints.collision import Collision
    from lqpscen.model import State

    path = SCENARIOS / "reach_around.toml"
    trace = _run(path, tmp_path, 1.4)
    scenario = spec.load(path)
    program = Program(scenario, load_robot(scenario))
    robot, term = program.robot, program.constraint_terms[0]
    assert isinstance(term, Collision)
    base = np.stack([trace.array(f"base/{k}") for k in ("x", "y", "z", "qx", "qy", "qz", "qw")], 1)
    joints = np.stack([trace.array(f"q/{j}") for j in robot.joint_names], 1)
    distances = []
    for i in range(0, len(trace.time), 2):
        robot.update(State(np.concatenate((base[i], joints[i])), np.zeros(robot.nv_robot)))
        distances.append(term.distances_at(robot))
    d_min = float(np.min(distances))
    assert d_min >= term.d_safe, f"smallest distance {d_min * 1e3:.1f} mm"
    assert d_min < term.d_safe + 0.01  # it did pass close: the constraint was at work
    hand = _xyz(trace, "frame/l_hand")[-1]
    assert np.linalg.norm(hand - [0.22, -0.06, 0.62]) < 0.015
