"""Robot.update and its accessors against Pinocchio's own algorithms and finite differences."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.model import Robot, State

RS = Callable[[Robot, int], State]

SEEDS = [0, 1, 2]
FRAMES = ["l_hand", "r_sole", "chest", "head", "root_link"]
EPS = 1e-6


def _moved(robot: Robot, state: State, dq: np.ndarray, eps: float) -> State:
    return State(pin.integrate(robot.model, state.q, dq * eps), state.v)


def _at(robot: Robot, state: State) -> Robot:
    robot.update(state)
    return robot


@pytest.mark.parametrize("seed", SEEDS)
def test_mass_matrix_and_nonlinear_effects_match_rnea(
    icub: Robot, seed: int, random_state: RS
) -> None:
    s = random_state(icub, seed)
    icub.update(s)
    np.testing.assert_array_equal(icub.M, icub.M.T)
    assert np.linalg.eigvalsh(icub.M).min() > 0.0
    vdot = np.random.default_rng(seed + 100).normal(size=icub.nv)
    tau = pin.rnea(icub.model, icub.model.createData(), s.q, s.v, vdot)
    np.testing.assert_allclose(icub.M @ vdot + icub.h, tau, atol=1e-9 * max(1.0, np.abs(tau).max()))
    np.testing.assert_array_equal(icub.q, s.q)
    np.testing.assert_array_equal(icub.v, s.v)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("frame", FRAMES)
def test_frame_jacobian_matches_finite_differences(
    icub: Robot, seed: int, frame: str, random_state: RS
) -> None:
    s = random_state(icub, seed)
    dq = np.random.default_rng(seed + 7).normal(size=icub.nv)
    J = _at(icub, s).frame_jacobian(frame)
    plus = _at(icub, _moved(icub, s, dq, EPS)).frame_pose(frame)
    minus = _at(icub, _moved(icub, s, dq, -EPS)).frame_pose(frame)
    lin = (plus.translation - minus.translation) / (2 * EPS)
    ang = pin.log3(plus.rotation @ minus.rotation.T) / (2 * EPS)
    np.testing.assert_allclose(J @ dq, np.concatenate((lin, ang)), atol=1e-6)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("frame", FRAMES)
def test_frame_velocity_and_drift(icub: Robot, seed: int, frame: str, random_state: RS) -> None:
    """velocity = J v; drift = d/dt (J(q) v) along q̇ = v with v fixed (v̇ = 0)."""
    s = random_state(icub, seed)
    icub.update(s)
    J, vel, drift = icub.frame_jacobian(frame), icub.frame_velocity(frame), icub.frame_drift(frame)
    np.testing.assert_allclose(vel, J @ s.v, atol=1e-12)
    Jp = _at(icub, _moved(icub, s, s.v, EPS)).frame_jacobian(frame)
    Jm = _at(icub, _moved(icub, s, s.v, -EPS)).frame_jacobian(frame)
    np.testing.assert_allclose(
        drift, (Jp - Jm) @ s.v / (2 * EPS), atol=2e-5 * max(1, np.abs(drift).max())
    )


@pytest.mark.parametrize("seed", SEEDS)
def test_point_quantities_match_a_frame_placed_at_the_point(seed: int, random_state: RS) -> None:
    """A frame added at the offset gives Pinocchio's own classical acceleration and Jacobian."""
    robot = Robot.icub()
    offset = np.array([0.03, -0.02, 0.05])
    parent = robot.model.frames[robot.frame_id("l_hand")]
    model = robot.model.copy()
    placement = parent.placement * pin.SE3(np.eye(3), offset)
    fid = model.addFrame(pin.Frame("pt", parent.parentJoint, placement, pin.FrameType.OP_FRAME))
    data = model.createData()
    s = random_state(robot, seed)
    robot.update(s)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    pin.forwardKinematics(model, data, s.q, s.v, np.zeros(robot.nv))
    pin.computeJointJacobians(model, data, s.q)
    pin.updateFramePlacements(model, data)
    np.testing.assert_allclose(
        robot.point_position("l_hand", offset), data.oMf[fid].translation, atol=1e-12
    )
    np.testing.assert_allclose(
        robot.point_jacobian("l_hand", offset),
        pin.getFrameJacobian(model, data, fid, lwa)[:3],
        atol=1e-12,
    )
    np.testing.assert_allclose(
        robot.point_velocity("l_hand", offset),
        pin.getFrameVelocity(model, data, fid, lwa).linear,
        atol=1e-12,
    )
    np.testing.assert_allclose(
        robot.point_drift("l_hand", offset),
        pin.getFrameClassicalAcceleration(model, data, fid, lwa).linear,
        atol=1e-10,
    )


