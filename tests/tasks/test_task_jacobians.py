"""Every task's Jacobian, drift, errors and eq. 11 against finite differences on random
free-floating iCub configurations."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.errors import CompileError, ModelError
from lqpscen.model import Robot, State
from lqpscen.tasks import (
    Attached,
    ComTask,
    Fixed,
    FixedRotation,
    FrameOrientationTask,
    FramePoseTask,
    FramePositionTask,
    JointTask,
    PoseReference,
    PostureTask,
    RefSample,
    Task,
    Trajectory,
)

from .conftest import check_drift, check_jacobian, rows  # type: ignore[import-not-found]

RS = Callable[[Robot, int], State]
SEEDS = [0, 1, 2]
R_REF = pin.rpy.rpyToMatrix(0.2, -0.1, 0.4)


def _builders(robot: Robot) -> dict[str, Callable[[], Task]]:
    return {
        "posture_all": lambda: PostureTask("p", robot, Fixed(np.zeros(robot.na)), kp=10.0),
        "posture_some": lambda: PostureTask(
            "p", robot, Fixed([0.1, -0.2]), joints=["r_elbow", "torso_yaw"], kp=10.0
        ),
        "joint": lambda: JointTask("j", robot, Fixed([0.3]), joint="l_knee", kp=30.0, kd=1.0),
        "position": lambda: FramePositionTask(
            "fp", robot, Fixed([0.3, 0.1, 0.6]), frame="l_hand", offset=[0.02, 0.0, -0.05], kp=20.0
        ),
        "position_masked": lambda: FramePositionTask(
            "fp", robot, Fixed([0.3, 0.1, 0.6]), frame="r_sole", kp=20.0, mask=[True, False, True]
        ),
        "orientation": lambda: FrameOrientationTask(
            "fo", robot, FixedRotation(R_REF), frame="chest", kp=15.0
        ),
        "orientation_masked": lambda: FrameOrientationTask(
            "fo", robot, FixedRotation(R_REF), frame="head", kp=15.0, mask=[True, True, False]
        ),
        "pose": lambda: FramePoseTask(
            "pose",
            robot,
            PoseReference(Fixed([0.2, -0.1, 0.5]), FixedRotation(R_REF)),
            frame="r_hand",
            offset=[0.0, 0.03, 0.0],
            kp=25.0,
        ),
        "pose_masked": lambda: FramePoseTask(
            "pose",
            robot,
            PoseReference(Fixed([0.2, -0.1, 0.5]), FixedRotation(R_REF)),
            frame="l_sole",
            kp=25.0,
            mask=[False, True, True, True, False, True],
        ),
        "com": lambda: ComTask("c", robot, Fixed([0.0, 0.0, 0.5]), kp=40.0),
        "com_masked": lambda: ComTask("c", robot, Fixed([0.0, 0.0, 0.5]), kp=40.0, mask=[1, 1, 0]),
    }


KINDS = [
    "posture_all",
    "posture_some",
    "joint",
    "position",
    "position_masked",
    "orientation",
    "orientation_masked",
    "pose",
    "pose_masked",
    "com",
    "com_masked",
]


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("kind", KINDS)
def test_jacobian_matches_finite_differences(
    icub: Robot, random_state: RS, kind: str, seed: int
) -> None:
    check_jacobian(_builders(icub)[kind](), icub, random_state(icub, seed), seed)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("kind", KINDS)
def test_drift_is_the_derivative_of_J_along_v(
    icub: Robot, random_state: RS, kind: str, seed: int
) -> None:
    check_drift(_builders(icub)[kind](), icub, random_state(icub, seed))


@pytest.mark.parametrize("kind", KINDS)
def test_errors_and_desired_acceleration_follow_eq_11(
    icub: Robot, random_state: RS, kind: str
) -> None:
    """Fixed reference: err_d = −J v (the quantity's velocity), v̇des = Kp err + Kd err_d,
    and the error is the target minus the measured value."""
    task = _builders(icub)[kind]()
    s = random_state(icub, 5)
    icub.update(s)
    term = task.evaluate(icub, 0.0)
    np.testing.assert_allclose(term.error_dot, -term.J @ s.v, atol=1e-10)
    np.testing.assert_allclose(
        term.vdot_des, task.kp * term.error + task.kd * term.error_dot, atol=1e-12
    )
    target = task.reference.sample(0.0).value
    current = task.current(icub)
    if current.shape == (3, 3):
        expected = pin.log3(target @ current.T)
    elif current.shape == (4, 4):
        expected = np.concatenate(
            (target[:3, 3] - current[:3, 3], pin.log3(target[:3, :3] @ current[:3, :3].T))
        )
    else:
        expected = target - current
    if current.ndim == 2:
        # the quaternion error 2 sin(θ/2) u has the rotation vector's direction, not its length
        full = np.asarray(expected)
        rot = slice(0, 3) if current.shape == (3, 3) else slice(3, 6)
        theta = np.linalg.norm(full[rot])
        full[rot] *= 2 * np.sin(theta / 2) / theta
        expected = full
    np.testing.assert_allclose(term.error, np.asarray(expected)[rows(task)], atol=1e-10)


def test_trajectory_reference_feeds_forward_its_acceleration(icub: Robot, random_state: RS) -> None:
    s = random_state(icub, 6)
    icub.update(s)
    ref = Trajectory([0.0, 0.0, 0.4], [0.1, 0.05, 0.5], t0=0.0, duration=1.0)
    task = ComTask("c", icub, ref, kp=9.0, kd=2.0)
    term = task.evaluate(icub, 0.3)
    r = ref.sample(0.3)
    np.testing.assert_allclose(term.error, r.value - icub.com(), atol=1e-14)
    np.testing.assert_allclose(term.error_dot, r.velocity - icub.com_velocity(), atol=1e-14)
    np.testing.assert_allclose(
        term.vdot_des, r.acceleration + 9.0 * term.error + 2.0 * term.error_dot
    )


def test_gains_default_critical_and_follow_kp(icub: Robot) -> None:
    task = ComTask("c", icub, Fixed([0, 0, 0.5]), kp=16.0)
    assert task.kd == 8.0
    task.kp = 100.0
    assert task.kd == 20.0
    task.kd = 3.0
    task.kp = 4.0
    assert task.kd == 3.0
    task.kd = None
    assert task.kd == 4.0
    with pytest.raises(CompileError, match="stiffness kp must be a finite number >= 0"):
        task.kp = -1.0


def test_references_and_masks_are_checked(icub: Robot) -> None:
    with pytest.raises(CompileError, match=r"reference has shape \(2,\), expected \(3,\)"):
        ComTask("c", icub, Fixed([0, 0]), kp=1.0)
    with pytest.raises(CompileError, match="mask has 2 entries, expected 3"):
        ComTask("c", icub, Fixed([0, 0, 0]), kp=1.0, mask=[True, False])
    with pytest.raises(CompileError, match="mask selects no axis"):
        ComTask("c", icub, Fixed([0, 0, 0]), kp=1.0, mask=[False] * 3)
    with pytest.raises(ModelError, match=r"unknown frame 'l_hnd' \(did you mean 'l_hand'"):
        FramePositionTask("f", icub, Fixed([0, 0, 0]), frame="l_hnd", kp=1.0)
    with pytest.raises(ModelError, match=r"unknown joint 'l_kne'"):
        JointTask("j", icub, Fixed([0.0]), joint="l_kne", kp=1.0)


@pytest.mark.parametrize("mask", [(True, True, False), (False, True, True), (True, False, True)])
def test_masked_rows_are_the_full_tasks_rows(
    icub: Robot, random_state: RS, mask: tuple[bool, bool, bool]
) -> None:
    """Consecutive kept rows are taken as a slice, others by index: the same entries."""
    icub.update(random_state(icub, 3))
    ref = Fixed([0.01, -0.02, 0.5])
    full = ComTask("c", icub, ref, kp=40.0).evaluate(icub, 0.0)
    task = ComTask("c", icub, ref, kp=40.0, mask=mask)
    term = task.evaluate(icub, 0.0)
    kept = np.flatnonzero(mask)
    assert task.dim == len(kept) == term.J.shape[0]
    for got, expected in zip(term[:5], full[:5], strict=True):
        np.testing.assert_array_equal(got, expected[kept])


def test_a_pose_at_the_frame_origin_has_the_frames_own_rows(icub: Robot, random_state: RS) -> None:
    """No lever arm: J, J̇v and the velocity error are the frame's 6-D ones as they are."""
    icub.update(random_state(icub, 4))
    p_ref, v_ref = np.array([0.2, -0.1, 0.05]), np.array([0.1, 0.0, -0.2, 0.3, 0.0, 0.1])
    ref = Attached(lambda t: RefSample(_pose(p_ref, R_REF), v_ref, np.zeros(6)), shape=(4, 4))
    term = FramePoseTask("pose", icub, ref, frame="l_sole", kp=25.0).evaluate(icub, 0.0)
    np.testing.assert_array_equal(term.J, icub.frame_jacobian("l_sole"))
    np.testing.assert_array_equal(term.drift, icub.frame_drift("l_sole"))
    np.testing.assert_array_equal(term.error_dot, v_ref - icub.frame_velocity("l_sole"))
    np.testing.assert_array_equal(term.error[:3], p_ref - icub.frame_pose("l_sole").translation)


def _pose(p: np.ndarray, R: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def test_setting_the_same_stiffness_keeps_the_damping(icub: Robot) -> None:
    task = ComTask("c", icub, Fixed([0, 0, 0.5]), kp=16.0)
    task.kp = 16.0  # what the program does every step
    assert (task.kp, task.kd) == (16.0, 8.0)
    task.kd = 1.5
    task.kp = 16.0
    assert task.kd == 1.5
    with pytest.raises(CompileError, match="stiffness kp must be a finite number >= 0"):
        task.kp = float("nan")
