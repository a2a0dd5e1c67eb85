"""The robots beside the iCub: TALOS and the Unitree G1 stand in-process, a fixed base
is placed where ``initial_base`` says (in the controller's model and in DART), a fall is
judged against the robot's own height, and a walk takes its feet from the profile."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lqpscen import api
from lqpscen.compile.setup import load_robot
from lqpscen.control.failures import DEFAULT_FALL_HEIGHT, FALL_FRACTION, fall_threshold
from lqpscen.control.result import RunOptions
from lqpscen.control.run import compile_scenario, run_scenario
from lqpscen.maths.rotations import rpy_to_matrix
from lqpscen.trace.continuity import continuity_of
from lqpscen.trace.reader import Trace

from .conftest import ROOT, SCENARIOS  # type: ignore[import-not-found]


@pytest.mark.parametrize(("name", "height"), [("talos_stand", 1.02), ("g1_stand", 0.78)])
def test_stands_without_falling(name: str, height: float, tmp_path: Path) -> None:
    scenario = api.validate(SCENARIOS / f"{name}.toml")
    out = run_scenario(
        scenario,
        tmp_path / "run",
        options=RunOptions(duration=1.0),
        recording=False,
        plots=False,
    )
    assert out.result.status == "ok", out.result.failure
    trace = Trace.load(out.trace)
    com = np.stack([trace.array(f"com/{a}") for a in "xy"], axis=1)
    assert np.linalg.norm(com - com[0], axis=1).max() < 5e-3
    z = trace.array("base/z")
    assert z[0] == pytest.approx(height, abs=0.01) and z.min() > z[0] - 0.01
    robot = compile_scenario(scenario).robot
    fz = trace.array("contact/left_foot/fz") + trace.array("contact/right_foot/fz")
    weight = robot.total_mass * 9.81
    assert np.median(fz[len(fz) // 2 :]) == pytest.approx(weight, rel=0.05)
    # both soles start in the simulator's contact set: from the first simulated step
    # (row 1) each carries a share of the weight, and no torque steps beyond the goal
    # (a sole started above the ground drops onto it: talos_stand from the SRDF's
    # half_sitting, docs/simulation.md "Continuity of the bundled scenarios")
    for foot in ("left_foot", "right_foot"):
        assert trace.array(f"contact/{foot}/fz")[1:26].min() > 0.3 * weight, foot
    assert continuity_of(trace).meets_goal


def test_the_fall_threshold_follows_the_robot() -> None:
    assert fall_threshold(RunOptions(), None, 1.02) == pytest.approx(FALL_FRACTION * 1.02)
    assert fall_threshold(RunOptions(), 0.4, 1.02) == 0.4  # simulation.fall_height
    assert fall_threshold(RunOptions(fall_height=0.3), 0.4, 1.02) == 0.3  # the run's option
    assert fall_threshold(RunOptions(), None, None) == DEFAULT_FALL_HEIGHT


FIXED = """
[scenario]
name = "arm"
duration = 0.2

[robot]
urdf = "{urdf}"
base = "fixed"
initial_base = {{ position = [0.5, -0.2, 0.8], rpy = [0.0, 0.0, 1.0] }}
initial_posture = {{ elbow = 0.5 }}

[simulation]
ground = {{ enabled = false }}

[tasks.hold]
kind = "posture"
stiffness = 10.0
"""


def test_a_fixed_base_is_placed_by_initial_base(tmp_path: Path) -> None:
    from lqpscen.sim.dartsim import DartSimulator

    urdf = ROOT / "tests" / "spec" / "valid" / "arm.urdf"
    path = tmp_path / "arm.toml"
    path.write_text(FIXED.format(urdf=urdf))
    scenario = api.validate(path)
    placed = load_robot(scenario)
    plain = load_robot(api.validate_text(FIXED.replace("initial_base", "# ").format(urdf=urdf)))
    state = placed.state_from_posture({"elbow": 0.5})
    placed.update(state)
    plain.update(state)
    R, p = rpy_to_matrix(0.0, 0.0, 1.0), np.array([0.5, -0.2, 0.8])
    for frame in ("base", "tip"):
        expected = R @ plain.frame_pose(frame).translation + p
        assert np.allclose(placed.frame_pose(frame).translation, expected, atol=1e-12)
    M = placed.fixed_base_placement
    assert M is not None
    sim = DartSimulator(
        placed.urdf_path,
        floating_base=False,
        joint_names=placed.joint_names,
        base_pose=M.homogeneous,
    )
    sim.reset(state)
    tip = sim._robot.getBodyNode("lower").getWorldTransform().translation()
    assert np.allclose(tip, placed.frame_pose("lower").translation, atol=1e-9)
    out = run_scenario(scenario, tmp_path / "run", recording=True, plots=False)
    assert out.result.status == "ok", out.result.failure
    assert out.result.outputs["recording"] == "written"
    trace = Trace.load(out.trace)
    # the trace's base/* columns hold the fixed base's pose, so the recording draws it there
    assert trace.array("base/x")[0] == pytest.approx(0.5)
    from lqpscen.viz.recording.kinematics import link_poses

    pos, _ = link_poses(trace, placed.urdf_path, ["lower"])
    assert np.allclose(pos[0, 0], placed.frame_pose("lower").translation, atol=1e-6), pos[0, 0]


WALK = """
[scenario]
name = "w"
duration = 6.0

