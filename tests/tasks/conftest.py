"""Shared fixtures: the iCub (free-floating and fixed) and seeded random states."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.model import Robot, State


@pytest.fixture(scope="session")
def icub() -> Robot:
    return Robot.icub()


@pytest.fixture(scope="session")
def icub_fixed() -> Robot:
    return Robot.icub(floating_base=False)


def _random_state(robot: Robot, seed: int) -> State:
    """Random base pose (position within 1 m, uniform orientation), joints uniform within
    their limits, velocities ~ N(0, 1)."""
    rng = np.random.default_rng(seed)
    q = pin.neutral(robot.model)
    if robot.floating_base:
        q[:3] = rng.uniform(-1.0, 1.0, 3)
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
    lim = robot.limits
    q[robot.nq - robot.na :] = rng.uniform(lim.q_min, lim.q_max)
    return State(q, rng.normal(size=robot.nv))


@pytest.fixture(scope="session")
def random_state() -> Callable[[Robot, int], State]:
    """``random_state(robot, seed)``: a seeded random state (see ``_random_state``)."""
    return _random_state
