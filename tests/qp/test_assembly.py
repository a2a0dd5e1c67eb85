"""A level's cost (eq. 12): the regularisation and the tasks written as
½ xᵀPx + cᵀx + const equal the sums of squares they stand for, for any x."""

from __future__ import annotations

import numpy as np
import pytest

from lqpscen.constraints.dynamics import TorqueMap
from lqpscen.errors import CompileError
from lqpscen.qp.assembly import level_qp, regularisation, stack_tasks, task_meta
from lqpscen.qp.layout import Constraints

NV, NF, NA = 5, 4, 3


class _Task:
    def __init__(self, rng: np.random.Generator, rows: int) -> None:
        self.J = rng.normal(size=(rows, NV))
        self.drift = rng.normal(size=rows)
        self.vdot_des = rng.normal(size=rows)


def _constraints(rng: np.random.Generator) -> Constraints:
    n = NV + NF
    T = rng.normal(size=(NA, n))
    empty = np.zeros((0, n))
    return Constraints(
        n, NV, {"vdot": slice(0, NV), "f/c": slice(NV, n)}, empty, np.zeros(0), empty,
        np.zeros(0), np.zeros(0), np.full(n, -np.inf), np.full(n, np.inf),
        TorqueMap(T, rng.normal(size=NA)), rng.normal(size=(NV, NF)),
    )  # fmt: skip


def _quadratic(P: np.ndarray, c: np.ndarray, k: float, x: np.ndarray) -> float:
    return float(0.5 * x @ P @ x + c @ x + k)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_regularisation_is_the_sum_of_squares(seed: int) -> None:
    rng = np.random.default_rng(seed)
    cons = _constraints(rng)
    a_tau, a_v, a_f = 1e-4, 1e-6, 1e-5
    w = np.array([1.0, 1.0, 7.0, 7.0])  # two force terms of two variables each
    reg = regularisation(cons, a_tau, a_v, 2.0 * a_f * w)
    T, t0 = cons.torque
    for _ in range(5):
        x = rng.normal(size=cons.n)
        expected = (
            a_tau * np.sum((T @ x + t0) ** 2)
            + a_v * np.sum(x[:NV] ** 2)
            + a_f * np.sum(w * x[NV:] ** 2)
        )
        assert _quadratic(reg.P, reg.c, reg.k, x) == pytest.approx(expected, rel=1e-12)


def test_level_cost_adds_the_weighted_task_residuals() -> None:
    rng = np.random.default_rng(3)
    cons = _constraints(rng)
    reg = regularisation(cons, 1e-4, 1e-6, np.full(NF, 2e-5))
    tasks = [(_Task(rng, 3), 2.0), (_Task(rng, 2), np.array([0.5, 4.0]))]
    stacked = stack_tasks(tasks, NV)
    qp = level_qp(cons, reg, stacked, cons.A, cons.b, "level 0", {"t": 1.0}, mode="hierarchical")
    assert qp.meta["t"] == 1.0 and qp.meta["level"] == "level 0"
    assert qp.meta["mode"] == "hierarchical"
    for _ in range(5):
        x = rng.normal(size=cons.n)
        expected = _quadratic(reg.P, reg.c, reg.k, x)
        for task, weight in tasks:
            r = task.J @ x[:NV] + task.drift - task.vdot_des
            expected += float(np.sum(weight * r**2))
        got = _quadratic(qp.P, qp.c, qp.meta["cost_constant"], x)
        assert got == pytest.approx(expected, rel=1e-12)
    # a level that is not the last works on copies: the regularisation stays as it was
    np.testing.assert_array_equal(reg.P, regularisation(cons, 1e-4, 1e-6, np.full(NF, 2e-5)).P)


def test_stacked_weights_and_bad_inputs() -> None:
    rng = np.random.default_rng(4)
    a, b = _Task(rng, 3), _Task(rng, 2)
    J, d, w = stack_tasks([(a, 2.0), (b, np.array([0.5, 4.0]))], NV)
    np.testing.assert_array_equal(J, np.vstack((a.J, b.J)))
    np.testing.assert_array_equal(d, np.concatenate((a.drift - a.vdot_des, b.drift - b.vdot_des)))
    np.testing.assert_array_equal(w, [2.0, 2.0, 2.0, 0.5, 4.0])
    assert task_meta(["a", "b"], [(a, 2.0), (b, np.array([0.5, 4.0]))]) == [
        {"name": "a", "rows": 3, "weight": 2.0},
        {"name": "b", "rows": 2, "weight": [0.5, 4.0]},
    ]
    for bad in (-1.0, float("nan"), np.array([1.0, np.inf])):
        with pytest.raises(CompileError, match="task weights must be finite and ≥ 0"):
            stack_tasks([(a, 1.0), (b, bad)], NV)
    with pytest.raises(CompileError, match="columns, the robot has nv = 6"):
        stack_tasks([(a, 1.0)], 6)
    with pytest.raises(CompileError, match="1 task names given for 2 tasks"):
        task_meta(["a"], [(a, 1.0), (b, 1.0)])
