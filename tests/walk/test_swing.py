"""Swing-foot trajectories and the interpolation profiles beneath them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lqpscen.errors import CompileError
from lqpscen.walk import FootPose, SwingTrajectory
from lqpscen.walk.profiles import (
    bump,
    bump_scalar,
    check_blend,
    even,
    even_scalar,
    linear,
    min_jerk,
    min_jerk_scalar,
    progress_scalar,
)

START = FootPose([0.0, 0.05, 0.01], 0.0)
END = FootPose([0.2, 0.06, 0.01], 0.3)


@pytest.mark.parametrize("profile", [min_jerk, bump, linear])
def test_profile_derivatives_are_finite_differences(profile) -> None:  # type: ignore[no-untyped-def]
    h = 1e-6
    tau = np.linspace(0.01, 0.99, 57)
    s, ds, d2s = profile(tau)
    np.testing.assert_allclose(ds, (profile(tau + h)[0] - profile(tau - h)[0]) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(
        d2s, (profile(tau + h)[1] - profile(tau - h)[1]) / (2 * h), atol=1e-5
    )


@pytest.mark.parametrize("blend", [0.1, 0.25, 0.5])
def test_even_profile_derivatives_and_rate_bound(blend: float) -> None:
    h = 1e-6
    # away from the kinks of d2s at the blend ends (d3s jumps there, d2s does not)
    tau = np.linspace(0.003, 0.997, 199)
    tau = tau[np.min(np.abs(tau[:, None] - [blend, 1.0 - blend]), axis=1) > 1e-4]
    s, ds, d2s = even(tau, blend)
    plus, minus = even(tau + h, blend), even(tau - h, blend)
    np.testing.assert_allclose(ds, (plus[0] - minus[0]) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(d2s, (plus[1] - minus[1]) / (2 * h), atol=1e-4)
    # the rate: 1/(1 − b) over the middle and nowhere above; s, ds, d2s continuous at
    # the blend ends; zero rate and acceleration at both ends; odd symmetry about 1/2
    fine = np.linspace(0.0, 1.0, 100_001)
    fs, fds, fd2s = even(fine, blend)
    assert fds.max() == pytest.approx(1.0 / (1.0 - blend), rel=1e-12)
    assert np.all(np.diff(fs) >= 0.0)
    for x in (blend, 1.0 - blend):
        below, above = even_scalar(x - 1e-9, blend), even_scalar(x + 1e-9, blend)
        np.testing.assert_allclose(below, above, atol=1e-6)
    np.testing.assert_allclose(even([0.0, 0.5, 1.0], blend)[0], [0.0, 0.5, 1.0], atol=1e-15)
    np.testing.assert_allclose(even([0.0, 1.0, -0.3, 1.2], blend)[1:], 0.0, atol=1e-15)
    np.testing.assert_allclose(fs + fs[::-1], 1.0, atol=1e-12)
    # one float, the same numbers
    for x in (0.0, 0.3 * blend, blend, 0.4, 0.5, 0.77, 1.0 - 0.5 * blend, 1.0):
        np.testing.assert_allclose(even_scalar(x, blend), [a[()] for a in even(x, blend)])
        assert progress_scalar("even", x, blend) == even_scalar(x, blend)[0]


def test_even_profile_blend_must_be_a_fraction_up_to_one_half() -> None:
    assert check_blend(0.5, "b") == 0.5
    for bad in (0.0, -0.1, 0.51, math.nan):
        with pytest.raises(CompileError, match="blend fraction must be in"):
            check_blend(bad, "b")


def test_profile_end_values() -> None:
    s, ds, d2s = min_jerk([0.0, 0.5, 1.0])
    np.testing.assert_allclose(s, [0.0, 0.5, 1.0])
    np.testing.assert_allclose(ds[[0, 2]], 0.0)
    np.testing.assert_allclose(d2s[[0, 2]], 0.0)
    b, db, d2b = bump([0.0, 0.5, 1.0, -0.2, 1.3])
    np.testing.assert_allclose(b, [0.0, 1.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(db, 0.0, atol=1e-15)
    np.testing.assert_allclose(d2b[[0, 2, 3, 4]], 0.0)
    assert d2b[1] < 0.0  # a maximum


@pytest.mark.parametrize("lift_fraction", [0.0, 0.1, 0.25])
def test_boundary_conditions_and_apex(lift_fraction: float) -> None:
    traj = SwingTrajectory(START, END, 1.0, 1.6, height=0.04, lift_fraction=lift_fraction)
    for t, pose in ((1.0, START), (1.6, END), (0.5, START), (2.0, END)):
        sample = traj.sample(t)
        np.testing.assert_allclose(sample.position, pose.position, atol=1e-15)
        np.testing.assert_allclose(sample.velocity, 0.0, atol=1e-15)
        np.testing.assert_allclose(sample.acceleration, 0.0, atol=1e-15)
        assert sample.yaw == pytest.approx(pose.yaw)
        assert sample.yaw_rate == 0.0 and sample.yaw_acceleration == 0.0
    heights = np.array([traj.sample(t).position[2] for t in np.linspace(1.0, 1.6, 601)])
    assert heights.max() == pytest.approx(0.01 + 0.04, abs=1e-12)
    assert traj.sample(traj.apex_time).position[2] == pytest.approx(0.05)
    assert heights.min() >= 0.01 - 1e-15  # never below the ground


@pytest.mark.parametrize("lift_fraction", [0.0, 0.15])
def test_velocity_and_acceleration_are_finite_differences(lift_fraction: float) -> None:
    traj = SwingTrajectory(START, END, 0.0, 0.6, height=0.03, lift_fraction=lift_fraction)
    h = 1e-6
    for t in np.linspace(0.003, 0.597, 41):
        s, sp, sm = traj.sample(t), traj.sample(t + h), traj.sample(t - h)
        np.testing.assert_allclose(s.velocity, (sp.position - sm.position) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(s.acceleration, (sp.velocity - sm.velocity) / (2 * h), atol=1e-4)
        assert s.yaw_rate == pytest.approx((sp.yaw - sm.yaw) / (2 * h), abs=1e-6)
        assert s.yaw_acceleration == pytest.approx((sp.yaw_rate - sm.yaw_rate) / (2 * h), abs=1e-4)
        np.testing.assert_allclose(s.angular_velocity, [0.0, 0.0, s.yaw_rate])
        np.testing.assert_allclose(s.rotation[:2, 0], [math.cos(s.yaw), math.sin(s.yaw)])


def test_lift_and_touch_down_are_vertical() -> None:
    traj = SwingTrajectory(START, END, 0.0, 1.0, height=0.03, lift_fraction=0.2)
    for t in np.linspace(0.0, 0.2, 9):
        sample = traj.sample(t)
        np.testing.assert_array_equal(sample.position[:2], START.position[:2])
        np.testing.assert_array_equal(sample.velocity[:2], 0.0)
    for t in np.linspace(0.8, 1.0, 9):
        np.testing.assert_allclose(traj.sample(t).position[:2], END.position[:2], atol=1e-15)
    assert traj.sample(0.1).position[2] > START.position[2]


def test_yaw_turns_the_short_way() -> None:
    traj = SwingTrajectory(FootPose([0, 0, 0], 3.0), FootPose([0.1, 0, 0], -3.0), 0.0, 0.5, 0.02)
    yaws = np.unwrap([traj.sample(t).yaw for t in np.linspace(0.0, 0.5, 51)])
    assert yaws[-1] - yaws[0] == pytest.approx(2 * math.pi - 6.0)
    assert math.remainder(traj.sample(0.5).yaw - (-3.0), 2 * math.pi) == pytest.approx(0.0)


def test_invalid_swings_are_rejected() -> None:
    with pytest.raises(CompileError, match="t_end"):
        SwingTrajectory(START, END, 1.0, 1.0, 0.03)
    with pytest.raises(CompileError, match="lift_fraction"):
        SwingTrajectory(START, END, 0.0, 1.0, 0.03, lift_fraction=0.5)
    with pytest.raises(CompileError, match="swing height"):
        SwingTrajectory(START, END, 0.0, 1.0, -0.01)


def test_values_are_the_vector_formula_element_by_element() -> None:
    """The floats the walk reads every step are the module docstring's formula computed
    on vectors (``xy0 + Δ s(σ)``, then the bump on z), to the last bit."""
    swing = SwingTrajectory(START, END, 1.0, 1.6, 0.03, 0.1)
    delta = END.position - START.position
    T = swing.duration
    travel = 1.0 - 2.0 * 0.1
    for t in np.linspace(0.95, 1.65, 71):
        tau = (t - 1.0) / T
        s, ds, d2s = min_jerk_scalar((tau - 0.1) / travel)
        b, db, d2b = bump_scalar(tau)
        t_travel = travel * T
        p = START.position + delta * s
        v = delta * (ds * (1.0 / t_travel))
        a = delta * (d2s * (1.0 / t_travel**2))
        p[2] += 0.03 * b
        v[2] += 0.03 * db / T
        a[2] += 0.03 * d2b / T**2
        got = swing.values(float(t))
        np.testing.assert_array_equal(got.position, p)
        np.testing.assert_array_equal(got.velocity, v)
        np.testing.assert_array_equal(got.acceleration, a)
        sample = swing.sample(float(t))
        np.testing.assert_array_equal(sample.position, p)
        assert sample.yaw == got.yaw == START.yaw + (END.yaw - START.yaw) * s
