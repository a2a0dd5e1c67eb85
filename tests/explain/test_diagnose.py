"""The elastic diagnosis of an infeasible QP (lqpscen.solve.diagnose) on constructed
problems whose culprit is known."""

from __future__ import annotations

import numpy as np
import pytest

from lqpscen.errors import SolverError
from lqpscen.solve import QP, Solver
from lqpscen.solve.diagnose import diagnose


def _qp(
    n: int, A: np.ndarray, b: np.ndarray, G: np.ndarray, lo: np.ndarray, hi: np.ndarray, rows: list
) -> QP:
    return QP(
        np.eye(n), np.zeros(n), A, b, G, lo, hi, np.full(n, -np.inf), np.full(n, np.inf),
        meta={"level": "level 1", "rows": rows},
    )  # fmt: skip


def test_two_contradicting_equalities_are_both_named() -> None:
    # x0 = 0 (a higher level's task) and x0 = 1 (a closure): no x meets both
    A = np.array([[1.0, 0.0], [1.0, 0.0]])
    rows = [
        {
            "name": "level 0 tasks (hold)",
            "kind": "task",
            "section": "eq",
            "rows": [0, 1],
            "unit": "m/s²",
            "scale": 9.81,
        },
        {
            "name": "closure grip (eq. 8)",
            "kind": "task",
            "section": "eq",
            "rows": [1, 2],
            "unit": "m/s²",
            "scale": 9.81,
        },
    ]
    qp = _qp(2, A, np.array([0.0, 1.0]), np.zeros((0, 2)), np.zeros(0), np.zeros(0), rows)
    with pytest.raises(SolverError):
        Solver().solve(qp)
    d = diagnose(qp)
    assert {c.name for c in d.culprits} == {"level 0 tasks (hold)", "closure grip (eq. 8)"}
    # the gap of 1 is shared: the amounts add up to it
    assert sum(c.amount for c in d.culprits) == pytest.approx(1.0, abs=1e-6)


def _load_case(inertia: float) -> QP:
    """One joint holding 20 N·m of gravity load: τ = 20 + inertia · a (N·m), |τ| ≤ 5 N·m,
    with a ≥ −1 rad/s² (its position limit: it may not fall faster; to_unit h²/2 for
    h = 0.125 s); a second joint whose bound is met."""
    G = np.array([[inertia, 0.0], [0.0, 1.0]])
    offset = 20.0
    rows = [
        {
            "name": "l_knee torque bound",
            "kind": "torque",
            "section": "in",
            "rows": [0, 1],
            "unit": "N·m",
            "limit": 5.0,
            "limit_lo": -5.0,
            "offset": offset,
            "scale": 5.0,
        },
        {
            "name": "l_hip torque bound",
            "kind": "torque",
            "section": "in",
            "rows": [1, 2],
            "unit": "N·m",
            "limit": 5.0,
            "limit_lo": -5.0,
            "offset": 0.0,
            "scale": 5.0,
        },
        {
            "name": "l_knee position limit (eq. 3)",
            "kind": "position",
            "section": "bound",
            "rows": [0, 1],
            "lo": -1.0,
            "hi": 50.0,
            "unit": "rad",
            "to_unit": 0.0078125,
            "scale": 0.1,
        },
    ]
    qp = _qp(
        2,
        np.zeros((0, 2)),
        np.zeros(0),
        G,
        np.array([-5.0 - offset, -5.0]),
        np.array([5.0 - offset, 5.0]),
        rows,
    )
    qp.x_l[0], qp.x_u[0] = -1.0, 50.0
    with pytest.raises(SolverError):
        Solver().solve(qp)
    return qp


def test_a_torque_bound_too_small_to_hold_a_load_is_named_first_with_its_figures() -> None:
    # a light link (inertia 0.2): falling fast enough to need only 5 N·m means
    # a = −75 rad/s², 0.58 rad past the limit (5.8 × its 0.1 rad scale), while the
    # bound is short by 14.8 N·m (3 × its 5 N·m): the torque bound gives, alone
    d = diagnose(_load_case(0.2))
    assert [c.name for c in d.culprits] == ["l_knee torque bound"]
    first = d.culprits[0]
    assert first.needed == pytest.approx(19.8, abs=1e-4)  # τ at a = −1
    assert first.limit == 5.0
    assert first.amount == pytest.approx(14.8, abs=1e-4)
    assert first.message == "l_knee torque bound: needs 19.8 N·m, limit 5 N·m"


def test_a_heavy_link_makes_the_position_limit_the_cheaper_culprit() -> None:
    # inertia 2: a = −7.5 rad/s² suffices, 0.05 rad past the limit (0.5 of its scale)
    d = diagnose(_load_case(2.0))
    assert [c.name for c in d.culprits] == ["l_knee position limit (eq. 3)"]
    assert d.culprits[0].amount == pytest.approx(6.5 * 0.0078125, rel=1e-5)


def test_a_qp_without_named_rows_is_refused() -> None:
    qp = _qp(1, np.zeros((0, 1)), np.zeros(0), np.zeros((0, 1)), np.zeros(0), np.zeros(0), [])
    with pytest.raises(SolverError, match="names no rows"):
        diagnose(qp)
