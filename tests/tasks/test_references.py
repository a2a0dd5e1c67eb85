"""References: boundary conditions, continuity, and derivatives equal to finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.errors import CompileError
from lqpscen.tasks import (
    Attached,
    Fixed,
    FixedRotation,
    RefSample,
    RotationTrajectory,
    RotationWaypoints,
    Trajectory,
    Waypoints,
    time_scaling,
)
from lqpscen.tasks.references import StackedReference

H = 1e-5
R0 = pin.rpy.rpyToMatrix(0.1, 0.2, -0.3)
R1 = pin.rpy.rpyToMatrix(-0.5, 0.4, 1.2)


def _fd_vector(ref: object, t: float) -> tuple[np.ndarray, np.ndarray]:
    p, m = ref.sample(t + H), ref.sample(t - H)  # type: ignore[attr-defined]
    return (p.value - m.value) / (2 * H), (p.velocity - m.velocity) / (2 * H)


def _fd_rotation(ref: object, t: float) -> tuple[np.ndarray, np.ndarray]:
    p, m = ref.sample(t + H), ref.sample(t - H)  # type: ignore[attr-defined]
    # Ṙ = [ω]× R  ⇒  ω ≈ log(R(t+h) R(t−h)ᵀ) / 2h (world axes)
    return pin.log3(p.value @ m.value.T) / (2 * H), (p.velocity - m.velocity) / (2 * H)


@pytest.mark.parametrize("profile", ["min_jerk", "linear"])
def test_time_scaling_derivatives(profile: str) -> None:
    T = 1.7
    for tau in np.linspace(0.05, 0.95, 7):
        s, ds, dds = time_scaling(profile, tau, T)
        sp, dsp, _ = time_scaling(profile, tau + H / T, T)
        sm, dsm, _ = time_scaling(profile, tau - H / T, T)
        assert abs(ds - (sp - sm) / (2 * H)) < 1e-7
        assert abs(dds - (dsp - dsm) / (2 * H)) < 1e-5
        assert 0.0 < s < 1.0


def test_min_jerk_boundary_conditions() -> None:
    start, target = np.array([0.1, -0.2, 0.3]), np.array([0.4, 0.0, -0.1])
    ref = Trajectory(start, target, t0=1.0, duration=2.0, profile="min_jerk")
    for t, value in ((1.0, start), (3.0, target), (0.0, start), (9.0, target)):
        s = ref.sample(t)
        np.testing.assert_allclose(s.value, value, atol=1e-15)
        np.testing.assert_allclose(s.velocity, 0.0, atol=1e-15)
        np.testing.assert_allclose(s.acceleration, 0.0, atol=1e-15)
    # just inside both ends velocity and acceleration tend to zero (C² junction with rest)
    for t in (1.0 + 1e-4, 3.0 - 1e-4):
        s = ref.sample(t)
        assert np.abs(s.velocity).max() < 1e-6 and np.abs(s.acceleration).max() < 1e-2
    mid = ref.sample(2.0)
    np.testing.assert_allclose(mid.value, 0.5 * (start + target), atol=1e-15)
    np.testing.assert_allclose(mid.velocity, 1.875 * (target - start) / 2.0)  # peak 15/8 Δ/T


@pytest.mark.parametrize("profile", ["min_jerk", "linear"])
def test_trajectory_velocity_and_acceleration_are_derivatives(profile: str) -> None:
    ref = Trajectory([0.0, 1.0], [2.0, -1.0], t0=0.5, duration=1.5, profile=profile)
    for t in np.linspace(0.6, 1.9, 6):
        dv, da = _fd_vector(ref, t)
        s = ref.sample(t)
        np.testing.assert_allclose(s.velocity, dv, atol=1e-7)
        np.testing.assert_allclose(s.acceleration, da, atol=1e-5)


@pytest.mark.parametrize("profile", ["min_jerk", "linear"])
def test_rotation_trajectory_slerp(profile: str) -> None:
    ref = RotationTrajectory(R0, R1, t0=0.2, duration=1.0, profile=profile)
    np.testing.assert_allclose(ref.sample(0.2).value, R0, atol=1e-14)
    np.testing.assert_allclose(ref.sample(1.2).value, R1, atol=1e-12)
    np.testing.assert_allclose(ref.sample(5.0).value, R1, atol=1e-12)
    # the midpoint is the geodesic midpoint: equal angles to both ends
    mid = ref.sample(0.7).value  # s = 1/2 at the middle for both profiles
    a0 = np.linalg.norm(pin.log3(R0.T @ mid))
    a1 = np.linalg.norm(pin.log3(mid.T @ R1))
    assert abs(a0 - a1) < 1e-12
    for t in np.linspace(0.3, 1.1, 5):
        w, dw = _fd_rotation(ref, t)
        s = ref.sample(t)
        np.testing.assert_allclose(s.velocity, w, atol=1e-7)
        np.testing.assert_allclose(s.acceleration, dw, atol=1e-5)


@pytest.mark.parametrize("profile", ["spline", "min_jerk"])
def test_waypoints_pass_through_and_are_c1(profile: str) -> None:
    times = [0.0, 0.5, 1.5, 2.0]
    values = [[0.0, 0.0], [0.3, -0.1], [0.1, 0.4], [0.2, 0.2]]
    ref = Waypoints(times, values, profile=profile)
    for t, v in zip(times, values, strict=True):
        np.testing.assert_allclose(ref.sample(t).value, v, atol=1e-14)
    np.testing.assert_allclose(ref.sample(-1.0).value, values[0])
    np.testing.assert_allclose(ref.sample(3.0).value, values[-1])
    for t in times:  # continuity of value and velocity across every waypoint (and both ends)
        before, after = ref.sample(t - 1e-9), ref.sample(t + 1e-9)
        np.testing.assert_allclose(before.value, after.value, atol=1e-8)
        np.testing.assert_allclose(before.velocity, after.velocity, atol=1e-6)
    for t in (0.2, 0.9, 1.7):
        dv, da = _fd_vector(ref, t)
        np.testing.assert_allclose(ref.sample(t).velocity, dv, atol=1e-7)
        np.testing.assert_allclose(ref.sample(t).acceleration, da, atol=1e-4)
    if profile == "spline":  # passes an inner waypoint without stopping
        assert np.abs(ref.sample(0.5).velocity).max() > 0.1


def test_linear_waypoints_are_piecewise_linear() -> None:
    ref = Waypoints([0.0, 1.0, 3.0], [[0.0], [1.0], [0.0]], profile="linear")
    np.testing.assert_allclose(ref.sample(0.25).value, [0.25])
    np.testing.assert_allclose(ref.sample(2.0).velocity, [-0.5])


def test_rotation_waypoints() -> None:
    R2 = pin.rpy.rpyToMatrix(0.0, 0.0, 0.3)
    ref = RotationWaypoints([0.0, 1.0, 2.0], [R0, R1, R2])
    for t, R in ((0.0, R0), (1.0, R1), (2.0, R2), (7.0, R2)):
        np.testing.assert_allclose(ref.sample(t).value, R, atol=1e-12)
    w, _ = _fd_rotation(ref, 1.4)
    np.testing.assert_allclose(ref.sample(1.4).velocity, w, atol=1e-7)


def test_fixed_and_attached() -> None:
    f = Fixed([1.0, 2.0])
    assert f.shape == (2,) and np.all(f.sample(3.0).velocity == 0)
    with pytest.raises(ValueError):
        f.sample(0.0).value[0] = 5.0  # shared, read-only
    fr = FixedRotation(R0)
    np.testing.assert_array_equal(fr.sample(1.0).value, R0)
    a = Attached(lambda t: RefSample(np.array([t, 0, 0]), np.array([1.0, 0, 0]), np.zeros(3)), (3,))
    np.testing.assert_array_equal(a.sample(2.5).value, [2.5, 0, 0])


def test_bad_references_raise() -> None:
    with pytest.raises(
        CompileError, match="unknown trajectory profile 'cubic' \\(choices: min_jerk, linear\\)"
    ):
        Trajectory([0], [1], 0.0, 1.0, profile="cubic")
    with pytest.raises(CompileError, match="differ in size"):
        Trajectory([0], [1, 2], 0.0, 1.0)
    with pytest.raises(CompileError, match="duration must be >= 0"):
        Trajectory([0], [1], 0.0, -1.0)
    with pytest.raises(CompileError, match="increase strictly"):
        Waypoints([0.0, 0.0], [[0.0], [1.0]])
    with pytest.raises(CompileError, match="not a rotation matrix"):
        FixedRotation(2 * np.eye(3))
    with pytest.raises(CompileError, match="finite vector"):
        Fixed([np.nan])


def test_zero_duration_is_a_step() -> None:
    ref = Trajectory([0.0], [1.0], t0=1.0, duration=0.0)
    assert ref.sample(0.999).value[0] == 0.0 and ref.sample(1.0).value[0] == 1.0


def test_held_ends_are_computed_once_and_shared_read_only() -> None:
    """Before t0 and after the end a trajectory is at rest: the same sample every step
    (the formula's own numbers), which nobody can edit."""
    start, target = np.array([0.1, -0.2]), np.array([0.4, 0.3])
    traj = Trajectory(start, target, t0=1.0, duration=2.0)
    before, after = traj.sample(0.5), traj.sample(3.5)
    assert traj.sample(0.9) is before and traj.sample(7.0) is after
    np.testing.assert_array_equal(after.value, start + 1.0 * (target - start))
    np.testing.assert_array_equal(before.value, start + 0.0 * (target - start))
    for sample in (before, after):
        np.testing.assert_array_equal(sample.velocity, 0.0)
        np.testing.assert_array_equal(sample.acceleration, 0.0)
        assert not any(a.flags.writeable for a in sample)
    moving = traj.sample(2.0)
    assert moving is not traj.sample(2.0) and moving.value.flags.writeable
    wp = Waypoints([0.0, 1.0], [[0.0, 1.0], [2.0, 3.0]], profile="linear")
    assert wp.sample(-1.0) is wp.sample(0.0) and wp.sample(5.0) is wp.sample(1.0)
    np.testing.assert_array_equal(wp.sample(5.0).value, [2.0, 3.0])
    with pytest.raises(ValueError, match="read-only"):
        wp.sample(5.0).value[0] = 1.0


def test_a_stack_of_unchanged_parts_is_reused_and_of_moving_parts_recomputed() -> None:
    fixed = StackedReference(Fixed([1.0, 2.0, 3.0]), Fixed([4.0, 5.0, 6.0]))
    assert fixed.sample(0.0) is fixed.sample(1.0)
    np.testing.assert_array_equal(fixed.sample(0.0).value, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    traj = Trajectory([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], t0=0.0, duration=1.0)
    moving = StackedReference(Fixed([1.0, 2.0, 3.0]), traj)
    for t in (0.25, 0.5, 0.5, 2.0):
        got, part = moving.sample(t), traj.sample(t)
        np.testing.assert_array_equal(got.value, np.concatenate(([1.0, 2.0, 3.0], part.value)))
        np.testing.assert_array_equal(got.velocity[3:], part.velocity)
        np.testing.assert_array_equal(got.acceleration[3:], part.acceleration)


# ------------------------------------------------------------- a move that starts moving
def _restart(t0: float = 1.3) -> tuple[Trajectory, Trajectory]:
    """A min-jerk move retargeted half-way (``t0``) by a move that continues it."""
    old = Trajectory([0.0, 0.2, -0.1], [0.3, -0.1, 0.2], t0=0.5, duration=1.5)
    s = old.sample(t0)
    new = Trajectory(
        s.value,
        [0.1, 0.4, 0.0],
        t0=t0,
        duration=1.2,
        start_velocity=s.velocity,
        start_acceleration=s.acceleration,
    )
    return old, new


def test_a_move_that_starts_moving_continues_the_old_one_to_second_order() -> None:
    t0 = 1.3
    old, new = _restart(t0)
    a, b = old.sample(t0), new.sample(t0)
    assert np.abs(a.velocity).max() > 0.1 and np.abs(a.acceleration).max() > 0.1  # mid-move
    for x, y in zip(a, b, strict=True):
        np.testing.assert_allclose(y, x, atol=1e-15)
    # one-sided finite differences of the new move at its start equal the old move's rates
    h = 1e-6
    p1, p2 = new.sample(t0 + h), new.sample(t0 + 2 * h)
    np.testing.assert_allclose((p1.value - b.value) / h, a.velocity, atol=1e-5)
    np.testing.assert_allclose((p2.velocity - b.velocity) / (2 * h), a.acceleration, atol=1e-4)
    # across the restart: the spliced reference has no jump in value, velocity or acceleration
    before, after = old.sample(t0 - 1e-7), new.sample(t0 + 1e-7)
    for x, y, tol in zip(before, after, (1e-7, 1e-6, 1e-4), strict=True):
        np.testing.assert_allclose(y, x, atol=tol)


def test_a_move_that_starts_moving_has_its_derivatives_and_ends_at_rest_on_target() -> None:
    _, new = _restart()
    for t in np.linspace(1.35, 2.45, 6):
        dv, da = _fd_vector(new, t)
        s = new.sample(t)
        np.testing.assert_allclose(s.velocity, dv, atol=1e-7)
        np.testing.assert_allclose(s.acceleration, da, atol=1e-5)
    end = new.sample(1.3 + 1.2 - 1e-9)
    np.testing.assert_allclose(end.value, [0.1, 0.4, 0.0], atol=1e-9)
    np.testing.assert_allclose(end.velocity, 0.0, atol=1e-7)
    np.testing.assert_allclose(end.acceleration, 0.0, atol=1e-6)
    after = new.sample(3.0)
    np.testing.assert_allclose(after.value, [0.1, 0.4, 0.0], atol=0.0)


def test_a_move_that_starts_moving_is_the_least_jerk_one() -> None:
    """Against the quintic solved from its six boundary conditions (the minimum-jerk
    solution, x⁽⁶⁾ = 0) on one axis: the same polynomial."""
    T, x0, v0, a0, x1 = 0.8, 0.1, -0.7, 3.0, 0.5
    ref = Trajectory([x0], [x1], t0=0.0, duration=T, start_velocity=[v0], start_acceleration=[a0])
    rows = []
    for t, d in ((0.0, 0), (0.0, 1), (0.0, 2), (T, 0), (T, 1), (T, 2)):
        rows.append([_dpow(k, d, t) for k in range(6)])
    c = np.linalg.solve(np.array(rows), [x0, v0, a0, x1, 0.0, 0.0])
    for t in np.linspace(0.05, 0.75, 8):
        assert abs(ref.sample(t).value[0] - np.polyval(c[::-1], t)) < 1e-12
    # with a start at rest it is the plain min-jerk move, bit for bit
    rest = Trajectory([x0], [x1], 0.0, T, start_velocity=[0.0], start_acceleration=[0.0])
    plain = Trajectory([x0], [x1], 0.0, T)
    for t in (0.1, 0.4, 0.7):
        assert all(
            np.array_equal(p, q) for p, q in zip(rest.sample(t), plain.sample(t), strict=True)
        )


def _dpow(k: int, d: int, t: float) -> float:
    """d-th derivative of t**k."""
    if d > k:
        return 0.0
    coef = float(np.prod(np.arange(k - d + 1, k + 1)))
    return coef * t ** (k - d)


def test_a_start_rate_of_the_wrong_size_raises() -> None:
    with pytest.raises(CompileError, match="start velocity has size 2, the start 1"):
        Trajectory([0.0], [1.0], 0.0, 1.0, start_velocity=[0.0, 1.0])