@pytest.mark.parametrize("seed", SEEDS)
def test_point_jacobian_and_drift_finite_differences(
    icub: Robot, seed: int, random_state: RS
) -> None:
    s = random_state(icub, seed)
    off = np.array([0.1, 0.0, -0.02])
    dq = np.random.default_rng(seed + 3).normal(size=icub.nv)
    J = _at(icub, s).point_jacobian("r_hand", off)
    drift = icub.point_drift("r_hand", off)
    p_plus = _at(icub, _moved(icub, s, dq, EPS)).point_position("r_hand", off)
    p_minus = _at(icub, _moved(icub, s, dq, -EPS)).point_position("r_hand", off)
    np.testing.assert_allclose(J @ dq, (p_plus - p_minus) / (2 * EPS), atol=1e-6)
    v_plus = _at(icub, _moved(icub, s, s.v, EPS)).point_velocity("r_hand", off)
    v_minus = _at(icub, _moved(icub, s, s.v, -EPS)).point_velocity("r_hand", off)
    np.testing.assert_allclose(
        drift, (v_plus - v_minus) / (2 * EPS), atol=2e-5 * max(1, np.abs(drift).max())
    )


@pytest.mark.parametrize("seed", SEEDS)
def test_com_jacobian_velocity_and_drift(icub: Robot, seed: int, random_state: RS) -> None:
    s = random_state(icub, seed)
    dq = np.random.default_rng(seed + 5).normal(size=icub.nv)
    icub.update(s)
    J, vel, drift = icub.com_jacobian(), icub.com_velocity(), icub.com_drift()
    np.testing.assert_allclose(vel, J @ s.v, atol=1e-12)
    c_plus = _at(icub, _moved(icub, s, dq, EPS)).com()
    c_minus = _at(icub, _moved(icub, s, dq, -EPS)).com()
    np.testing.assert_allclose(J @ dq, (c_plus - c_minus) / (2 * EPS), atol=1e-6)
    v_plus = _at(icub, _moved(icub, s, s.v, EPS)).com_velocity()
    v_minus = _at(icub, _moved(icub, s, s.v, -EPS)).com_velocity()
    np.testing.assert_allclose(
        drift, (v_plus - v_minus) / (2 * EPS), atol=2e-5 * max(1, np.abs(drift).max())
    )


def test_com_of_the_free_floating_robot_integrates_gravity(icub: Robot, random_state: RS) -> None:
    """Newton for the whole body: with no contact force, M v̇ + h = Sᵀτ and τ = 0 give c̈ = g."""
    s = random_state(icub, 4)
    icub.update(s)
    vdot = np.linalg.solve(icub.M, -icub.h)
    np.testing.assert_allclose(
        icub.com_jacobian() @ vdot + icub.com_drift(), [0, 0, -9.81], atol=1e-8
    )


def test_integrate_is_semi_implicit_euler(icub: Robot, random_state: RS) -> None:
    s = random_state(icub, 9)
    vdot = np.random.default_rng(9).normal(size=icub.nv)
    out = icub.integrate(s, vdot, 0.01)
    np.testing.assert_allclose(out.v, s.v + 0.01 * vdot)
    np.testing.assert_allclose(pin.difference(icub.model, s.q, out.q), 0.01 * out.v, atol=1e-12)
    assert abs(np.linalg.norm(out.q[3:7]) - 1.0) < 1e-12


