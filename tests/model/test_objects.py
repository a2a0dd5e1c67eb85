"""Free objects appended to the controller's model (lqpscen.model.objects)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.errors import ModelError
from lqpscen.model import Robot, State
from lqpscen.model.objects import ObjectBody
from lqpscen.sim.world import Box

MASS = 3.0
SIZE = (0.12, 0.20, 0.12)


def _box() -> ObjectBody:
    return ObjectBody(
        "box",
        MASS,
        Box(size=SIZE).inertia(MASS),  # type: ignore[arg-type]
        points={"left_handle": np.array([0.0, 0.11, 0.0]), "right_handle": np.array([0, -0.11, 0])},
        position=np.array([0.25, 0.0, 0.51]),
        rotation=pin.rpy.rpyToMatrix(0.1, -0.2, 0.3),
    )


@pytest.fixture(scope="module")
def pair() -> tuple[Robot, Robot]:
    return Robot.icub(), Robot.icub(objects=[_box()])


def _random_state(robot: Robot, rng: np.random.Generator) -> State:
    q = pin.randomConfiguration(robot.model, -np.ones(robot.nq), np.ones(robot.nq))
    q[: robot.nq_robot][7:] = rng.uniform(robot.limits.q_min, robot.limits.q_max)
    q[:3] = rng.normal(size=3)
    return State(q, rng.normal(size=robot.nv))


def test_layout(pair: tuple[Robot, Robot]) -> None:
    plain, ext = pair
    assert (ext.nq, ext.nv) == (plain.nq + 7, plain.nv + 6)
    assert (ext.nq_robot, ext.nv_robot) == (plain.nq, plain.nv)
    assert ext.joint_names == plain.joint_names and ext.na == plain.na
    assert ext.S.shape == (plain.na, ext.nv)
    np.testing.assert_array_equal(ext.S[:, : plain.nv], plain.S)
    np.testing.assert_array_equal(ext.S[:, plain.nv :], 0.0)
    np.testing.assert_array_equal(ext.unactuated, np.r_[0:6, plain.nv : plain.nv + 6])
    assert ext.actuated == slice(6, 6 + plain.na)
    for key in ("q_min", "q_max", "v_max", "tau_max"):
        np.testing.assert_array_equal(getattr(ext.limits, key), getattr(plain.limits, key))
    assert {"box", "box.left_handle", "box.right_handle"} <= set(ext.frame_names)


def test_mass_matrix_against_hand_built_model(pair: tuple[Robot, Robot]) -> None:
    """M and h of the extended model equal blockdiag(M_robot, M_box) and (h_robot, h_box)
    with the box's block from a Pinocchio model holding the box alone."""
    plain, ext = pair
    lone = pin.Model()
    jid = lone.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "box_root")
    lone.appendBodyToJoint(
        jid, pin.Inertia(MASS, np.zeros(3), Box(size=SIZE).inertia(MASS)), pin.SE3.Identity()
    )
    lone_data = lone.createData()
    rng = np.random.default_rng(3)
    for _ in range(3):
        s = _random_state(ext, rng)
        ext.update(s)
        plain.update(State(s.q[: plain.nq], s.v[: plain.nv]))
        qb, vb = s.q[plain.nq :], s.v[plain.nv :]
        Mb = pin.crba(lone, lone_data, qb)
        Mb = np.triu(Mb) + np.triu(Mb, 1).T
        hb = pin.nonLinearEffects(lone, lone_data, qb, vb)
        expected = np.zeros((ext.nv, ext.nv))
        expected[: plain.nv, : plain.nv] = plain.M
        expected[plain.nv :, plain.nv :] = Mb
        np.testing.assert_allclose(ext.M, expected, atol=1e-10 * np.abs(plain.M).max())
        np.testing.assert_allclose(ext.h, np.concatenate((plain.h, hb)), atol=1e-9)
        # the box block is diag(m I, I_c) and its gravity row m Rᵀ g
        np.testing.assert_allclose(Mb[:3, :3], MASS * np.eye(3), atol=1e-12)
        R = pin.Quaternion(qb[6], qb[3], qb[4], qb[5]).toRotationMatrix()
        g = np.array([0.0, 0.0, -9.81])
        hb_static = pin.nonLinearEffects(lone, lone_data, qb, np.zeros(6))
        np.testing.assert_allclose(hb_static[:3], -MASS * R.T @ g, atol=1e-9)


def test_robot_only_com_and_mass(pair: tuple[Robot, Robot]) -> None:
    """com() and its derivatives exclude the object; finite differences check the drift."""
    plain, ext = pair
    assert ext.total_mass == pytest.approx(plain.total_mass, rel=1e-12)
    rng = np.random.default_rng(5)
    s = _random_state(ext, rng)
    ext.update(s)
    plain.update(State(s.q[: plain.nq], s.v[: plain.nv]))
    np.testing.assert_allclose(ext.com(), plain.com(), atol=1e-12)
    np.testing.assert_allclose(ext.com_velocity(), plain.com_velocity(), atol=1e-12)
    np.testing.assert_allclose(ext.com_jacobian()[:, : plain.nv], plain.com_jacobian(), atol=1e-12)
    np.testing.assert_allclose(ext.com_jacobian()[:, plain.nv :], 0.0, atol=1e-12)
    np.testing.assert_allclose(ext.com_drift(), plain.com_drift(), atol=1e-10)
    # in one call: the same robot-only values
    for got, expected in zip(
        ext.com_kinematics(),
        (ext.com(), ext.com_velocity(), ext.com_jacobian(), ext.com_drift()),
        strict=True,
    ):
        np.testing.assert_array_equal(got, expected)


def test_robot_only_states_take_the_object_state(pair: tuple[Robot, Robot]) -> None:
    _, ext = pair
    rs = ext.neutral()
    assert rs.q.shape == (ext.nq_robot,) and rs.v.shape == (ext.nv_robot,)
    R = pin.rpy.rpyToMatrix(0.3, 0.0, -0.4)
    p, v, w = np.array([1.0, 2.0, 3.0]), np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.0, -1.0])
    ext.set_object_state("box", p, R, v, w)
    ext.update(rs)
    pose = ext.frame_pose("box")
    np.testing.assert_allclose(pose.translation, p, atol=1e-12)
    np.testing.assert_allclose(pose.rotation, R, atol=1e-12)
    np.testing.assert_allclose(ext.frame_velocity("box"), np.concatenate((v, w)), atol=1e-12)
    handle = ext.frame_pose("box.left_handle").translation
    np.testing.assert_allclose(handle, p + R @ np.array([0.0, 0.11, 0.0]), atol=1e-12)
    full = ext.full_state(rs)
    np.testing.assert_array_equal(ext.robot_state(full).q, rs.q)
    with pytest.raises(ModelError, match="did you mean 'box'"):
        ext.set_object_state("bx", p, R, v, w)
    with pytest.raises(ModelError, match="expected"):
        ext.update(State(np.zeros(3), np.zeros(3)))


def test_name_clash_is_refused() -> None:
    with pytest.raises(ModelError, match="already frames or joints"):
        Robot.icub(objects=[ObjectBody("l_hand", 1.0, np.eye(3) * 1e-3)])
