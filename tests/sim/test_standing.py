"""The iCub standing in DART: the controller's contact points are DART's contact points,
and the ground carries the robot's weight.

The robot is placed by ``Robot.standing_state`` (soles on the ground) and held by a
static controller: the torques of static equilibrium on the sole corners (computed in
Pinocchio) plus a stiff joint PD. If DART's contact geometry differed from the
controller's points, or the mass, gravity or ground height differed, the checks fail.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np
import pytest

from lqpscen.model import Robot, State
from lqpscen.sim import ContactSample, ContactSet, DartSimulator, SimSettings
from lqpscen.sim.world import COLLISION_DETECTORS

GROUND_Z = 0.05  # m, not 0, so that a wrong ground placement shows
FRICTION = 0.7
G = 9.81
FEET = ("l_foot", "r_foot")
SETTLE_STEPS = 600  # 0.6 s at 1 ms


@dataclass
class Standing:
    sim: DartSimulator
    start: State
    first_contacts: Sequence[ContactSample]
    forces_z: list[float]  # total vertical ground force at every step (N)


@pytest.fixture(scope="module", params=list(COLLISION_DETECTORS))
def standing(
    request: pytest.FixtureRequest,
    icub: Robot,
    standing_posture: dict[str, float],
    standing_controller: Callable[[Robot, np.ndarray], Callable[[State], np.ndarray]],
) -> Iterator[Standing]:
    """Each collision detector the simulator offers (docs/simulation.md)."""
    start = icub.standing_state(standing_posture, ground_height=GROUND_Z)
    sim = DartSimulator(
        icub.urdf_path,
        floating_base=True,
        settings=SimSettings(
            ground_height=GROUND_Z, ground_friction=FRICTION, collision_detector=request.param
        ),
        joint_names=icub.joint_names,
    )
    control = standing_controller(icub, start.q)
    sim.reset(start)
    first: ContactSet = ContactSet.empty()
    forces_z: list[float] = []
    for k in range(SETTLE_STEPS):
        sim.set_torques(control(sim.state()))
        sim.step(1)
        contacts = sim.contacts()
        if k == 4:  # placed with zero penetration: touching shows once gravity acted
            first = contacts
        forces_z.append(sum(float(c.force[2]) for c in contacts if c.other == "ground"))
    yield Standing(sim, start, first, forces_z)
    sim.close()


def _match_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance from a point of either set to the nearest point of the other."""
    d = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
    return float(max(d.min(axis=1).max(), d.min(axis=0).max()))


def _check_points_coincide(
    robot: Robot,
    q: np.ndarray,
    contacts: Sequence[ContactSample],
    contact_point_world: Callable[[Robot, np.ndarray, str], np.ndarray],
) -> None:
    assert {c.body for c in contacts} == set(FEET)
    assert all(c.other == "ground" for c in contacts)
    for foot in FEET:
        controller = contact_point_world(robot, q, foot)
        dart_points = np.array([c.point for c in contacts if c.body == foot])
        assert len(controller) == 4 and len(dart_points) == 4
        assert _match_distance(controller, dart_points) < 1e-3, foot
        # the points are on the ground plane
        np.testing.assert_allclose(dart_points[:, 2], GROUND_Z, atol=1e-3)


def test_standing_state_touches_exactly_at_the_controller_points(
    standing: Standing, icub: Robot, contact_point_world: Callable[..., np.ndarray]
) -> None:
    """Right after placement (5 ms): 4 DART contacts per sole, at the controller's sole
    corners, on the ground plane."""
    _check_points_coincide(icub, standing.start.q, standing.first_contacts, contact_point_world)


def test_after_settling_points_still_coincide_and_ground_carries_the_weight(
    standing: Standing, icub: Robot, contact_point_world: Callable[..., np.ndarray]
) -> None:
    sim = standing.sim
    state = sim.state()
    # it stood still: the base moved less than a millimetre and is (nearly) at rest
    assert np.linalg.norm(state.q[:3] - standing.start.q[:3]) < 1e-3
    assert np.linalg.norm(state.v[:6]) < 1e-2
    contacts = sim.contacts()
    _check_points_coincide(icub, state.q, contacts, contact_point_world)
    weight = sim.robot_mass * G
    # Σ f_z = m (g + z̈_com): at rest over the last 0.2 s the mean equals m g, and
    # every single step is within 1% of it
    tail = np.array(standing.forces_z[-200:])
    assert tail.mean() == pytest.approx(weight, rel=1e-3)
    assert np.abs(tail - weight).max() < 0.01 * weight
    # both feet carry load, and every force lies in the Coulomb cone of μ = min(1, 0.7)
    for foot in FEET:
        assert sum(c.force[2] for c in contacts if c.body == foot) > 0.2 * weight
    for c in contacts:
        assert c.force[2] >= 0.0
        assert np.linalg.norm(c.force[:2]) <= FRICTION * c.force[2] * (1 + 1e-6) + 1e-9


def test_one_contact_sample_per_sole_corner(standing: Standing) -> None:
    """No duplicated contact points (they would inflate DART's LCP and the loop's cost)."""
    points = np.array([c.point for c in standing.sim.contacts()])
    assert len(points) == 8
    pairwise = np.linalg.norm(points[:, None] - points[None, :], axis=2)
    assert np.sort(pairwise, axis=1)[:, 1].min() > 0.01  # distinct corners, ≥ 1 cm apart
