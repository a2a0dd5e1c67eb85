"""Shared fixtures for the simulator tests (the iCub comes from tests/conftest.py):
seeded random states with w >= 0, and a static standing controller (feed-forward +
joint PD) used to hold the robot up."""

from __future__ import annotations

from collections.abc import Callable, Collection
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.model import Robot, State
from lqpscen.sim.world import ContactSet

STANDING_POSTURE = {
    "l_hip_pitch": 0.3,
    "r_hip_pitch": 0.3,
    "l_knee": -0.55,
    "r_knee": -0.55,
    "l_ankle_pitch": -0.25,
    "r_ankle_pitch": -0.25,
    "l_shoulder_pitch": -0.4,
    "r_shoulder_pitch": -0.4,
    "l_shoulder_roll": 0.4,
    "r_shoulder_roll": 0.4,
    "l_elbow": 0.7,
    "r_elbow": 0.7,
}
FEET = ("l_foot", "r_foot")


def _contact_point_world(robot: Robot, q: np.ndarray, body: str) -> np.ndarray:
    """The controller's contact points of ``body`` (k, 3) in the world at configuration q."""
    cps = robot.contact_points(body)
    pin.framesForwardKinematics(robot.model, robot.data, q)
    placement = robot.data.oMf[robot.model.getFrameId(cps.frame)]
    return np.asarray(cps.points @ placement.rotation.T + placement.translation)


def static_torques(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Joint torques holding configuration q at rest on the feet's contact points.

    Static equilibrium ``g(q) = Sᵀτ + J_cᵀ f``: the base rows give ``J_c,baseᵀ f = g_base``
    (solved for the least-norm f), then ``τ = g_joints − J_c,jointsᵀ f``.
    """
    model, data = robot.model, robot.data
    g = pin.computeGeneralizedGravity(model, data, q).copy()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    rows = []
    for body in FEET:
        cps = robot.contact_points(body)
        fid = model.getFrameId(cps.frame)
        jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        rotation = data.oMf[fid].rotation
        for p in cps.points:
            rows.append(jac[:3] - pin.skew(rotation @ p) @ jac[3:])
    jc = np.vstack(rows)
    f = np.linalg.lstsq(jc[:, :6].T, g[:6], rcond=None)[0]
    return np.asarray(g[6:] - jc[:, 6:].T @ f)


StandingController = Callable[[State], np.ndarray]


def _standing_controller(robot: Robot, q0: np.ndarray) -> StandingController:
    """τ(state) = static feed-forward at q0 + joint PD towards q0 (Kp 300 N·m/rad, Kd 3)."""
    tau0 = static_torques(robot, q0)
    joints0 = q0[7:].copy()

    def control(state: State) -> np.ndarray:
        return np.asarray(tau0 + 300.0 * (joints0 - state.q[7:]) - 3.0 * state.v[6:])

    return control


@pytest.fixture(scope="session")
def random_state(
    random_state: Callable[[Robot, int], State],
) -> Callable[[Robot, int], State]:
    """``random_state(robot, seed)``: the test-wide seeded random state (tests/conftest.py)
    with the base quaternion's w >= 0 (the same rotation), the sign DART's mapping gives back."""

    def state(robot: Robot, seed: int) -> State:
        s = random_state(robot, seed)
        if robot.floating_base and s.q[6] < 0:
            s.q[3:7] = -s.q[3:7]
        return s

    return state


@pytest.fixture(scope="session")
def contact_point_world() -> Callable[[Robot, np.ndarray, str], np.ndarray]:
    """``contact_point_world(robot, q, body)``: the controller's contact points in the world."""
    return _contact_point_world


@pytest.fixture(scope="session")
def standing_controller() -> Callable[[Robot, np.ndarray], StandingController]:
    """``standing_controller(robot, q0)``: static feed-forward + joint PD holding q0."""
    return _standing_controller


@pytest.fixture(scope="session")
def standing_posture() -> dict[str, float]:
    """Joint angles (rad) of a slightly crouched stance, as in scenarios/stand.toml."""
    return dict(STANDING_POSTURE)


def darts_contacts_one_by_one(
    sim: Any, fixed: Collection[str] = ()
) -> list[tuple[str, str, np.ndarray, np.ndarray, bool]]:
    """The last step's contacts of ``sim`` (its objects ``fixed`` fixed) read from DART
    one at a time: (body, other, point, force, flipped) each, the robot reported as ``body`` when involved, else a free
    object rather than a fixed one, never the ground (:class:`lqpscen.sim.ContactSample`);
    ``force`` acts on ``body``: DART's (on its first collision object) negated when
    ``body`` is the second (``flipped``)."""

    def label(collision_object: Any) -> tuple[str, int]:
        body = collision_object.getShapeFrame().asShapeNode().getBodyNodePtr()
        skeleton = body.getSkeleton().getName()
        if skeleton == "robot":
            return body.getName(), 3
        if skeleton == "ground":
            return skeleton, 0
        return skeleton, 1 if skeleton in fixed else 2

    out = []
    for contact in sim.world.getLastCollisionResult().getContacts():
        a, b = label(contact.collisionObject1), label(contact.collisionObject2)
        point, force = np.array(contact.point), np.array(contact.force)
        if a[1] >= b[1]:
            out.append((a[0], b[0], point, force, False))
        else:
            out.append((b[0], a[0], point, -force, True))
    return out


def check_contact_set(
    contacts: ContactSet, expected: list[tuple[str, str, np.ndarray, np.ndarray, bool]]
) -> int:
    """Check that ``contacts`` holds ``expected`` (:func:`darts_contacts_one_by_one`) in
    its order, bit for bit, as samples and as arrays; returns how many were flipped."""
    assert len(contacts) == len(expected) > 0
    for sample, (body, other, point, force, _) in zip(contacts, expected, strict=True):
        assert (sample.body, sample.other) == (body, other)
        assert sample.point.tobytes() == point.tobytes()
        assert sample.force.tobytes() == force.tobytes()
    assert contacts.points.tobytes() == np.array([e[2] for e in expected]).tobytes()
    assert contacts.forces.tobytes() == np.array([e[3] for e in expected]).tobytes()
    assert [contacts.names[i] for i in contacts.body] == [e[0] for e in expected]
    assert [contacts.names[i] for i in contacts.other] == [e[1] for e in expected]
    return sum(e[4] for e in expected)
