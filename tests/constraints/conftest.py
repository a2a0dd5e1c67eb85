"""Fixtures: the free-floating iCub at seeded random states (loaded once)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.model import Robot, State


@pytest.fixture(scope="session")
def icub() -> Robot:
    return Robot.icub()


def random_state(robot: Robot, seed: int, speed: float = 0.5) -> State:
    """Random base pose, joints uniformly within their limits, random velocity."""
    rng = np.random.default_rng(seed)
    lim = robot.limits
    q = pin.neutral(robot.model)
    q[:3] = rng.normal(scale=0.3, size=3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    q[7:] = rng.uniform(lim.q_min, lim.q_max)
    v = rng.normal(scale=speed, size=robot.nv)
    return State(q, v)


@pytest.fixture(scope="session")
def make_state() -> Callable[..., State]:
    """``make_state(robot, seed, speed=0.5)``: see :func:`random_state`."""
    return random_state