def test_accessors_before_update_raise() -> None:
    from lqpscen.errors import ModelError

    fresh = Robot.icub(floating_base=False)
    with pytest.raises(ModelError, match="update"):
        fresh.frame_jacobian("l_hand")
    with pytest.raises(ModelError, match="shapes"):
        fresh.update(State(np.zeros(3), np.zeros(3)))


@pytest.mark.parametrize("seed", SEEDS)
def test_batched_accessors_equal_the_single_ones(icub: Robot, seed: int, random_state: RS) -> None:
    """points_kinematics/frame_kinematics are vectorised forms of the FD-checked accessors."""
    icub.update(random_state(icub, seed))
    pts = icub.contact_points("l_foot").points
    pk = icub.points_kinematics("l_foot", pts)
    for i, off in enumerate(pts):
        np.testing.assert_allclose(pk.positions[i], icub.point_position("l_foot", off), atol=1e-14)
        np.testing.assert_allclose(pk.velocities[i], icub.point_velocity("l_foot", off), atol=1e-12)
        rows = slice(3 * i, 3 * i + 3)
        np.testing.assert_allclose(
            pk.jacobian[rows], icub.point_jacobian("l_foot", off), atol=1e-14
        )
        np.testing.assert_allclose(pk.drift[rows], icub.point_drift("l_foot", off), atol=1e-10)
    fk = icub.frame_kinematics("chest")
    assert fk.pose.isApprox(icub.frame_pose("chest"))
    np.testing.assert_array_equal(fk.velocity, icub.frame_velocity("chest"))
    np.testing.assert_array_equal(fk.jacobian, icub.frame_jacobian("chest"))
    np.testing.assert_array_equal(fk.drift, icub.frame_drift("chest"))


@pytest.mark.parametrize("seed", SEEDS)
def test_mass_matrix_is_pinocchios_upper_triangle_mirrored(
    icub: Robot, seed: int, random_state: RS
) -> None:
    """Pinocchio writes only M's upper triangle; the update mirrors it, entry for entry."""
    icub.update(random_state(icub, seed))
    upper = np.triu(icub.data.M)
    np.testing.assert_array_equal(np.triu(icub.M), upper)
    np.testing.assert_array_equal(icub.M, upper + np.triu(upper, 1).T)


@pytest.mark.parametrize("seed", SEEDS)
def test_accessors_by_frame_id_and_in_one_call_equal_the_named_ones(
    icub: Robot, seed: int, random_state: RS
) -> None:
    """A task looks its frame up once and asks by id; the CoM task reads its four
    quantities in one call: the same numbers, bit for bit."""
    icub.update(random_state(icub, seed))
    fid = icub.frame_id("r_sole")
    by_name, by_id = icub.frame_kinematics("r_sole"), icub.frame_kinematics(fid)
    assert by_id.pose == by_name.pose
    for a, b in zip(by_id[1:], by_name[1:], strict=True):
        np.testing.assert_array_equal(a, b)
    pts = icub.contact_points("r_foot").points
    for got, expected in zip(
        icub.points_kinematics(icub.frame_id("r_foot"), pts),
        icub.points_kinematics("r_foot", pts),
        strict=True,
    ):
        np.testing.assert_array_equal(got, expected)
    c, c_dot, J, drift = icub.com_kinematics()
    np.testing.assert_array_equal(c, icub.com())
    np.testing.assert_array_equal(c_dot, icub.com_velocity())
    np.testing.assert_array_equal(J, icub.com_jacobian())
    np.testing.assert_array_equal(drift, icub.com_drift())
    c[:] = np.nan  # copies: the model's own values are untouched
    assert np.all(np.isfinite(icub.com()))