[robot]
model = "{model}"

[contacts.left_foot]
body = "{left}"

[contacts.right_foot]
body = "{right}"

[tasks.walk]
kind = "walk"
generator = {{ steps = 2, stride = 0.1 }}
"""


@pytest.mark.parametrize(
    ("model", "left", "right", "frames"),
    [
        ("talos", "leg_left_6_link", "leg_right_6_link", ("left_sole_link", "right_sole_link")),
        (
            "g1",
            "left_ankle_roll_link",
            "right_ankle_roll_link",
            ("left_ankle_roll_link", "right_ankle_roll_link"),
        ),
        ("icub", "l_foot", "r_foot", ("l_sole", "r_sole")),
    ],
)
def test_walk_feet_come_from_the_profile(
    model: str, left: str, right: str, frames: tuple[str, str]
) -> None:
    scenario = api.validate_text(WALK.format(model=model, left=left, right=right))
    program = compile_scenario(scenario)
    (walk,) = program.behaviours.values()
    assert walk.frames == frames  # type: ignore[attr-defined]


def test_panda_reach_runs_its_shoulder_onto_the_limit(tmp_path: Path) -> None:
    """A fixed-base arm: the tool point reaches behind the base while panda_joint2 leans
    back onto its lower limit (eq. 3) and stays within it; the reach still converges, and
    no torque steps by more than the continuity goal (the critically damped approach)."""
    scenario = api.validate(SCENARIOS / "panda_reach.toml")
    out = run_scenario(
        scenario,
        tmp_path / "run",
        # the reach lasts 1.5 s; critically damped, the shoulder settles on its limit later
        options=RunOptions(duration=1.8),
        recording=False,
        plots=False,
    )
    assert out.result.status == "ok", out.result.failure
    trace = Trace.load(out.trace)
    robot = compile_scenario(scenario).robot
    # the recording scales its force arrows by this
    assert float(trace.metadata["robot_mass"]) == pytest.approx(robot.total_mass)
    limits = robot.limits
    for i, joint in enumerate(limits.names):
        q = trace.array(f"q/{joint}")
        assert q.min() > limits.q_min[i] - 1e-4 and q.max() < limits.q_max[i] + 1e-4, joint
    i = limits.names.index("panda_joint2")
    assert trace.array("q/panda_joint2").min() == pytest.approx(limits.q_min[i], abs=1e-3)
    tcp = np.array([trace.array(f"frame/panda_hand_tcp/{a}")[-1] for a in "xyz"])
    assert np.linalg.norm(tcp - [-0.30, 0.05, 0.49]) < 5e-3
    steps = np.abs(np.diff(np.stack([trace.array(f"tau/{j}") for j in limits.names], 1), axis=0))
    assert steps.max() <= 1.0  # N·m per control step: no braking jolt (as published: 10.1)


def test_a_stock_urdf_with_package_meshes_runs_after_setting_only_robot_packages(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """TALOS's URDF as a ROS package would ship it, its meshes under
    ``package://my_talos/...`` — a package no search root knows: validate names the
    missing package, and ``robot.packages = { my_talos = "my_talos" }`` (relative to the
    scenario, run from its directory) is all it takes to run."""
    import re

    from lqpscen.cli import main
    from lqpscen.model.profiles.talos import talos_urdf_path

    urdf = talos_urdf_path()
    data = urdf.parent.parent  # talos_data: robots/, meshes/, srdf/
    (tmp_path / "my_talos").symlink_to(data, target_is_directory=True)
    text = urdf.read_text()
    stock = re.sub(r"package://[^/]+/robots/talos_data/", "package://my_talos/", text)
    assert "package://my_talos/meshes/" in stock
    (tmp_path / "talos.urdf").write_text(stock)
    scenario = (ROOT / "scenarios" / "talos_stand.toml").read_text()
    scenario = scenario.replace('model = "talos"', 'urdf = "talos.urdf"')
    scenario = re.sub(r'initial_posture = "half_sitting".*\n', "", scenario)
    (tmp_path / "without.toml").write_text(scenario)
    with_packages = scenario.replace(
        'urdf = "talos.urdf"', 'urdf = "talos.urdf"\npackages = { my_talos = "my_talos" }'
    )
    (tmp_path / "stand.toml").write_text(with_packages)
    monkeypatch.chdir(tmp_path)
    assert main(["validate", "without.toml"]) == 1
    out = ["--out", "run", "--duration", "0.2", "-q", "--no-recording", "--no-plots"]
    assert main(["run", "stand.toml", *out]) == 0
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["status"] == "ok"
