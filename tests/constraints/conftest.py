"""Fixtures: the free-floating iCub at seeded random states (loaded once), and the
rows constraint terms write, laid out as the controller lays them out."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.constraints import ConstraintTerm, DynamicsTerm, EquationOfMotion
from lqpscen.constraints.dynamics import actuated_rows, row_index
from lqpscen.model import Robot, State
from lqpscen.qp.layout import Constraints, Layout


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


def rows_of(
    robot: Robot,
    terms: Sequence[ConstraintTerm[Any]],
    inputs: Sequence[object] | None = None,
    state: State | None = None,
) -> tuple[Layout, Constraints]:
    """The rows ``terms`` write at ``state`` (the robot updated at it), laid out as
    the controller lays them out: eq. 1 (:class:`DynamicsTerm`, which the layout
    always needs) first, then ``terms`` in order, each with its input."""
    act = actuated_rows(robot.S, robot.na, robot.nv)
    dynamics = DynamicsTerm(EquationOfMotion(robot.nv, actuated=act))
    all_terms = [dynamics, *terms]
    given = [None, *(inputs if inputs is not None else [None] * len(terms))]
    declarations = tuple(t.declare(i) for t, i in zip(all_terms, given, strict=True))
    layout = Layout(
        all_terms,
        declarations,
        robot.nv,
        dynamics.actuated,
        row_index(dynamics.eom.unactuated),
        robot.na,
    )
    return layout, layout.fill(all_terms, given, robot, state)


@pytest.fixture(scope="session")
def term_rows() -> Callable[..., tuple[Layout, Constraints]]:
    """``term_rows(robot, terms, inputs=None, state=None)``: see :func:`rows_of`."""
    return rows_of
