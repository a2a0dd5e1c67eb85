"""Model error applied to the DART robot only (lqpscen.sim.model_error)."""

from __future__ import annotations

import numpy as np
import pytest

from lqpscen.errors import SimulationError
from lqpscen.model import Robot
from lqpscen.sim.dartsim import DartSimulator
from lqpscen.sim.model_error import (
    JointTerms,
    ModelErrorSettings,
    PayloadError,
    apply_model_error,
)
from lqpscen.sim.world import SimSettings


@pytest.fixture
def sim(icub: Robot) -> DartSimulator:
    """The iCub alone in zero gravity (a new one per test: model error changes it)."""
    return DartSimulator(
        icub.urdf_path,
        floating_base=True,
        settings=SimSettings(ground=False, gravity=(0.0, 0.0, 0.0)),
        joint_names=icub.joint_names,
        package_dirs=icub.package_dirs,
    )


def test_masses_payloads_com_offsets_and_joint_friction(sim: DartSimulator, icub: Robot) -> None:
    _check_friction_physics(sim, icub)  # first: the masses below change the dynamics
    skel = sim.robot_skeleton
    hand = skel.getBodyNode("l_hand")
    m0, c0 = hand.getMass(), np.array(hand.getLocalCOM())
    moment0 = np.array(hand.getInertia().getMoment())
    total0 = sim.robot_mass
    np.testing.assert_allclose(total0, icub.total_mass, rtol=1e-9)
    apply_model_error(
        skel,
        ModelErrorSettings(
            mass_scale=1.1,
            bodies={"l_hand": PayloadError(0.5, (0.0, 0.01, -0.02))},
            joints={"l_knee": JointTerms(0.3, 0.2)},
        ),
    )
    np.testing.assert_allclose(hand.getMass(), 1.1 * m0 + 0.5, rtol=1e-12)
    np.testing.assert_allclose(sim.robot_mass, 1.1 * total0 + 0.5, rtol=1e-9)
    np.testing.assert_allclose(np.array(hand.getLocalCOM()) - c0, [0.0, 0.01, -0.02], atol=1e-15)
    np.testing.assert_allclose(
        np.array(hand.getInertia().getMoment()), moment0 * (1.1 * m0 + 0.5) / m0, rtol=1e-12
    )
    knee = [
        skel.getDof(i) for i in range(skel.getNumDofs()) if skel.getDof(i).getName() == "l_knee"
    ]
    assert knee[0].getDampingCoefficient() == 0.3 and knee[0].getCoulombFriction() == 0.2
    # the controller's model is untouched
    np.testing.assert_allclose(icub.total_mass, total0, rtol=1e-12)
    with pytest.raises(SimulationError, match="unknown simulated robot body 'l_hnd'.*l_hand"):
        apply_model_error(skel, ModelErrorSettings(bodies={"l_hnd": PayloadError(1.0)}))


def _check_friction_physics(sim: DartSimulator, icub: Robot) -> None:
    """In zero gravity, one step h from a state where only l_elbow moves (v) or is pushed
    (τ): viscous friction b changes its velocity by −h (M + h b e eᵀ)⁻¹ b v e (DART's
    damping is implicit); Coulomb friction τ_c holds it at rest under |τ| < τ_c and lets
    τ − τ_c through above."""
    skel = sim.robot_skeleton
    j = icub.joint_names.index("l_elbow")
    dof = 6 + j  # identity order: DART's dofs after the base are the controller's joints
    h = sim.time_step

    def one_step(v_elbow: float, tau_elbow: float) -> np.ndarray:
        skel.setPositions(np.zeros(skel.getNumDofs()))
        v = np.zeros(skel.getNumDofs())
        v[dof] = v_elbow
        skel.setVelocities(v)
        tau = np.zeros(icub.na)
        tau[j] = tau_elbow
        sim.set_torques(tau)
        sim.step(1)
        return np.array(skel.getVelocities())

    free = one_step(1.0, 0.0)
    mass = np.array(skel.getMassMatrix())
    b = 0.4
    apply_model_error(skel, ModelErrorSettings(joints={"l_elbow": JointTerms(viscous=b)}))
    damped = one_step(1.0, 0.0)
    e = np.zeros(len(free))
    e[dof] = 1.0
    expected = -h * np.linalg.solve(mass + h * b * np.outer(e, e), b * 1.0 * e)
    np.testing.assert_allclose(damped - free, expected, rtol=0.05, atol=1e-6)
    apply_model_error(skel, ModelErrorSettings(joints={"l_elbow": JointTerms(coulomb=0.2)}))
    assert abs(one_step(0.0, 0.1)[dof]) < 1e-9  # stuck below τ_c
    pushed = one_step(0.0, 0.5)[dof]
    apply_model_error(skel, ModelErrorSettings(joints={"l_elbow": JointTerms()}))
    frictionless = one_step(0.0, 0.3)[dof]  # τ − τ_c of the push above
    np.testing.assert_allclose(pushed, frictionless, rtol=0.02)
