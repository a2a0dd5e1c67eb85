"""The Pinocchio ↔ DART state mapping on its own: round trips, basis change, quaternions."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.errors import SimulationError
from lqpscen.sim.mapping import (
    dart_to_pin,
    pin_to_dart,
    quat_to_rotation,
    quat_to_rotvec,
    rotation_to_quat,
    rotvec_to_quat,
    velocity_basis,
)


def _random_pin_state(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    if quat[3] < 0:
        quat = -quat
    q = np.concatenate([rng.uniform(-2, 2, 3), quat, rng.uniform(-3, 3, n)])
    return q, rng.normal(size=6 + n)


@pytest.mark.parametrize("seed", range(20))
def test_pin_dart_pin_round_trip(seed: int) -> None:
    rng = np.random.default_rng(seed)
    q, v = _random_pin_state(rng, 5)
    q2, v2 = dart_to_pin(*pin_to_dart(q, v))
    np.testing.assert_allclose(q2, q, rtol=0, atol=1e-14)
    np.testing.assert_allclose(v2, v, rtol=0, atol=1e-14)


@pytest.mark.parametrize("seed", range(20))
def test_dart_pin_dart_round_trip(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    axis = rng.normal(size=3)
    angle = rng.uniform(0.0, np.pi - 1e-6)  # log3 returns angles in [0, π]
    rotvec = axis / np.linalg.norm(axis) * angle
    positions = np.concatenate([rotvec, rng.normal(size=3), rng.normal(size=4)])
    velocities = rng.normal(size=10)
    p2, w2 = pin_to_dart(*dart_to_pin(positions, velocities))
    np.testing.assert_allclose(p2, positions, rtol=0, atol=1e-12)
    np.testing.assert_allclose(w2, velocities, rtol=0, atol=1e-14)


@pytest.mark.parametrize("seed", range(10))
def test_velocity_map_is_the_documented_basis_change(seed: int) -> None:
    rng = np.random.default_rng(200 + seed)
    q, v = _random_pin_state(rng, 3)
    _, vel = pin_to_dart(q, v)
    basis = velocity_basis(quat_to_rotation(q[3:7]), v.size)
    np.testing.assert_allclose(vel, basis @ v, rtol=0, atol=1e-14)
    # ω_W = R ω_B and ṗ = R v_B: the world-frame velocities Pinocchio itself reports
    model = pin.Model()
    model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")
    data = model.createData()
    pin.forwardKinematics(model, data, q[:7], v[:6])
    world = pin.getVelocity(model, data, 1, pin.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(vel[0:3], world.angular, atol=1e-14)
    np.testing.assert_allclose(vel[3:6], world.linear, atol=1e-14)
    # and the DART rotation vector is the rotation's logarithm
    np.testing.assert_allclose(pin.exp3(pin_to_dart(q, v)[0][:3]), data.oMi[1].rotation, atol=1e-14)


def test_quaternion_conversions_agree_with_pinocchio_on_every_branch() -> None:
    rng = np.random.default_rng(7)
    # near-π rotations about each axis exercise the non-trace branches of Shepperd's method
    rotations = [pin.exp3(np.array(a) * (np.pi - 1e-3)) for a in np.eye(3)]
    rotations += [pin.exp3(rng.normal(size=3)) for _ in range(50)]
    for rotation in rotations:
        quat = rotation_to_quat(rotation)
        assert quat[3] >= 0.0
        np.testing.assert_allclose(np.linalg.norm(quat), 1.0, atol=1e-15)
        np.testing.assert_allclose(quat_to_rotation(quat), rotation, atol=1e-14)
        expected = pin.Quaternion(rotation).coeffs()
        expected = expected if expected[3] >= 0 else -expected
        np.testing.assert_allclose(quat, expected, atol=1e-14)


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-9, 1e-7, 1e-3, 1.0, 3.0, np.pi - 1e-9])
def test_rotation_vector_conversions_match_log3_and_exp3(angle: float) -> None:
    rng = np.random.default_rng(int(angle * 1e3))
    axis = rng.normal(size=3)
    rotvec = axis / np.linalg.norm(axis) * angle
    quat = rotvec_to_quat(rotvec)
    np.testing.assert_allclose(quat_to_rotation(quat), pin.exp3(rotvec), rtol=0, atol=1e-15)
    np.testing.assert_allclose(quat_to_rotvec(quat), rotvec, rtol=1e-14, atol=1e-20)
    # and against the matrix logarithm, away from π where log3 itself is accurate
    if angle < 3.0:
        np.testing.assert_allclose(quat_to_rotvec(quat), pin.log3(pin.exp3(rotvec)), atol=1e-14)
    # -q is the same rotation: the rotation vector must not change
    np.testing.assert_allclose(quat_to_rotvec(-quat), rotvec, rtol=1e-14, atol=1e-20)


def test_fixed_base_is_identity() -> None:
    q, v = np.arange(4.0), -np.arange(4.0)
    p, w = pin_to_dart(q, v, floating_base=False)
    np.testing.assert_array_equal(p, q)
    np.testing.assert_array_equal(w, v)
    q2, v2 = dart_to_pin(p, w, floating_base=False)
    np.testing.assert_array_equal(q2, q)
    np.testing.assert_array_equal(v2, v)


def test_bad_shapes_and_quaternions_raise_simulation_error() -> None:
    with pytest.raises(SimulationError, match="nq = nv \\+ 1"):
        pin_to_dart(np.zeros(7), np.zeros(7))
    with pytest.raises(SimulationError, match="not a rotation"):
        pin_to_dart(np.zeros(8), np.zeros(7))
    with pytest.raises(SimulationError, match="differ in size"):
        dart_to_pin(np.zeros(6), np.zeros(7))
