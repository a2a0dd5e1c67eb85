"""Footstep plans: the generator's geometry and the timeline's consistency."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lqpscen.errors import CompileError
from lqpscen.walk import (
    FEET,
    FootPose,
    Footprint,
    Footstep,
    FootstepPlan,
    convex_hull,
    zmp_reference,
)

LEFT = FootPose([0.02, 0.07, 0.01])
RIGHT = FootPose([0.02, -0.07, 0.01])


def _lateral(plan: FootstepPlan, xy: np.ndarray, heading: float = 0.0) -> float:
    centre = 0.5 * (
        plan.initial_poses["left"].position[:2] + plan.initial_poses["right"].position[:2]
    )
    return float((xy - centre) @ [-math.sin(heading), math.cos(heading)])


def _forward(plan: FootstepPlan, xy: np.ndarray, heading: float = 0.0) -> float:
    centre = 0.5 * (
        plan.initial_poses["left"].position[:2] + plan.initial_poses["right"].position[:2]
    )
    return float((xy - centre) @ [math.cos(heading), math.sin(heading)])


@pytest.mark.parametrize("n_steps", [2, 3, 6])
@pytest.mark.parametrize("first", ["left", "right"])
def test_generator_geometry(n_steps: int, first: str) -> None:
    length, width = 0.1, 0.1
    plan = FootstepPlan.generate(
        LEFT, RIGHT, n_steps=n_steps, step_length=length, step_width=width, first_foot=first
    )
    steps = plan.steps
    assert len(steps) == n_steps
    feet = [s.foot for s in steps]
    assert feet[0] == first
    assert all(a != b for a, b in zip(feet, feet[1:], strict=False))
    for k, step in enumerate(steps, start=1):
        xy = np.asarray(step.position)[:2]
        assert _forward(plan, xy) == pytest.approx(min(k, n_steps - 1) * length)
        side = 1.0 if step.foot == "left" else -1.0
        expected = 0.14 if k > n_steps - 2 else width  # the last two restore the stance
        assert _lateral(plan, xy) == pytest.approx(side * expected / 2)
    end = plan.final_poses
    advance = [end[f].position[0] - plan.initial_poses[f].position[0] for f in FEET]
    np.testing.assert_allclose(advance, (n_steps - 1) * length)
    # Flat ground: each foot lands at the height it left from.
    for f in FEET:
        assert end[f].position[2] == pytest.approx(0.01)
    # Stride: a foot moves one step length on its first and last steps, two in between.
    swings = [p.swing for p in plan.phases if p.swing is not None]
    moves = [abs(s.end.position[0] - s.start.position[0]) for s in swings]
    assert moves[0] == pytest.approx(length)
    assert moves[-1] == pytest.approx(length if n_steps > 1 else 0.0)
    assert all(m == pytest.approx(2 * length) for m in moves[1:-1])


def test_generator_follows_the_heading_and_can_keep_the_narrow_width() -> None:
    yaw = 0.4
    rot = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    left = FootPose([*(rot @ [0.0, 0.07]), 0.0], yaw)
    right = FootPose([*(rot @ [0.0, -0.07]), 0.0], yaw)
    plan = FootstepPlan.generate(
        left, right, n_steps=5, step_length=0.12, step_width=0.09, final_width=0.09
    )
    for k, step in enumerate(plan.steps, start=1):
        xy = np.asarray(step.position)
        side = 1.0 if step.foot == "left" else -1.0
        assert _forward(plan, xy, yaw) == pytest.approx(min(k, 4) * 0.12)
        assert _lateral(plan, xy, yaw) == pytest.approx(side * 0.045)
        assert step.yaw == pytest.approx(yaw)
    np.testing.assert_allclose(plan.final_centre, rot @ [4 * 0.12, 0.0], atol=1e-12)


def _plan(**kwargs: object) -> FootstepPlan:
    options: dict[str, object] = {
        "n_steps": 4, "step_length": 0.1, "step_width": 0.1, "start_time": 0.5,
        "single_support": 0.6, "double_support": 0.2, "initial_double_support": 0.5,
        "final_double_support": 0.4, "settle_time": 0.8,
    }  # fmt: skip
    options.update(kwargs)
    return FootstepPlan.generate(LEFT, RIGHT, **options)  # type: ignore[arg-type]


def test_timeline_is_contiguous_and_timed_as_asked() -> None:
    plan = _plan()
    phases = plan.phases
    assert phases[0].t_begin == -math.inf and phases[-1].t_end == math.inf
    for a, b in zip(phases, phases[1:], strict=False):
        assert a.t_end == b.t_begin
    labels = [p.label for p in phases]
    assert labels == ["hold", "initial"] + ["single", "double"] * 3 + [
        "single", "final", "settle", "hold"
    ]  # fmt: skip
    assert plan.end_time == pytest.approx(0.5 + 0.5 + 4 * 0.6 + 3 * 0.2 + 0.4 + 0.8)
    switches = plan.contact_switches()
    times = [s.time for s in switches]
    assert times == sorted(times)
    assert [s.kind for s in switches] == ["lift_off", "touch_down"] * 4
    for i in range(4):
        lift, touch = switches[2 * i], switches[2 * i + 1]
        assert lift.foot == touch.foot == plan.steps[i].foot
        assert lift.step_index == touch.step_index == i
        assert touch.time - lift.time == pytest.approx(0.6)
        if i < 3:
            assert switches[2 * i + 2].time - touch.time == pytest.approx(0.2)
    assert switches[0].time == pytest.approx(1.0)
    # Boundaries are the decimal sums one wrote, not float drift (2.8, not 2.8000000000000003).
    assert [s.time for s in switches][-3:] == [3.2, 3.4, 4.0]


def test_support_swing_and_shares_at_every_instant() -> None:
    plan = _plan()
    lifts = {(s.step_index, s.kind): s.time for s in plan.contact_switches()}
    for t in np.arange(-0.5, plan.end_time + 0.5, 0.01):
        support = plan.support_feet(t)
        swing = plan.swing_at(t)
        assert len(support) >= 1
        shares = {f: plan.load_share(f, t) for f in FEET}
        assert sum(shares.values()) == pytest.approx(1.0)
        assert all(0.0 <= w <= 1.0 for w in shares.values())
        if swing is None:
            assert support == FEET
        else:
            assert support == tuple(f for f in FEET if f != swing.foot)
            assert shares[swing.foot] == 0.0
            i = swing.step_index
            assert lifts[(i, "lift_off")] <= t < lifts[(i, "touch_down")]
            assert swing.phase == pytest.approx((t - swing.t_begin) / (swing.t_end - swing.t_begin))
            assert 0.0 <= swing.phase <= 1.0


@pytest.mark.parametrize("transition", ["linear", "min_jerk", "even"])
def test_zmp_reference_follows_the_feet_smoothly(transition: str) -> None:
    plan = _plan(zmp_transition=transition, zmp_blend=0.2)
    dt = 0.001
    ts = np.arange(-1.0, plan.end_time + 2.0, dt)
    ref = plan.zmp_reference(ts)
    # Continuous, and no faster than the profile allows: the peak speed of a shift
    # by d over T is d/T (linear), 15/8 d/T (minimum jerk) or d/((1 − b) T) (even).
    peak = {"min_jerk": 15.0 / 8.0, "linear": 1.0, "even": 1.0 / (1.0 - 0.2)}[transition]
    bound = 0.0
    for phase in plan.phases:
        if phase.kind == "double" and math.isfinite(phase.duration):
            start, end = (plan.zmp_reference([t])[0] for t in (phase.t_begin, phase.t_end))
            bound = max(bound, peak * np.abs(end - start).max() / phase.duration)
    speed = np.abs(np.diff(ref, axis=0)).max() / dt
    assert 0.99 * bound < speed <= bound * (1.0 + 1e-9)
    # Single support: at the stance foot's ZMP point, exactly.
    for phase in plan.phases:
        if phase.kind == "single":
            stance = phase.support_feet[0]
            mask = (ts >= phase.t_begin) & (ts < phase.t_end)
            expected = phase.poses[stance].position[:2]
            np.testing.assert_allclose(ref[mask], np.broadcast_to(expected, ref[mask].shape))
    # Before and after the walk: the centre of the feet, held.
    before = ref[ts < plan.start_time]
    np.testing.assert_allclose(before, np.broadcast_to([0.02, 0.0], before.shape))
    after = ref[ts >= plan.end_time]
    np.testing.assert_allclose(after, np.broadcast_to(plan.final_centre, after.shape))
    np.testing.assert_allclose(plan.final_centre, [0.32, 0.0], atol=1e-12)
    # The reference is the share-weighted mean of the feet on the ground.
    for t in ts[::97]:
        points = plan.zmp_points(t)
        mean = sum(plan.load_share(f, t) * p for f, p in points.items())
        np.testing.assert_allclose(plan.zmp_reference([t])[0], mean, atol=1e-12)
    # Mid double support: half way between the feet (both profiles are symmetric).
    double = next(p for p in plan.phases if p.label == "double")
    mid = plan.zmp_reference([0.5 * (double.t_begin + double.t_end)])[0]
    a, b = (double.poses[f].position[:2] for f in FEET)
    np.testing.assert_allclose(mid, 0.5 * (a + b), atol=1e-12)


def test_sampled_reference_and_offsets() -> None:
    plan = _plan(zmp_offset=(0.01, 0.005))
    sampled = zmp_reference(plan, 0.3, 0.002, 5000)
    np.testing.assert_allclose(sampled, plan.zmp_reference(0.3 + 0.002 * np.arange(5000)))
    points = plan.zmp_points(0.0)
    np.testing.assert_allclose(points["left"], [0.03, 0.065])  # inwards is -y for the left foot
    np.testing.assert_allclose(points["right"], [0.03, -0.065])


def test_foot_references_are_continuous_across_switches() -> None:
    plan = _plan()
    for s in plan.contact_switches():
        for f in FEET:
            before = plan.foot_reference(f, s.time - 1e-9)
            after = plan.foot_reference(f, s.time + 1e-9)
            np.testing.assert_allclose(before.position, after.position, atol=1e-7)
            np.testing.assert_allclose(before.velocity, after.velocity, atol=1e-6)
    swing = plan.swing_at(1.3)
    assert swing is not None
    ref = plan.foot_reference(swing.foot, swing.trajectory.apex_time)
    assert ref.position[2] == pytest.approx(0.01 + plan.swing_height)
    stance = plan.foot_reference("right", 1.3)
    np.testing.assert_allclose(stance.velocity, 0.0)


def test_support_polygon_follows_the_feet() -> None:
    plan = _plan()
    sole = Footprint(0.16, 0.072)
    single = next(p for p in plan.phases if p.kind == "single")
    t = 0.5 * (single.t_begin + single.t_end)
    polygon = plan.support_polygon(t, sole)
    stance = single.support_feet[0]
    np.testing.assert_allclose(
        np.sort(polygon, axis=0), np.sort(sole.corners(single.poses[stance]), axis=0)
    )
    both = plan.support_polygon(0.0, sole)
    expected = convex_hull(np.vstack([sole.corners(plan.initial_poses[f]) for f in FEET]))
    np.testing.assert_allclose(both, expected)
    assert both.shape == (4, 2)  # two aligned rectangles: collinear corners dropped
    np.testing.assert_allclose(np.ptp(both, axis=0), [0.16, 0.14 + 0.072])


def test_explicit_steps_with_overrides() -> None:
    steps = [
        Footstep("right", [0.15, -0.06], single_support=0.8, swing_height=0.05),
        Footstep("left", [0.3, 0.06, 0.03], yaw=0.1, double_support=0.3),
        Footstep("right", [0.3, -0.06, 0.03]),
    ]
    plan = FootstepPlan(LEFT, RIGHT, steps, start_time=0.0, initial_double_support=0.4)
    singles = [p for p in plan.phases if p.kind == "single"]
    assert [p.duration for p in singles] == pytest.approx([0.8, 0.6, 0.6])
    assert singles[0].swing is not None and singles[0].swing.height == 0.05
    assert singles[0].swing.end.position[2] == pytest.approx(0.01)  # no z given: stays flat
    assert singles[1].swing is not None and singles[1].swing.end.yaw == pytest.approx(0.1)
    doubles = [p for p in plan.phases if p.label == "double"]
    assert [p.duration for p in doubles] == pytest.approx([0.2, 0.3])
    assert plan.final_poses["right"].position[2] == pytest.approx(0.03)


def test_invalid_plans_name_the_problem() -> None:
    with pytest.raises(CompileError, match="at least one footstep"):
        FootstepPlan(LEFT, RIGHT, [])
    with pytest.raises(CompileError, match="did you mean 'left'"):
        Footstep("lef", [0.1, 0.0])  # type: ignore[arg-type]
    with pytest.raises(CompileError, match="single_support"):
        _plan(single_support=-0.1)
    with pytest.raises(CompileError, match="left foot must stand to the left"):
        FootstepPlan.generate(RIGHT, LEFT, n_steps=2, step_length=0.1)
    with pytest.raises(CompileError, match="n_steps"):
        FootstepPlan.generate(LEFT, RIGHT, n_steps=0, step_length=0.1)
    with pytest.raises(CompileError, match="footstep position"):
        Footstep("left", [0.1])
    with pytest.raises(CompileError, match="zmp_transition.*linear, min_jerk, even"):
        _plan(zmp_transition="cubic")
    with pytest.raises(CompileError, match="zmp_blend"):
        _plan(zmp_transition="even", zmp_blend=0.6)
