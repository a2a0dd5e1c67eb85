"""The Pinocchio ↔ DART state mapping on its own: round trips, basis change, bad input.

The quaternion and rotation-vector conversions it uses are tested in tests/maths."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.errors import SimulationError
from lqpscen.maths.rotations import quat_to_matrix
from lqpscen.sim.mapping import dart_to_pin, pin_to_dart, velocity_basis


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
    basis = velocity_basis(quat_to_matrix(q[3:7]), v.size)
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
