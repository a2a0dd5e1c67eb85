"""The controller with terms of its own: a new constraint kind is one class,
plugged in with ``Controller(..., terms=[...])``, and the solution honours it.

Three kinds written here and nowhere else: a bound on one joint's acceleration
(variable bounds), a cap on a contact's normal force (an inequality row over
another term's force block), and a hand pressed on a wall (equality rows and
force variables of its own, read back into ``Solution.forces``)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from lqpscen.constraints import (
    ConstraintTerm,
    ContactState,
    Declaration,
    Reading,
    Step,
    TermRows,
    Workspace,
    tighten,
)
from lqpscen.errors import CompileError
from lqpscen.model import Robot
from lqpscen.qp import Controller, ControllerSettings
from lqpscen.tasks import Fixed, FramePositionTask, PostureTask

WEIGHTED = ControllerSettings(mode="weighted", dt=1e-3)
G = 9.81


class AccelerationBound(ConstraintTerm[None]):
    """``|v̇ᵢ| ≤ limit`` (rad/s²) on velocity row ``i``."""

    def __init__(self, i: int, limit: float) -> None:
        super().__init__("acceleration bound")
        self.i, self.limit = i, limit

    def declare(self, state: None = None) -> Declaration:
        return Declaration(bounds=True)

    def fill(self, step: Step, rows: TermRows, state: None = None) -> None:
        lim = np.array([self.limit])
        tighten(step.lower, step.upper, slice(self.i, self.i + 1), -lim, lim)


class NormalForceCap(ConstraintTerm[None]):
    """``Σᵢ f_z,i ≤ f_max`` (N) over the points of one contact (0 ≤ f_max when the
    contact is inactive: its block is absent)."""

    def __init__(self, contact: str, f_max: float) -> None:
        super().__init__(f"cap on {contact}")
        self.block, self.f_max = f"f/{contact}", f_max

    def declare(self, state: None = None) -> Declaration:
        return Declaration(inequalities=1)

    def constants(self, workspace: Workspace, rows: TermRows) -> None:
        cols = workspace.blocks.get(self.block)
        if cols is not None:
            rows.G[0, cols.start + 2 : cols.stop : 3] = 1.0
        rows.upper[0] = self.f_max


class Wall(ConstraintTerm[None]):
    """A hand resting on a wall: the hand point does not accelerate,
    ``J v̇ + J̇v = 0`` (3 rows), under a force f (N, world) the wall may only push
    along its normal +x: ``f_x ≥ 0``. The force enters eq. 1 as ``Jᵀ f``."""

    def __init__(self, frame: str) -> None:
        super().__init__("wall")
        self.frame = frame

    def declare(self, state: None = None) -> Declaration:
        return Declaration(equalities=3, inequalities=1, forces=3, block="f/wall")

    def constants(self, workspace: Workspace, rows: TermRows) -> None:
        rows.G[0, rows.columns.start] = 1.0
        rows.lower[0], rows.upper[0] = 0.0, np.inf

    def fill(self, step: Step, rows: TermRows, state: None = None) -> None:
        nv = step.workspace.nv
        J = step.robot.point_jacobian(self.frame)
        rows.A[:, :nv] = J
        np.negative(step.robot.point_drift(self.frame), out=rows.b)
        rows.force_map[...] = J.T

    def read(self, forces: Any, state: None = None) -> Reading:
        return Reading(np.zeros(3) if forces is None else forces.copy())


def _levels(scene: Any, *extra: Any) -> list[list[tuple[Any, float]]]:
    r = scene.robot
    return [
        [
            (scene.com.evaluate(r, 0.0), 10.0),
            (scene.chest.evaluate(r, 0.0), 1.0),
            (scene.posture.evaluate(r, 0.0), 0.01),
            *[(t.evaluate(r, 0.0), 1.0) for t in extra],
        ]
    ]


def test_a_bound_on_one_joints_acceleration(icub: Robot, scene_factory: Callable[..., Any]) -> None:
    scene = scene_factory(icub, 12)
    i = icub.n_base + icub.joint_index("l_elbow")
    target = icub.joint_positions(scene.state).copy()
    target[icub.joint_index("l_elbow")] += 0.5
    push = PostureTask("push", icub, Fixed(target), kp=400.0)
    free = Controller(icub, scene.contacts, settings=WEIGHTED).solve(
        scene.state, _levels(scene, push)
    )
    limit = 0.25 * abs(free.vdot[i])
    ctrl = Controller(icub, scene.contacts, settings=WEIGHTED, terms=[AccelerationBound(i, limit)])
    sol = ctrl.solve(scene.state, _levels(scene, push))
    assert sol.levels[0].status == "solved"
    assert abs(sol.vdot[i]) == pytest.approx(limit, rel=1e-6)  # active, and held
    assert sol.qps[0].x_u[i] == limit and sol.qps[0].x_l[i] == -limit
    assert ctrl.eom_residual(sol) < 1e-8 * np.abs(icub.h).max()


def test_an_inequality_on_a_contact_force(icub: Robot, scene_factory: Callable[..., Any]) -> None:
    scene = scene_factory(icub, 13)
    weight = icub.total_mass * G
    free = Controller(icub, scene.contacts, settings=WEIGHTED).solve(scene.state, _levels(scene))
    assert free.contact_forces["l_foot"][:, 2].sum() > 0.4 * weight
    cap = 0.25 * weight
    ctrl = Controller(
        icub, scene.contacts, settings=WEIGHTED, terms=[NormalForceCap("l_foot", cap)]
    )
    sol = ctrl.solve(scene.state, _levels(scene))
    left, right = (sol.contact_forces[n][:, 2].sum() for n in ("l_foot", "r_foot"))
    assert left <= cap + 1e-6 and left == pytest.approx(cap, rel=1e-6)
    assert left + right == pytest.approx(weight, rel=0.1)
    # the left foot lifted: the cap has no force to act on and must not get in the way
    off = ctrl.solve(scene.state, _levels(scene), {"l_foot": ContactState(active=False)})
    assert off.levels[0].status == "solved" and not off.contact_forces["l_foot"].any()


def test_a_term_with_forces_of_its_own(icub: Robot, scene_factory: Callable[..., Any]) -> None:
    scene = scene_factory(icub, 14)
    hand0 = icub.point_position("l_hand", np.zeros(3))
    # the hand task pushes the hand forwards into the wall: the wall pushes back
    into = FramePositionTask("into", icub, Fixed(hand0 + [0.1, 0.0, 0.0]), frame="l_hand", kp=50.0)
    ctrl = Controller(icub, scene.contacts, settings=WEIGHTED, terms=[Wall("l_hand")])
    sol = ctrl.solve(scene.state, _levels(scene, into))
    assert set(sol.forces) == {"wall"} and "f/wall" in sol.qps[0].blocks
    f = sol.forces["wall"]
    assert f[0] > 1.0  # the wall carries a real force, pushing only
    acc = icub.point_jacobian("l_hand") @ sol.vdot + icub.point_drift("l_hand")
    np.testing.assert_allclose(acc, 0.0, atol=1e-7)
    # eq. 1 over every row with the wall force included
    gen = icub.point_jacobian("l_hand").T @ f
    for spec in ctrl.contacts.values():
        for p, fi in zip(spec.points, sol.contact_forces[spec.name], strict=True):
            gen += icub.point_jacobian(spec.frame, p).T @ fi
    res = icub.M @ sol.vdot + icub.h - icub.S.T @ sol.tau - gen
    assert np.abs(res).max() < 1e-8 * (np.abs(icub.h).max() + np.abs(icub.S.T @ sol.tau).max())


def test_term_names_are_unique(icub: Robot, scene_factory: Callable[..., Any]) -> None:
    scene = scene_factory(icub)
    with pytest.raises(CompileError, match="constraint 'l_foot' is defined twice"):
        Controller(icub, scene.contacts, terms=[NormalForceCap("x", 1.0), _Named("l_foot")])


class _Named(AccelerationBound):
    def __init__(self, name: str) -> None:
        super().__init__(0, 1.0)
        self.name = name
