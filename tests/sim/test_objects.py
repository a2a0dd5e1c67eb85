"""World objects in DART: resting heights, fixed objects, grasp (weld / ball joints), release."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.errors import SimulationError
from lqpscen.maths.rotations import quat_to_matrix
from lqpscen.model import Robot, State
from lqpscen.sim import Box, Cylinder, DartSimulator, SimSettings, Sphere, WorldObject

from .conftest import (  # type: ignore[import-not-found]
    check_contact_set,
    darts_contacts_one_by_one,
)

GROUND_Z = 0.1  # m, not 0, so that a wrong ground placement shows
MASSES = {"crate": 3.0, "ball": 0.5, "can": 1.2}
FIXED = ("table",)


@pytest.fixture(scope="module")
def world(icub_fixed: Robot) -> Iterator[DartSimulator]:
    """A fixed-base iCub lifted 1.5 m (its feet far from everything) with free objects
    dropped from 0.3 m above the ground, and a fixed table with a box on top."""
    tilt = pin.Quaternion(pin.exp3(np.array([0.3, -0.2, 0.1]))).coeffs()
    objects = [
        WorldObject("crate", Box([0.2, 0.3, 0.1]), MASSES["crate"], [2.0, 0.0, GROUND_Z + 0.35]),
        WorldObject("ball", Sphere(0.08), MASSES["ball"], [2.0, 1.0, GROUND_Z + 0.3]),
        WorldObject("can", Cylinder(0.05, 0.2), MASSES["can"], [2.0, -1.0, GROUND_Z + 0.3]),
        WorldObject("table", Box([0.6, 0.6, 0.5]), None, [-2.0, 0.0, GROUND_Z + 0.25], tilt),
        WorldObject("parcel", Box([0.1, 0.1, 0.1]), 1.0, [-2.0, 0.0, GROUND_Z + 0.8]),
    ]
    sim = DartSimulator(
        icub_fixed.urdf_path,
        floating_base=False,
        objects=objects,
        settings=SimSettings(ground_height=GROUND_Z),
        joint_names=icub_fixed.joint_names,
    )
    yield sim
    sim.close()


def _lift_robot(sim: DartSimulator) -> None:
    import dartpy as dart

    lifted = dart.math.Isometry3()
    lifted.set_translation([0.0, 0.0, 1.5 + GROUND_Z])
    sim.robot_skeleton.getRootJoint().setTransformFromParentBodyNode(lifted)


@pytest.fixture(scope="module")
def settled(world: DartSimulator, icub_fixed: Robot) -> DartSimulator:
    _lift_robot(world)
    world.reset(icub_fixed.neutral())
    world.step(1500)  # 1.5 s: drop (0.25 s) and settle
    return world


@pytest.mark.parametrize(("name", "half_height"), [("crate", 0.05), ("ball", 0.08), ("can", 0.1)])
def test_free_objects_come_to_rest_on_the_ground(
    settled: DartSimulator, name: str, half_height: float
) -> None:
    """Each rests flat where it was dropped, the cylinder too: ODE puts contact points
    around its rim (FCL's single point made it rock, lqpscen.sim.dartsim)."""
    position, quat = settled.object_pose(name)
    # resting height within DART's contact penetration (well under a millimetre)
    assert position[2] == pytest.approx(GROUND_Z + half_height, abs=1e-3)
    np.testing.assert_allclose(
        position[:2], [2.0, {"crate": 0.0, "ball": 1.0, "can": -1.0}[name]], atol=1e-6
    )
    np.testing.assert_allclose(quat_to_matrix(quat), np.eye(3), atol=1e-6)
    np.testing.assert_allclose(settled.object_velocity(name), 0.0, atol=1e-4)
    # the ground carries exactly the weight (at rest, Σf = −m g), acting on the object
    samples = [c for c in settled.contacts() if c.body == name]
    assert samples and all(c.other == "ground" for c in samples)
    total = np.sum([c.force for c in samples], axis=0)
    np.testing.assert_allclose(
        total, [0.0, 0.0, MASSES[name] * 9.81], atol=1e-6 * MASSES[name] * 9.81 + 1e-9
    )
    for c in samples:
        assert c.point[2] == pytest.approx(GROUND_Z, abs=1e-3)


def test_fixed_object_does_not_move_and_carries_what_rests_on_it(settled: DartSimulator) -> None:
    position, quat = settled.object_pose("table")
    np.testing.assert_array_equal(position, [-2.0, 0.0, GROUND_Z + 0.25])
    tilt = pin.exp3(np.array([0.3, -0.2, 0.1]))
    np.testing.assert_allclose(quat_to_matrix(quat), tilt, atol=1e-15)
    np.testing.assert_array_equal(settled.object_velocity("table"), np.zeros(6))
    # the parcel dropped on the (tilted) table stays above the ground, on the table
    parcel = [c for c in settled.contacts() if c.body == "parcel"]
    assert parcel and {c.other for c in parcel} == {"table"}
    # the table is fixed to the world: no table–ground contact is even computed
    assert not [c for c in settled.contacts() if {c.body, c.other} == {"table", "ground"}]


def _relative_pose(sim: DartSimulator, link: str, obj: str) -> pin.SE3:
    transform = sim.robot_skeleton.getBodyNode(link).getWorldTransform()
    hand = pin.SE3(transform.rotation(), transform.translation())
    position, quat = sim.object_pose(obj)
    return hand.actInv(pin.SE3(quat_to_matrix(quat), position))


def _hand_point(sim: DartSimulator, link: str) -> np.ndarray:
    return np.asarray(sim.robot_skeleton.getBodyNode(link).getWorldTransform().translation())


@pytest.fixture
def handheld(icub_fixed: Robot) -> Iterator[Callable[[], DartSimulator]]:
    """A fixed-base iCub, no ground, the left arm held out sideways with a 0.5 kg box just
    under the hand; gravity-compensating torques plus 8 N·m on the shoulder pitch swing
    the arm forward, so the box comes along only if grasped."""
    created: list[DartSimulator] = []

    def make() -> DartSimulator:
        probe = icub_fixed.model.createData()
        q0 = icub_fixed.state_from_posture({"l_shoulder_roll": 1.2, "l_elbow": 0.3}).q
        pin.framesForwardKinematics(icub_fixed.model, probe, q0)
        hand = probe.oMf[icub_fixed.model.getFrameId("l_hand")].translation
        box = WorldObject("box", Box([0.05, 0.05, 0.05]), 0.5, hand + [0.0, 0.0, -0.06])
        sim = DartSimulator(
            icub_fixed.urdf_path,
            floating_base=False,
            objects=[box],
            settings=SimSettings(ground=False),
            joint_names=icub_fixed.joint_names,
        )
        sim.reset(State(q0, np.zeros(icub_fixed.nv)))
        tau = pin.computeGeneralizedGravity(icub_fixed.model, probe, q0).copy()
        tau[icub_fixed.joint_index("l_shoulder_pitch")] -= 8.0
        sim.set_torques(tau)
        created.append(sim)
        return sim

    yield make
    for sim in created:
        sim.close()


def test_weld_grasp_makes_the_object_follow_the_link_and_release_frees_it(
    handheld: Callable[[], DartSimulator],
) -> None:
    sim = handheld()
    sim.grasp("l_hand", "box")
    assert sim.grasped() == {"box": ["l_hand"]}
    before = _relative_pose(sim, "l_hand", "box")
    hand_before = _hand_point(sim, "l_hand")
    sim.step(300)
    assert np.linalg.norm(_hand_point(sim, "l_hand") - hand_before) > 0.05  # the arm swung
    after = _relative_pose(sim, "l_hand", "box")
    # a velocity-level weld with 20% error reduction per step: sub-millimetre slip
    np.testing.assert_allclose(after.translation, before.translation, atol=1e-3)
    np.testing.assert_allclose(after.rotation, before.rotation, atol=1e-2)
    sim.release("box")
    assert sim.grasped() == {}
    z0 = sim.object_pose("box")[0][2]
    vz0 = (quat_to_matrix(sim.object_pose("box")[1]) @ sim.object_velocity("box")[:3])[2]
    sim.step(100)
    # free flight: z(t) = z0 + vz0 t − g t²/2 (no ground, nothing else to touch)
    t = 0.1
    assert sim.object_pose("box")[0][2] == pytest.approx(
        z0 + vz0 * t - 0.5 * 9.81 * t * t, abs=2e-3
    )
    assert (
        np.linalg.norm(_relative_pose(sim, "l_hand", "box").translation - before.translation) > 0.02
    )


def test_ball_joint_grasp_keeps_the_points_together(handheld: Callable[[], DartSimulator]) -> None:
    sim = handheld()
    point = _hand_point(sim, "l_hand") + [0.0, 0.0, -0.02]
    hand_tf = sim.robot_skeleton.getBodyNode("l_hand").getWorldTransform()
    in_hand = hand_tf.rotation().T @ (point - hand_tf.translation())
    position, quat = sim.object_pose("box")
    in_box = quat_to_matrix(quat).T @ (point - position)
    sim.grasp("l_hand", "box", points=[point])
    sim.step(300)
    hand_tf = sim.robot_skeleton.getBodyNode("l_hand").getWorldTransform()
    position, quat = sim.object_pose("box")
    on_hand = hand_tf.rotation() @ in_hand + hand_tf.translation()
    on_box = quat_to_matrix(quat) @ in_box + position
    assert np.linalg.norm(on_hand - point) > 0.05  # it moved
    np.testing.assert_allclose(on_box, on_hand, atol=1e-3)


def test_grasp_and_release_errors_name_the_item(handheld: Callable[[], DartSimulator]) -> None:
    sim = handheld()
    with pytest.raises(SimulationError, match="unknown object 'bx' \\(did you mean 'box'\\?\\)"):
        sim.grasp("l_hand", "bx")
    with pytest.raises(
        SimulationError, match="unknown robot link 'l_hnd' \\(did you mean 'l_hand'"
    ):
        sim.grasp("l_hnd", "box")
    with pytest.raises(SimulationError, match="'box' is not grasped \\(nothing is grasped\\)"):
        sim.release("box")
    sim.grasp("l_hand", "box")
    with pytest.raises(SimulationError, match="already grasped by 'l_hand'"):
        sim.grasp("l_hand", "box")
    with pytest.raises(SimulationError, match="non-empty list of finite 3-vectors"):
        sim.grasp("r_hand", "box", points=[])
    with pytest.raises(SimulationError, match="unknown object 'crate'"):
        sim.object_pose("crate")


def test_object_definitions_are_validated(icub_fixed: Robot) -> None:
    with pytest.raises(SimulationError, match="mass must be positive or None"):
        WorldObject("b", Box([0.1, 0.1, 0.1]), 0.0, [0, 0, 0])
    with pytest.raises(SimulationError, match="box size must be positive"):
        Box([0.1, -0.1, 0.1])
    with pytest.raises(SimulationError, match="quaternion has zero norm"):
        WorldObject("b", Sphere(0.1), 1.0, [0, 0, 0], [0, 0, 0, 0])
    with pytest.raises(SimulationError, match="also a robot link name"):
        DartSimulator(
            icub_fixed.urdf_path,
            floating_base=False,
            objects=[WorldObject("l_hand", Sphere(0.1), 1.0, [0, 0, 0])],
            settings=SimSettings(ground=False),
        )


def test_shape_inertias_match_their_formulas() -> None:
    # a 1×1×1 cube of 12 kg: I = 2 kg·m² on each axis; thin rod limits of the cylinder
    np.testing.assert_allclose(Box([1.0, 1.0, 1.0]).inertia(12.0), 2.0 * np.eye(3))
    np.testing.assert_allclose(Sphere(1.0).inertia(5.0), 2.0 * np.eye(3))
    np.testing.assert_allclose(np.diag(Cylinder(1.0, 2.0).inertia(12.0)), [7.0, 7.0, 6.0])


def test_the_contact_set_holds_darts_contacts_in_order(settled: DartSimulator) -> None:
    """The contact set (arrays, read once) is DART's list of contacts read one by one, in
    its order: a free object reported as ``body`` against the ground and the fixed table,
    with DART's force (the object is DART's first collision object here), bit for bit
    (the other side: tests/sim/test_collisions.py)."""
    flipped = check_contact_set(settled.contacts(), darts_contacts_one_by_one(settled, FIXED))
    assert flipped == 0
    assert {"ground", "table"} <= {c.other for c in settled.contacts()}
