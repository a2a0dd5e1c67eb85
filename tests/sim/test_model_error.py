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


@pytest.fixture(scope="module")
def sim(icub: Robot) -> DartSimulator:
    return DartSimulator(
        icub.urdf_path,
        floating_base=True,
        settings=SimSettings(ground=False),
        joint_names=icub.joint_names,
        package_dirs=icub.package_dirs,
    )


def test_masses_payloads_com_offsets_and_joint_friction(sim: DartSimulator, icub: Robot) -> None:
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
