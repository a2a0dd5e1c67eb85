"""DART's robot against Pinocchio's: mass, mass matrix, kinematics, forward dynamics.

The simulator must be the same rigid-body system as the controller's model once the
state is mapped (see lqpscen.sim.mapping); every check here compares the two.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.errors import ModelError, SimulationError
from lqpscen.maths.rotations import quat_to_matrix
from lqpscen.model import Robot, State
from lqpscen.sim import DartSimulator, SimSettings
from lqpscen.sim.mapping import velocity_basis

NO_GROUND = SimSettings(ground=False)
RandomState = Callable[[Robot, int], State]


@pytest.fixture(scope="module")
def sim(icub: Robot) -> Iterator[DartSimulator]:
    simulator = DartSimulator(
        icub.urdf_path, floating_base=True, settings=NO_GROUND, joint_names=icub.joint_names
    )
    yield simulator
    simulator.close()


def _pin_mass_matrix(robot: Robot, q: np.ndarray) -> np.ndarray:
    m = pin.crba(robot.model, robot.model.createData(), q)
    return np.triu(m) + np.triu(m, 1).T


def test_total_mass_equals_pinocchio(sim: DartSimulator, icub: Robot) -> None:
    pin_mass = sum(icub.model.inertias[i].mass for i in range(icub.model.njoints))
    assert pin_mass == pytest.approx(33.06, abs=0.01)
    # the pruned links and DART's default inertia (1e-15 kg per link) add nothing
    assert sim.robot_mass == pytest.approx(pin_mass, rel=1e-12)


def test_joint_order_and_consistency_settings(sim: DartSimulator, icub: Robot) -> None:
    skel = sim.robot_skeleton
    assert sim.joint_names == list(icub.joint_names)
    assert [skel.getDof(6 + i).getName() for i in range(icub.na)] == list(icub.joint_names)
    for i in range(skel.getNumDofs()):
        dof = skel.getDof(i)
        assert dof.getDampingCoefficient() == 0.0, dof.getName()
        assert dof.getSpringStiffness() == 0.0, dof.getName()
        assert dof.getCoulombFriction() == 0.0, dof.getName()
    assert not skel.getSelfCollisionCheck()


def test_collision_uses_urdf_collision_geometry(sim: DartSimulator) -> None:
    skel = sim.robot_skeleton
    for foot in ("l_foot", "r_foot"):
        colliding = [s for s in skel.getBodyNode(foot).getShapeNodes() if s.hasCollisionAspect()]
        assert len(colliding) == 1
        shape = colliding[0].getShape()
        assert shape.getType() == "BoxShape"
        np.testing.assert_allclose(shape.getSize(), [0.16, 0.072, 0.001])
    for body in skel.getBodyNodes():
        for node in body.getShapeNodes():
            # a visual mesh never collides: collision and visual geometry are separate nodes
            assert not (node.hasCollisionAspect() and node.hasVisualAspect()), node.getName()


@pytest.mark.parametrize("seed", range(6))
def test_mass_matrix_equals_pinocchio_after_mapping(
    sim: DartSimulator, icub: Robot, seed: int, random_state: RandomState
) -> None:
    state = random_state(icub, seed)
    sim.reset(state)
    m_dart = sim.robot_skeleton.getMassMatrix()
    basis = velocity_basis(quat_to_matrix(state.q[3:7]), icub.nv)
    # kinetic energy ½ vᵀMv is coordinate free and v_dart = T v_pin, so M_pin = Tᵀ M_dart T
    np.testing.assert_allclose(
        basis.T @ m_dart @ basis, _pin_mass_matrix(icub, state.q), atol=1e-10
    )


@pytest.mark.parametrize("seed", range(3))
def test_state_round_trips_through_the_simulator(
    sim: DartSimulator, icub: Robot, seed: int, random_state: RandomState
) -> None:
    state = random_state(icub, 10 + seed)
    sim.reset(state)
    back = sim.state()
    np.testing.assert_allclose(back.q, state.q, rtol=0, atol=1e-14)
    np.testing.assert_allclose(back.v, state.v, rtol=0, atol=1e-14)


@pytest.mark.parametrize("seed", range(3))
def test_link_poses_and_velocities_equal_pinocchio(
    sim: DartSimulator, icub: Robot, seed: int, random_state: RandomState
) -> None:
    state = random_state(icub, 20 + seed)
    sim.reset(state)
    model, data = icub.model, icub.model.createData()
    pin.forwardKinematics(model, data, state.q, state.v)
    pin.updateFramePlacements(model, data)
    checked = 0
    for body in sim.robot_skeleton.getBodyNodes():
        if not model.existFrame(body.getName()):
            continue
        fid = model.getFrameId(body.getName())
        placement = data.oMf[fid]
        transform = body.getWorldTransform()
        np.testing.assert_allclose(transform.translation(), placement.translation, atol=1e-12)
        np.testing.assert_allclose(transform.rotation(), placement.rotation, atol=1e-12)
        twist = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(body.getLinearVelocity(), twist.linear, atol=1e-11)
        np.testing.assert_allclose(body.getAngularVelocity(), twist.angular, atol=1e-11)
        checked += 1
    assert checked >= 30  # every moving link of the iCub has a Pinocchio frame


@pytest.mark.parametrize("seed", range(3))
def test_one_step_from_rest_follows_pinocchio_forward_dynamics(
    sim: DartSimulator, icub: Robot, seed: int, random_state: RandomState
) -> None:
    """From rest, with gravity and random torques and nothing to touch: DART's velocity
    after one step h is h·q̈ (semi-implicit Euler), and q̈ must be Pinocchio's ABA.
    Starting at rest removes the Coriolis terms and the basis change's time derivative,
    so the only discrepancy left is O(h²)."""
    rng = np.random.default_rng(30 + seed)
    start = random_state(icub, 30 + seed)
    start = State(start.q, np.zeros(icub.nv))
    tau = rng.normal(scale=5.0, size=icub.na)
    sim.reset(start)
    sim.set_torques(tau)
    sim.step(1)
    h = sim.time_step
    accel = pin.aba(icub.model, icub.model.createData(), start.q, start.v, icub.S.T @ tau)
    np.testing.assert_allclose(sim.state().v / h, accel, rtol=1e-4, atol=1e-4 * np.abs(accel).max())


def test_permuted_joint_order_maps_states_and_torques(
    icub: Robot, random_state: RandomState
) -> None:
    names = list(reversed(icub.joint_names))
    order = [icub.joint_names.index(n) for n in names]  # controller index → Robot index
    permuted = DartSimulator(
        icub.urdf_path, floating_base=True, settings=NO_GROUND, joint_names=names
    )
    try:
        state = random_state(icub, 40)
        mine = State(np.concatenate([state.q[:7], state.q[7:][order]]), state.v.copy())
        mine.v[6:] = state.v[6:][order]
        permuted.reset(mine)
        back = permuted.state()
        np.testing.assert_allclose(back.q, mine.q, atol=1e-14)
        np.testing.assert_allclose(back.v, mine.v, atol=1e-14)
        # the DART dof of joint j holds joint j's value
        positions = permuted.robot_skeleton.getPositions()
        np.testing.assert_allclose(positions[6:], state.q[7:], atol=1e-15)
        tau = np.arange(1.0, icub.na + 1.0)
        permuted.set_torques(tau)
        forces = permuted.robot_skeleton.getForces()
        for i, name in enumerate(names):
            assert forces[6 + icub.joint_names.index(name)] == tau[i]
    finally:
        permuted.close()


def test_bad_joint_names_and_inputs_are_reported(icub: Robot, sim: DartSimulator) -> None:
    with pytest.raises(ModelError, match="unknown joint 'l_kne' \\(did you mean 'l_knee'"):
        DartSimulator(
            icub.urdf_path,
            floating_base=True,
            settings=NO_GROUND,
            joint_names=["l_kne", *icub.joint_names[1:]],
        )
    with pytest.raises(ModelError, match="does not exist"):
        DartSimulator(icub.urdf_path.with_name("nope.urdf"), floating_base=True)
    with pytest.raises(SimulationError, match="32 actuated joints"):
        sim.set_torques(np.zeros(31))
    with pytest.raises(SimulationError, match="non-finite torque for joint\\(s\\) l_hip_pitch"):
        tau = np.zeros(32)
        tau[0] = np.nan
        sim.set_torques(tau)
    with pytest.raises(SimulationError, match="nq 39 and nv 38"):
        sim.reset(State(np.zeros(38), np.zeros(38)))


def test_fixed_base_model_equals_pinocchio(icub_fixed: Robot, random_state: RandomState) -> None:
    fixed = DartSimulator(
        icub_fixed.urdf_path,
        floating_base=False,
        settings=NO_GROUND,
        joint_names=icub_fixed.joint_names,
    )
    try:
        state = random_state(icub_fixed, 50)
        fixed.reset(state)
        np.testing.assert_array_equal(fixed.state().q, state.q)
        np.testing.assert_allclose(
            fixed.robot_skeleton.getMassMatrix(), _pin_mass_matrix(icub_fixed, state.q), atol=1e-10
        )
    finally:
        fixed.close()
