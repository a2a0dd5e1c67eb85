"""Fixtures: the standing iCub (8 sole points), its tasks, and seeded random
states with the feet at rest."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest

from lqpscen.constraints import ContactSpec
from lqpscen.model import Robot, State
from lqpscen.tasks import (
    ComTask,
    Fixed,
    FixedRotation,
    FrameOrientationTask,
    FramePositionTask,
    PostureTask,
)

POSTURE = {
    "l_hip_pitch": 0.25,
    "r_hip_pitch": 0.25,
    "l_knee": -0.5,
    "r_knee": -0.5,
    "l_ankle_pitch": -0.25,
    "r_ankle_pitch": -0.25,
    "l_shoulder_pitch": -0.3,
    "r_shoulder_pitch": -0.3,
    "l_shoulder_roll": 0.3,
    "r_shoulder_roll": 0.3,
    "l_elbow": 0.6,
    "r_elbow": 0.6,
}


@dataclass
class Scene:
    robot: Robot
    state: State
    contacts: list[ContactSpec]
    com: ComTask
    posture: PostureTask
    chest: FrameOrientationTask
    hand: FramePositionTask


def feet(robot: Robot, friction: float = 0.8) -> list[ContactSpec]:
    out = []
    for body in ("l_foot", "r_foot"):
        cps = robot.contact_points(body)
        out.append(ContactSpec(body, cps.frame, cps.points, friction=friction, facets=4))
    return out


def make_scene(robot: Robot, seed: int | None = None) -> Scene:
    """The standing robot; with a seed, joints perturbed (±0.08 rad) and a random
    velocity projected so that both feet are at rest."""
    state = robot.standing_state(POSTURE)
    robot.update(state)
    com0 = robot.com()
    hand0 = robot.frame_pose("l_hand").translation.copy()
    chest0 = robot.frame_pose("chest").rotation.copy()
    q_ref = robot.joint_positions(state).copy()
    if seed is not None:
        rng = np.random.default_rng(seed)
        lim = robot.limits
        qj = robot.joint_positions(state)
        qj += rng.uniform(-0.08, 0.08, size=robot.na)
        np.clip(qj, lim.q_min + 0.01, lim.q_max - 0.01, out=qj)
        state.v = rng.normal(scale=0.3, size=robot.nv)
        robot.update(state)
        J = np.vstack([robot.frame_jacobian(f) for f in ("l_foot", "r_foot")])
        state.v = state.v - np.linalg.pinv(J) @ (J @ state.v)
    robot.update(state)
    return Scene(
        robot,
        state,
        feet(robot),
        ComTask("com", robot, Fixed(com0 + np.array([0.02, -0.01, -0.02])), kp=40.0),
        PostureTask("posture", robot, Fixed(q_ref), kp=10.0),
        FrameOrientationTask("chest", robot, FixedRotation(chest0), frame="chest", kp=30.0),
        FramePositionTask(
            "hand", robot, Fixed(hand0 + np.array([0.08, 0.02, 0.06])), frame="l_hand", kp=30.0
        ),
    )


@pytest.fixture(scope="session")
def scene_factory() -> Callable[..., Scene]:
    return make_scene
