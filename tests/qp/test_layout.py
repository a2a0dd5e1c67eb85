"""The layout from the terms' declarations: where every term's rows and forces
go, when constants and rows are written, and that a step's arrays are its own."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from lqpscen.constraints import (
    ClosureSpec,
    ClosureState,
    ClosureTerm,
    ConstraintTerm,
    ContactSpec,
    ContactTerm,
    Declaration,
    DynamicsTerm,
    EquationOfMotion,
    Step,
    TermRows,
    TorqueBounds,
    TorqueLimitTerm,
    Workspace,
)
from lqpscen.constraints.dynamics import row_index
from lqpscen.errors import CompileError
from lqpscen.model import Robot, State
from lqpscen.qp.layout import Layout


class Spy(ConstraintTerm[None]):
    """One equality row x₀ = 0, one inequality row x₁ ≤ 1; records its calls."""

    def __init__(self, name: str, log: list[str], needs_force_map: bool = False) -> None:
        super().__init__(name)
        self.log = log
        self.needs_force_map = needs_force_map  # type: ignore[misc]

    def declare(self, state: None = None) -> Declaration:
        return Declaration(equalities=1, inequalities=1)

    def constants(self, workspace: Workspace, rows: TermRows) -> None:
        self.log.append(f"constants {self.name}")
        rows.G[0, 1] = 1.0
        rows.upper[0] = 1.0

    def fill(self, step: Step, rows: TermRows, state: None = None) -> None:
        self.log.append(f"fill {self.name}")
        rows.A[0, 0] = 1.0
        rows.b[0] = 0.0


def _terms(robot: Robot, *extra: ConstraintTerm[Any]) -> list[ConstraintTerm[Any]]:
    feet = []
    for body in ("l_foot", "r_foot"):
        cps = robot.contact_points(body)
        feet.append(ContactTerm(ContactSpec(body, cps.frame, cps.points)))
    grip = ClosureTerm(ClosureSpec("grip", "l_hand", "r_hand", dofs=6))
    eom = DynamicsTerm(EquationOfMotion(robot.nv, robot.n_base))
    return [eom, *feet, grip, TorqueLimitTerm(TorqueBounds(robot.limits.tau_max)), *extra]


def _layout(robot: Robot, terms: list[ConstraintTerm[Any]], inputs: list[Any]) -> Layout:
    eom = terms[0]
    assert isinstance(eom, DynamicsTerm)
    decl = tuple(t.declare(i) for t, i in zip(terms, inputs, strict=True))
    return Layout(terms, decl, robot.nv, eom.actuated, row_index(eom.eom.unactuated), robot.na)


def test_rows_and_forces_in_term_order(icub: Robot, scene_factory: Any) -> None:
    scene = scene_factory(icub, 1)
    log: list[str] = []
    terms = _terms(icub, Spy("spy", log))
    inputs = [None, None, None, ClosureState(True), None, None]
    layout = _layout(icub, terms, inputs)
    nv, na = icub.nv, icub.na
    assert list(layout.blocks) == ["vdot", "f/l_foot", "f/r_foot", "closure/grip"]
    assert layout.blocks["f/l_foot"] == slice(nv, nv + 12)
    assert layout.blocks["closure/grip"] == slice(nv + 24, nv + 30) and layout.n == nv + 30
    # equalities: 6 base rows, 6 + 6 (planar feet), 6 (weld), 1 (spy)
    assert [r.A.shape[0] for r in layout.rows] == [6, 6, 6, 6, 0, 1]
    assert layout.m_eq == 25 and layout.m_in == 2 * 16 + 1
    cons = layout.fill(terms, inputs, icub, scene.state)
    # every joint bounded: G is [T; cones; spy] in one view
    assert cons.G.shape == (na + 33, layout.n) and cons.G.base is cons.A.base
    np.testing.assert_array_equal(cons.G[:na], cons.torque.T)
    np.testing.assert_array_equal(cons.G[-1, :2], [0.0, 1.0])
    assert cons.h_u[-1] == 1.0 and cons.h_l[-1] == -np.inf
    np.testing.assert_array_equal(cons.A[-1, :2], [1.0, 0.0])
    assert (cons.x_l == -np.inf).all() and (cons.x_u == np.inf).all()


def test_constants_once_per_layout_and_the_force_map_readers_last(
    icub: Robot, scene_factory: Any
) -> None:
    scene = scene_factory(icub, 2)
    log: list[str] = []
    terms = _terms(icub, Spy("reader", log, needs_force_map=True), Spy("writer", log))
    inputs = [None] * len(terms)
    layout = _layout(icub, terms, inputs)
    assert log == ["constants reader", "constants writer"]
    for _ in range(3):
        layout.fill(terms, inputs, icub, scene.state)
    assert log[2:] == ["fill writer", "fill reader"] * 3


def test_each_step_gets_its_own_arrays(icub: Robot, random_state: Any) -> None:
    terms = _terms(icub)
    inputs = [None] * len(terms)
    layout = _layout(icub, terms, inputs)
    first = random_state(icub, 3)
    icub.update(first)
    a = layout.fill(terms, inputs, icub, first)
    kept = [arr.copy() for arr in (a.A, a.b, a.G, a.h_l, a.h_u, a.x_l, a.x_u)]
    second = random_state(icub, 4)
    icub.update(second)
    b = layout.fill(terms, inputs, icub, second)
    assert not np.array_equal(a.A, b.A)
    for old, arr in zip(kept, (a.A, a.b, a.G, a.h_l, a.h_u, a.x_l, a.x_u), strict=True):
        np.testing.assert_array_equal(arr, old)
    icub.update(State(first.q, first.v))


def test_structure_errors_name_the_terms(icub: Robot) -> None:
    terms = _terms(icub)
    inputs = [None] * len(terms)
    eom = terms[0]
    assert isinstance(eom, DynamicsTerm)
    act, unact = eom.actuated, row_index(eom.eom.unactuated)
    decl = tuple(t.declare(i) for t, i in zip(terms, inputs, strict=True))
    with pytest.raises(CompileError, match="exactly one constraint term must write the torque map"):
        Layout(terms[1:], decl[1:], icub.nv, act, unact, icub.na)
    twin = ContactTerm(ContactSpec("l_foot", "l_foot", np.zeros((1, 3))))
    with pytest.raises(CompileError, match="'l_foot': its force block needs a name not used"):
        Layout([*terms, twin], (*decl, twin.declare(None)), icub.nv, act, unact, icub.na)
