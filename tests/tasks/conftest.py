"""Finite-difference checks shared by the task tests: a task's Jacobian (J dq against
the central difference of its measured quantity, in its tangent space) and its drift
(J̇ v against the central difference of J along v)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from lqpscen.model import Robot, State
from lqpscen.tasks import Task

EPS = 1e-6


def tangent(task: Task, robot: Robot, s_plus: State, s_minus: State, eps: float) -> np.ndarray:
    """Central difference of the task's measured quantity, in the task's tangent space."""
    robot.update(s_plus)
    x_plus = task.current(robot)
    robot.update(s_minus)
    x_minus = task.current(robot)
    if x_plus.shape == (3, 3):
        return pin.log3(x_plus @ x_minus.T) / (2 * eps)
    if x_plus.shape == (4, 4):
        lin = x_plus[:3, 3] - x_minus[:3, 3]
        ang = pin.log3(x_plus[:3, :3] @ x_minus[:3, :3].T)
        return np.concatenate((lin, ang)) / (2 * eps)
    return (x_plus - x_minus) / (2 * eps)


def rows(task: Task) -> np.ndarray:
    return np.arange(task.full_dim) if task.mask is None else np.flatnonzero(task.mask)


def moved(robot: Robot, s: State, dq: np.ndarray, eps: float) -> State:
    return State(pin.integrate(robot.model, s.q, dq * eps), s.v)


def check_jacobian(task: Task, robot: Robot, s: State, seed: int) -> None:
    dq = np.random.default_rng(seed + 11).normal(size=robot.nv)
    robot.update(s)
    term = task.evaluate(robot, 0.0)
    assert term.J.shape == (task.dim, robot.nv)
    fd = tangent(task, robot, moved(robot, s, dq, EPS), moved(robot, s, dq, -EPS), EPS)
    np.testing.assert_allclose(term.J @ dq, fd[rows(task)], atol=1e-6)


def check_drift(task: Task, robot: Robot, s: State) -> None:
    robot.update(s)
    drift = task.evaluate(robot, 0.0).drift
    robot.update(moved(robot, s, s.v, EPS))
    Jp = task.evaluate(robot, 0.0).J
    robot.update(moved(robot, s, s.v, -EPS))
    Jm = task.evaluate(robot, 0.0).J
    np.testing.assert_allclose(
        drift, (Jp - Jm) @ s.v / (2 * EPS), atol=2e-5 * max(1.0, np.abs(drift).max())
    )
