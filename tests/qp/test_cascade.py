"""The strict hierarchy (§4.2) in isolation: the reduction of a level's rows to
the new directions they constrain, and the cascade on a toy problem where each
level's optimum is known in closed form."""

from __future__ import annotations

import numpy as np

from lqpscen.constraints.dynamics import TorqueMap
from lqpscen.qp.assembly import Regularisation
from lqpscen.qp.cascade import extend_equalities, independent_rows, row_basis, solve_cascade
from lqpscen.qp.layout import Constraints
from lqpscen.solve import Solver, SolverSettings


def testindependent_rows_keep_the_same_affine_set() -> None:
    rng = np.random.default_rng(0)
    n = 20
    B = rng.normal(size=(6, n))
    # E: 2 new directions, 2 rows inside rowspace(B), 1 duplicate of a new one
    new = rng.normal(size=(2, n))
    E = np.vstack((new, rng.normal(size=(2, 6)) @ B, 3.0 * new[:1]))
    R = independent_rows(E, B)
    assert R.shape[0] == 2
    assert np.linalg.matrix_rank(np.vstack((B, R))) == 8
    # same affine set: the stacked rows of E lie in rowspace([B; R])
    basis = np.vstack((B, R))
    coef, *_ = np.linalg.lstsq(basis.T, E.T, rcond=None)
    np.testing.assert_allclose(basis.T @ coef, E.T, atol=1e-9)
    # full-rank, independent rows are returned as they are
    np.testing.assert_array_equal(independent_rows(new, B), new)
    # a rank-deficient B still works (falls back to an orthonormal basis)
    Bd = np.vstack((B, B[:1]))
    assert independent_rows(E, Bd).shape[0] == 2


def test_row_basis_is_orthonormal_and_spans_the_rows() -> None:
    rng = np.random.default_rng(1)
    A = rng.normal(size=(3, 7))
    A = np.vstack((A, A[0] + 2 * A[1]))  # rank 3
    Q = row_basis(A)
    assert Q.shape == (3, 7)
    np.testing.assert_allclose(Q @ Q.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(A - (A @ Q.T) @ Q, 0.0, atol=1e-12)


def _free(n: int) -> Constraints:
    """No constraints at all on x ∈ Rⁿ (n = nv: no forces, no torques)."""
    empty = np.zeros((0, n))
    return Constraints(
        n, n, {"vdot": slice(0, n)}, empty, np.zeros(0), empty, np.zeros(0), np.zeros(0),
        np.full(n, -np.inf), np.full(n, np.inf), TorqueMap(empty, np.zeros(0)), np.zeros((n, 0)),
    )  # fmt: skip


class _Task:
    def __init__(self, J: list[list[float]], target: list[float]) -> None:
        self.J = np.array(J, dtype=float)
        self.drift = np.zeros(len(target))
        self.vdot_des = np.array(target, dtype=float)


def test_each_level_keeps_the_optima_of_the_levels_above() -> None:
    """x ∈ R³. Level 0: x₀ + x₁ = 1. Level 1: x₀ = 2 and x₁ = 2 (conflicting with
    level 0: its optimum on the line x₀ + x₁ = 1 is x₀ = x₁ = ½). Level 2: x₂ = 5
    and x₀ = 0 (the latter impossible without breaking level 1)."""
    cons = _free(3)
    reg = Regularisation(1e-12 * np.eye(3), np.zeros(3), 0.0)
    levels = [
        [(_Task([[1, 1, 0]], [1.0]), 1.0)],
        [(_Task([[1, 0, 0], [0, 1, 0]], [2.0, 2.0]), 1.0)],
        [(_Task([[0, 0, 1]], [5.0]), 1.0), (_Task([[1, 0, 0]], [0.0]), 1.0)],
    ]
    solvers: dict[str, Solver] = {}

    def solver(name: str) -> Solver:
        return solvers.setdefault(name, Solver(SolverSettings(screening=False), name))

    x, reports, qps, _ = solve_cascade(cons, reg, levels, None, {"time": 0.0}, solver)
    np.testing.assert_allclose(x, [0.5, 0.5, 5.0], atol=1e-6)
    assert [r.name for r in reports] == ["level 0", "level 1", "level 2"]
    assert set(solvers) == {"level 0", "level 1", "level 2"}
    # level 1 holds level 0's row; level 2 both of level 1's rows, reduced to what
    # is new: x₀ + x₁ = 1 is already there, so one independent row joins it
    assert [q.n_eq for q in qps] == [0, 1, 2]
    np.testing.assert_allclose(qps[2].A @ x, qps[2].b, atol=1e-7)  # PIQP eps_abs
    assert qps[1].meta["index"] == 1 and qps[1].meta["mode"] == "hierarchical"
    assert reports[1].task_cost > 1.0  # level 1 could not be met: its residual stays


def test_extend_equalities_is_independent_rows_joined_to_the_equalities() -> None:
    """The next level's equalities: [A; E] itself when E adds independent directions
    (decided by one Cholesky of the Gram matrix), else A with independent_rows(E, A);
    always the same affine set as stacking E."""
    rng = np.random.default_rng(7)
    n, nv = 14, 9
    A = rng.normal(size=(5, n))
    A[:2, nv:] = 0.0  # two rows over v̇ alone, like a contact's
    x = rng.normal(size=n)
    b = A @ x
    inside = (rng.normal(size=(1, 2)) @ A[:2])[:, :nv]
    cases = {
        "independent": rng.normal(size=(3, nv)),
        "partly inside A": np.vstack((rng.normal(size=(1, nv)), inside)),
        "duplicate rows": np.repeat(rng.normal(size=(1, nv)), 2, axis=0),
    }
    for name, J in cases.items():
        E = np.zeros((J.shape[0], n))
        E[:, :nv] = J
        A2, b2 = extend_equalities(A, b, J, x)
        R = independent_rows(E, A)
        np.testing.assert_array_equal(A2, np.vstack((A, R)), err_msg=name)
        np.testing.assert_array_equal(b2, np.concatenate((b, R @ x)), err_msg=name)
        assert np.linalg.matrix_rank(A2) == A2.shape[0], name
        np.testing.assert_allclose(A2 @ x, b2, atol=1e-12, err_msg=name)
    sizes = [extend_equalities(A, b, J, x)[0].shape[0] for J in cases.values()]
    assert sizes == [8, 6, 6]
