"""Sign conventions proven in closed loop, and the orientation error's behaviour."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.model import Robot, State
from lqpscen.tasks import (
    ComTask,
    Fixed,
    FixedRotation,
    FrameOrientationTask,
    FramePoseTask,
    FramePositionTask,
    PoseReference,
    Task,
    orientation_error,
)

RS = Callable[[Robot, int], State]


def _run(robot: Robot, task: Task, state: State, seconds: float, dt: float = 2e-3) -> State:
    """Integrate v̇ = J⁺(v̇des − J̇v) + (I − J⁺J)(−10 v) with robot.integrate (kinematic loop).

    The null-space term damps the joint motion the task does not control."""
    for k in range(int(round(seconds / dt))):
        robot.update(state)
        term = task.evaluate(robot, k * dt)
        Jp = np.linalg.pinv(term.J, rcond=1e-6)
        vdot = Jp @ (term.vdot_des - term.drift)
        vdot += (np.eye(robot.nv) - Jp @ term.J) @ (-10.0 * state.v)
        state = robot.integrate(state, vdot, dt)
    robot.update(state)
    return state


def _start(robot: Robot) -> State:
    return robot.state_from_posture(
        {"l_shoulder_pitch": -0.5, "l_shoulder_roll": 0.4, "l_elbow": 0.8, "r_elbow": 0.8}
    )


def test_hand_reaches_a_position_target(icub_fixed: Robot) -> None:
    robot, state = icub_fixed, _start(icub_fixed)
    robot.update(state)
    target = robot.point_position("l_hand") + np.array([0.05, 0.03, -0.04])
    task = FramePositionTask("reach", robot, Fixed(target), frame="l_hand", kp=25.0)
    state = _run(robot, task, state, 2.0)
    assert np.linalg.norm(robot.point_position("l_hand") - target) < 1e-3
    assert np.linalg.norm(robot.point_velocity("l_hand")) < 1e-2


def test_hand_reaches_an_orientation_target(icub_fixed: Robot) -> None:
    robot, state = icub_fixed, _start(icub_fixed)
    robot.update(state)
    R_target = pin.exp3(np.array([0.3, -0.2, 0.25])) @ robot.frame_pose("l_hand").rotation
    task = FrameOrientationTask("turn", robot, FixedRotation(R_target), frame="l_hand", kp=25.0)
    _run(robot, task, state, 2.0)
    assert np.linalg.norm(pin.log3(R_target @ robot.frame_pose("l_hand").rotation.T)) < 1e-3


def test_pose_and_com_converge(icub_fixed: Robot) -> None:
    robot, state = icub_fixed, _start(icub_fixed)
    robot.update(state)
    M0 = robot.frame_pose("r_hand")
    target = pin.SE3(
        pin.exp3(np.array([0.0, 0.2, 0.1])) @ M0.rotation, M0.translation + [0.03, 0.0, 0.04]
    )
    task = FramePoseTask(
        "pose",
        robot,
        PoseReference(Fixed(target.translation), FixedRotation(target.rotation)),
        frame="r_hand",
        kp=25.0,
    )
    _run(robot, task, state, 2.0)
    err = pin.log6(target.inverse() * robot.frame_pose("r_hand")).vector
    assert np.linalg.norm(err) < 1e-3
    state = _start(robot)
    robot.update(state)
    c_target = robot.com() + np.array([0.01, -0.01, 0.005])
    _run(robot, ComTask("com", robot, Fixed(c_target), kp=25.0), state, 2.0)
    assert np.linalg.norm(robot.com() - c_target) < 1e-3


def test_orientation_error_is_the_rotation_vector_for_small_angles() -> None:
    rng = np.random.default_rng(3)
    R = pin.exp3(rng.normal(size=3))
    for angle in (1e-4, 1e-2, 0.1):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        R_ref = pin.exp3(angle * u) @ R  # turn by angle about world axis u
        err = orientation_error(R_ref, R)
        # 2 sin(θ/2) u = θ u (1 − θ²/24 + ...)
        np.testing.assert_allclose(err, angle * u, atol=angle**3 / 20)
        np.testing.assert_allclose(err, 2 * np.sin(angle / 2) * u, atol=1e-14)


def test_orientation_error_takes_the_shortest_way_round() -> None:
    u = np.array([0.0, 0.0, 1.0])
    R_ref = pin.exp3(1.2 * u)
    R = pin.exp3(-1.2 * u)  # 2.4 rad one way = 3.88 rad the other; the error turns +2.4
    err = orientation_error(R_ref, R)
    np.testing.assert_allclose(err / np.linalg.norm(err), u, atol=1e-12)
    past = orientation_error(pin.exp3(1.7 * u), pin.exp3(-1.7 * u))  # 3.4 rad > π: go the other way
    np.testing.assert_allclose(past / np.linalg.norm(past), -u, atol=1e-12)
    assert np.linalg.norm(past) <= 2.0


@pytest.mark.parametrize("angle", [0.5, 2.5])
def test_proportional_orientation_law_converges(angle: float) -> None:
    """Ṙ = [Kp err]× R (first-order, world ω) drives R onto R_ref, even from far away."""
    R_ref = np.eye(3)
    R = pin.exp3(angle * np.array([0.6, 0.0, 0.8]))
    for _ in range(2000):
        R = pin.exp3(5.0 * orientation_error(R_ref, R) * 1e-3) @ R
    assert np.linalg.norm(pin.log3(R_ref @ R.T)) < 1e-3
