"""Eq. 2 through the eliminated torque: the rows of the bounded joints, and the
torque-limit term's rows in the layout against −τ_max ≤ T x + t₀ ≤ τ_max."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from lqpscen.constraints import TorqueBounds, TorqueLimitTerm
from lqpscen.model import Robot, State

MakeState = Callable[..., State]


def test_torque_bounds_rows_skip_infinite_limits() -> None:
    tau_max = np.array([10.0, np.inf, 5.0])
    T = np.arange(12.0).reshape(3, 4)
    t0 = np.array([1.0, 2.0, 3.0])
    rows = TorqueBounds(tau_max).rows((T, t0))  # type: ignore[arg-type]
    assert rows.G.shape == (2, 4)
    np.testing.assert_array_equal(rows.G, T[[0, 2]])
    np.testing.assert_array_equal(rows.hi, [9.0, 2.0])
    np.testing.assert_array_equal(rows.lo, [-11.0, -8.0])


@pytest.mark.parametrize("unbounded", [(), (3, 17)])
def test_term_rows_bound_the_torque(
    icub: Robot, make_state: MakeState, term_rows: Callable[..., Any], unbounded: tuple[int, ...]
) -> None:
    """G x within [h_l, h_u] ⇔ |T x + t₀| ≤ τ_max on every bounded joint; joints
    without a bound have no row; all bounded, G starts with T itself."""
    state = make_state(icub, 7)
    icub.update(state)
    tau_max = icub.limits.tau_max.copy()
    tau_max[list(unbounded)] = np.inf
    term = TorqueLimitTerm(TorqueBounds(tau_max))
    _, cons = term_rows(icub, [term], state=state)
    T, t0 = cons.torque
    bounded = np.flatnonzero(np.isfinite(tau_max))
    assert cons.G.shape == (bounded.size, cons.n)
    np.testing.assert_array_equal(cons.G, T[bounded])
    np.testing.assert_array_equal(cons.h_l, -tau_max[bounded] - t0[bounded])
    np.testing.assert_array_equal(cons.h_u, tau_max[bounded] - t0[bounded])
    if not unbounded:
        assert np.shares_memory(cons.G, T)  # a view of the one buffer, not a copy
    # a point on the boundary of one joint's bound, reached through x
    rng = np.random.default_rng(0)
    x = rng.normal(size=cons.n)
    tau = T @ x + t0
    inside = np.all(np.abs(tau[bounded]) <= tau_max[bounded])
    assert inside == bool(np.all((cons.h_l <= cons.G @ x) & (cons.G @ x <= cons.h_u)))
