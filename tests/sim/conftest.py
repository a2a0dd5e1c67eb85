"""Shared fixtures for the simulator tests (the iCub comes from tests/conftest.py):
seeded random states with w >= 0, and a static standing controller (feed-forward +
joint PD) used to hold the robot up."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.model import Robot, State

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
