"""Eq. 1 with τ eliminated: the torque map and the base rows against RNEA, and
the dynamics term's rows in the layout against M v̇ + h = Sᵀτ + Φ f."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.constraints import ContactSpec, ContactTerm, EquationOfMotion
from lqpscen.constraints.dynamics import actuated_rows
from lqpscen.errors import CompileError
from lqpscen.model import Robot, State

MakeState = Callable[..., State]


@pytest.mark.parametrize("seed", [0, 1])
def test_torque_map_and_base_rows_reproduce_rnea(
    icub: Robot, seed: int, make_state: MakeState
) -> None:
    """For random (v̇, f): τ = T x + t₀ and the base rows' residual equal the
    actuated and base parts of rnea(q, v, v̇) − Φ f."""
    state = make_state(icub, seed)
    icub.update(state)
    rng = np.random.default_rng(seed)
    nf = 9
    Phi = rng.normal(size=(icub.nv, nf))
    vdot = rng.normal(size=icub.nv)
    f = rng.normal(size=nf)
    x = np.concatenate((vdot, f))
    eom = EquationOfMotion(icub.nv, icub.n_base)
    T, t0 = eom.torque_map(icub.M, icub.h, Phi)
    A, b = eom.base_rows(icub.M, icub.h, Phi)
    gen = pin.rnea(icub.model, icub.model.createData(), state.q, state.v, vdot) - Phi @ f
    np.testing.assert_allclose(T @ x + t0, gen[6:], rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(A @ x - b, gen[:6], rtol=1e-10, atol=1e-9)
    tau = T @ x + t0
    res = eom.residual(icub.M, icub.h, icub.S, vdot, tau, Phi @ f)
    np.testing.assert_allclose(res[6:], 0.0, atol=1e-9)


def test_unactuated_rows_anywhere(icub: Robot, make_state: MakeState) -> None:
    """A layout with unactuated rows after the joints (a held object's free-flyer):
    the split of eq. 1 follows ``actuated``, not the position of the base."""
    state = make_state(icub, 4)
    icub.update(state)
    rng = np.random.default_rng(4)
    actuated = np.setdiff1d(np.arange(6, icub.nv), [10, 20])  # rows 10 and 20 "passive"
    eom = EquationOfMotion(icub.nv, actuated=actuated)
    assert eom.n_base == 8
    Phi = rng.normal(size=(icub.nv, 4))
    x = rng.normal(size=icub.nv + 4)
    T, t0 = eom.torque_map(icub.M, icub.h, Phi)
    A, b = eom.base_rows(icub.M, icub.h, Phi)
    gen = icub.M @ x[: icub.nv] + icub.h - Phi @ x[icub.nv :]
    np.testing.assert_allclose(T @ x + t0, gen[actuated], atol=1e-9)
    np.testing.assert_allclose(A @ x - b, gen[[0, 1, 2, 3, 4, 5, 10, 20]], atol=1e-9)


@pytest.mark.parametrize("seed", [5, 6])
def test_dynamics_term_rows_are_eq1(
    icub: Robot, seed: int, make_state: MakeState, term_rows: Callable[..., Any]
) -> None:
    """With both feet as contacts: for any x = (v̇, f), τ = T x + t₀ makes the
    actuated rows of M v̇ + h − Sᵀτ − Φ f vanish, and the equality rows A x − b of
    the dynamics term are exactly its base rows; Φ is the sum of the feet's point
    Jacobians."""
    state = make_state(icub, seed)
    icub.update(state)
    feet = []
    for body in ("l_foot", "r_foot"):
        cps = icub.contact_points(body)
        feet.append(ContactTerm(ContactSpec(body, cps.frame, cps.points)))
    layout, cons = term_rows(icub, feet, state=state)
    x = np.random.default_rng(seed).normal(size=cons.n)
    vdot, f = x[: icub.nv], x[icub.nv :]
    gen = np.zeros(icub.nv)
    for term in feet:
        spec, fc = term.spec, x[cons.blocks[f"f/{term.name}"]].reshape(-1, 3)
        for p, fi in zip(spec.points, fc, strict=True):
            gen += icub.point_jacobian(spec.frame, p).T @ fi
    np.testing.assert_allclose(cons.force_map @ f, gen, atol=1e-10)
    T, t0 = cons.torque
    tau = T @ x + t0
    res = icub.M @ vdot + icub.h - icub.S.T @ tau - gen
    scale = np.abs(icub.M @ vdot).max() + np.abs(icub.h).max() + np.abs(gen).max()
    np.testing.assert_allclose(res[6:], 0.0, atol=1e-12 * scale)
    base = layout.rows[0]
    assert base.A.shape == (6, cons.n)
    np.testing.assert_allclose(cons.A[:6] @ x - cons.b[:6], res[:6], atol=1e-12 * scale)


def test_actuated_rows_are_read_from_the_selection(icub: Robot) -> None:
    np.testing.assert_array_equal(actuated_rows(icub.S, icub.na, icub.nv), np.arange(6, icub.nv))
    S = np.zeros((2, 4))
    S[0, 1] = S[1, 1] = 1.0
    with pytest.raises(CompileError, match="must select distinct velocity rows"):
        actuated_rows(S, 2, 4)
