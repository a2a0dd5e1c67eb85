"""Eq. 1 with τ eliminated, eq. 2 through it, and eq. 8 (loop closure) rows."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.constraints import ClosureSpec, EquationOfMotion, LoopClosure, TorqueBounds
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


def test_torque_bounds_rows_skip_infinite_limits() -> None:
    tau_max = np.array([10.0, np.inf, 5.0])
    T = np.arange(12.0).reshape(3, 4)
    t0 = np.array([1.0, 2.0, 3.0])
    rows = TorqueBounds(tau_max).rows((T, t0))  # type: ignore[arg-type]
    assert rows.G.shape == (2, 4)
    np.testing.assert_array_equal(rows.G, T[[0, 2]])
    np.testing.assert_array_equal(rows.hi, [9.0, 2.0])
    np.testing.assert_array_equal(rows.lo, [-11.0, -8.0])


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
