"""Eq. 8: the closure rows against the relative velocity and its derivative,
the closure term's rows in the layout, and the per-step state (active, offset)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import FrozenInstanceError
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.constraints import NOTHING, ClosureSpec, ClosureState, ClosureTerm, LoopClosure
from lqpscen.errors import CompileError
from lqpscen.model import Robot, State

MakeState = Callable[..., State]


@pytest.mark.parametrize("dofs", [3, 6])
@pytest.mark.parametrize("seed", [2, 3])
def test_closure_rows_are_relative_velocity_and_its_derivative(
    icub: Robot, dofs: int, seed: int, make_state: MakeState
) -> None:
    state = make_state(icub, seed)
    icub.update(state)
    spec = ClosureSpec(
        "hands", "l_hand", "r_hand", np.array([0.02, 0.0, 0.05]), np.array([0.0, 0.03, 0.0]), dofs
    )
    closure = LoopClosure(spec)

    def rel_vel() -> np.ndarray:
        dv = icub.point_velocity("l_hand", spec.offset_a) - icub.point_velocity(
            "r_hand", spec.offset_b
        )
        if dofs == 6:
            dw = icub.frame_velocity("l_hand")[3:] - icub.frame_velocity("r_hand")[3:]
            dv = np.concatenate((dv, dw))
        return dv

    rows = closure.rows(icub)
    np.testing.assert_allclose(rows.J @ state.v, rel_vel(), atol=1e-10)
    vdot = np.random.default_rng(seed).normal(size=icub.nv)
    eps = 1e-6
    before = rel_vel()
    icub.update(State(pin.integrate(icub.model, state.q, state.v * eps), state.v + eps * vdot))
    after = rel_vel()
    np.testing.assert_allclose((after - before) / eps, rows.J @ vdot + rows.drift, atol=2e-4)


def test_closure_spec_validation() -> None:
    with pytest.raises(CompileError, match="closure 'c': dofs"):
        ClosureSpec("c", "a", "b", dofs=4)


def test_spec_is_immutable_and_starts_inactive() -> None:
    spec = ClosureSpec("c", "l_hand", "r_hand")
    assert not spec.active
    with pytest.raises(FrozenInstanceError):
        spec.active = True  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        spec.offset_a[0] = 1.0
    offset = np.zeros(3)
    ClosureSpec("d", "l_hand", "r_hand", offset_a=offset)
    offset[0] = 1.0  # the caller's array stays the caller's
    assert offset.flags.writeable


@pytest.mark.parametrize("dofs", [3, 6])
def test_term_rows_hold_the_points_together(
    icub: Robot, dofs: int, make_state: MakeState, term_rows: Callable[..., Any]
) -> None:
    """Active with an offset given at the step: its equality rows are eq. 8 at that
    offset (any v̇ meeting them leaves no relative acceleration), its force columns
    are the rows' transpose; inactive or left out (the spec's state), nothing."""
    state = make_state(icub, 10 + dofs)
    icub.update(state)
    spec = ClosureSpec("hands", "l_hand", "r_hand", offset_b=np.array([0.0, 0.03, 0.0]), dofs=dofs)
    term = ClosureTerm(spec)
    assert term.declare(None) == NOTHING and term.declare(ClosureState(False)) == NOTHING
    offset = np.array([0.02, 0.0, 0.05])
    layout, cons = term_rows(icub, [term], [ClosureState(True, offset)], state)
    rows = layout.rows[1]
    ref = LoopClosure(spec).rows(icub, offset)
    np.testing.assert_array_equal(rows.A[:, : icub.nv], ref.J)
    np.testing.assert_array_equal(rows.b, -ref.drift)
    np.testing.assert_array_equal(rows.force_map, ref.J.T)
    assert (
        cons.blocks["closure/hands"] == rows.columns
        and rows.columns.stop - rows.columns.start == dofs
    )
    vdot = np.random.default_rng(dofs).normal(size=icub.nv)
    vdot -= np.linalg.pinv(rows.A[:, : icub.nv]) @ (rows.A[:, : icub.nv] @ vdot - rows.b)
    a = icub.point_jacobian("l_hand", offset) @ vdot + icub.point_drift("l_hand", offset)
    b = icub.point_jacobian("r_hand", spec.offset_b) @ vdot + icub.point_drift(
        "r_hand", spec.offset_b
    )
    np.testing.assert_allclose(a, b, atol=1e-9)
    np.testing.assert_array_equal(term.read(None, None).forces, np.zeros(dofs))


def test_bad_offset_names_the_closure() -> None:
    term = ClosureTerm(ClosureSpec("grip", "l_hand", "box.handle"))
    with pytest.raises(CompileError, match="closure 'grip': offset_a must be a finite 3-vector"):
        term.offset(ClosureState(True, np.array([0.0, np.nan, 0.0])))
