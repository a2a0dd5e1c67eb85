"""A short walk against DART: the first two steps of ``walk_flat.toml``, with the
acceptance checks of the walk (paper §5.3; the criteria of ``tools/walk_acceptance.py``)
measured on the simulator's state."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest

from lqpscen import api, spec
from lqpscen.cli import main
from lqpscen.trace.reader import Trace
from lqpscen.walk import FootPose
from lqpscen.walk.behaviour import EARLY_TOUCH_WINDOW, FootstepSpec, WalkSpec, build_plan

ROOT = Path(__file__).resolve().parents[2]
WALK_FLAT = ROOT / "scenarios" / "walk_flat.toml"
#: walk_flat: 0.8 s standing, 0.2 s double support, then two steps of 0.6 s swing with
#: 0.2 s double support between them; a little more to see the second foot land.
DURATION = 2.6


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("walk")
    code = main(
        ["run", str(WALK_FLAT), "--duration", str(DURATION), "--out", str(out), "--quiet",
         "--no-recording"]
    )  # fmt: skip
    assert code == 0
    return out


@pytest.fixture(scope="module")
def figures(run: Path, tool_script: Callable[[str], ModuleType]) -> dict[str, Any]:
    result: dict[str, Any] = tool_script("walk_acceptance").acceptance(run)
    return result


def test_the_robot_does_not_fall(run: Path, figures: dict[str, Any]) -> None:
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["failure"] is None
    assert summary["sim_time"] == pytest.approx(DURATION)
    trace = Trace.load(run)
    assert trace.array("base/z").min() > 0.5
    # the simulator carries the whole weight on the feet throughout
    fz = trace.array("contact/left_foot/fz") + trace.array("contact/right_foot/fz")
    from lqpscen.model import Robot

    assert np.median(fz[1:]) == pytest.approx(Robot.icub().total_mass * 9.81, rel=0.05)


def test_zmp_stays_inside_the_support_polygon(figures: dict[str, Any]) -> None:
    assert figures["zmp_inside"] >= 0.99


def test_stance_feet_do_not_slip(figures: dict[str, Any]) -> None:
    assert max(figures["slip"].values()) < 0.005


def test_the_measured_zmp_follows_the_plan(figures: dict[str, Any]) -> None:
    """DART's ZMP near the preview's plan away from contact switches: the angular-momentum
    task (slid in over 0.4-1.4 s) removes the ZMP shift of ``L̇`` that the cart-table
    plan ignores (docs/simulation.md: 18.0 mm RMS over these 2.6 s without it, 12.2 with)."""
    error = figures["zmp_plan_error"]
    assert error is not None and error["rows"] > 1000
    assert error["rms"] < 0.015


def test_each_swing_foot_clears_the_ground_and_lands_on_its_footstep(
    run: Path, figures: dict[str, Any]
) -> None:
    scenario = spec.load(WALK_FLAT)
    walk = scenario.tasks["walk"]
    assert isinstance(walk, WalkSpec)
    swings = figures["swings"]
    assert [s["foot"] for s in swings] == ["left", "right"]
    for s in swings:
        assert s["apex"] > 0.8 * walk.swing.height
        assert s["touching"] == 0.0
    # the plan the runtime built, from the soles at t = 0: lift-off, touch-down, landing
    trace = Trace.load(run)
    t = trace.time
    poses = {
        f: FootPose([trace.array(f"frame/{frame}/{a}")[0] for a in "xyz"], 0.0)
        for f, frame in (("left", "l_sole"), ("right", "r_sole"))
    }
    plan = build_plan(walk, poses["left"], poses["right"], 0.0, scenario.controller.dt)
    dt = scenario.controller.dt
    for s, step, phase in zip(
        swings, plan.steps, [p for p in plan.phases if p.swing], strict=False
    ):
        assert s["lift_off"] == pytest.approx(phase.t_begin, abs=dt / 2)
        # the touch-down is DART's (lqpscen.walk.behaviour): from EARLY_TOUCH_WINDOW
        # before the planned one, or a little after it
        assert phase.t_end - EARLY_TOUCH_WINDOW - dt / 2 <= s["touch_down"] <= phase.t_end + 0.02
        frame = "l_sole" if step.foot == "left" else "r_sole"
        k = int(np.searchsorted(t, phase.t_end + 0.1))
        landed = np.array([trace.array(f"frame/{frame}/{a}")[k] for a in "xy"])
        np.testing.assert_allclose(landed, np.asarray(step.position)[:2], atol=0.01)


def test_the_com_moves_forward_with_the_steps(run: Path) -> None:
    trace = Trace.load(run)
    com = trace.array("com/x")
    right = trace.array("frame/r_sole/x")
    walk = spec.load(WALK_FLAT).tasks["walk"]
    assert isinstance(walk, WalkSpec) and walk.generator is not None
    stride = walk.generator.stride
    # the left foot made one stride, the right two by now: the CoM follows
    assert com[-1] - com[0] > 0.8 * stride
    assert right[-1] - right[0] == pytest.approx(2 * stride, abs=0.01)


def test_the_acceptance_distance_comes_from_the_walk_plan(
    tool_script: Callable[[str], ModuleType],
) -> None:
    planned = tool_script("walk_acceptance").planned_distance
    start = {"left": np.array([0.0, 0.07]), "right": np.array([0.0, -0.07])}
    heading = np.array([1.0, 0.0])
    walks = {
        name: next(t for t in api.validate(ROOT / "scenarios" / name).tasks.values()
                   if isinstance(t, WalkSpec))
        for name in ("walk.toml", "walk_flat.toml")
    }  # fmt: skip
    # the iCub's walks both go 0.5 m: 4 × 0.125 and 5 × 0.1 (the last step closes)
    assert planned(walks["walk.toml"], start, heading) == pytest.approx(0.5)
    assert planned(walks["walk_flat.toml"], start, heading) == pytest.approx(0.5)
    footsteps = walks["walk_flat.toml"].model_copy(
        update={
            "generator": None,
            "footsteps": [
                FootstepSpec(foot="left", position=[0.15, 0.07]),
                FootstepSpec(foot="right", position=[0.3, -0.07]),
                FootstepSpec(foot="left", position=[0.3, 0.07]),
            ],
        }
    )
    assert planned(footsteps, start, heading) == pytest.approx(0.3)


def test_the_stance_foot_keeps_its_load_in_both_single_supports(run: Path) -> None:
    """With the simulator's contact force mixing (simulation.contact_force_mixing) the
    loaded stance sole does not creep out of the ground: DART's normal force on it has no
    one-row dip through either single support (right foot 1.0–1.6 s, left 1.8–2.4 s).
    With DART's 1e-5 the left foot's corners are lifted out of the contact set one pair
    at a time and its force dips by 115 N for one row at 2.23 s (docs/simulation.md)."""
    trace = Trace.load(run)
    t = trace.time
    for foot, (start, end) in (("right_foot", (1.0, 1.6)), ("left_foot", (1.8, 2.4))):
        fz = trace.array(f"sim_force/{foot}/z")
        dip = np.abs(fz[1:-1] - 0.5 * (fz[:-2] + fz[2:]))  # rows 1 … n − 2
        stance = (t[1:-1] > start + 0.05) & (t[1:-1] < end - 0.05)
        assert stance.sum() > 200
        assert fz[1:-1][stance].min() > 250.0  # the whole weight (≈ 324 N) on it
        assert dip[stance].max() < 1.0, foot


def test_resting_sole_contacts_do_not_chatter(run: Path) -> None:
    """With DART's contact error allowance (simulation.contact_error_allowance) the
    corners of the stance sole stay in the contact set through the first single support
    (1.0-1.6 s): no one-row joint-velocity reversal beyond the goal there (with an
    allowance of 0 a corner drops out about every 0.1 s and the stance ankle reverses by
    1.5 rad/s, docs/simulation.md)."""
    from lqpscen.trace.continuity import VELOCITY_REVERSAL_GOAL, velocity_reversals

    trace = Trace.load(run)
    t = trace.time
    v = np.stack([trace.array(c) for c in trace.columns if c.startswith("v/")], axis=1)
    spikes = velocity_reversals(v).max(axis=1)  # rows 1 … n − 2
    stance = (t[1:-1] > 1.0 + 0.02) & (t[1:-1] < 1.6 - 0.02)
    assert stance.sum() > 250
    assert spikes[stance].max() <= VELOCITY_REVERSAL_GOAL


def test_a_landing_foot_is_loaded_only_once_dart_has_it_touching(run: Path) -> None:
    """The touch-down is decided by the measured contact (lqpscen.walk.behaviour): a
    foot's contact comes on at a row where DART measures a force on it, and on no row
    does the controller put a large force (5 % of the weight) on a foot DART sees
    carrying nothing — the hovering landing, where the contact (eq. 5) held a foot just
    above the ground while the QP counted on its force."""
    from lqpscen.compile.setup import load_robot
    from lqpscen.walk.behaviour import FLAT_TOUCH_LOAD
    from lqpscen.walk.preview import GRAVITY

    trace = Trace.load(run)
    weight = load_robot(spec.load(WALK_FLAT)).total_mass * GRAVITY
    landings = 0
    for foot in ("left_foot", "right_foot"):
        active = trace.array(f"contact/{foot}/active") > 0.5
        qp, sim = trace.array(f"qp_force/{foot}/z"), trace.array(f"sim_force/{foot}/z")
        rows = slice(1, None)  # row 0 precedes any simulated step
        assert not np.any((qp[rows] > 0.05 * weight) & (sim[rows] < 1.0))
        for k in np.flatnonzero(~active[:-1] & active[1:]) + 1:
            landings += 1
            assert sim[k] >= FLAT_TOUCH_LOAD * weight
    assert landings == 2  # both feet of the first two steps
