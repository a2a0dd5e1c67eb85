"""The cost of one QP level and the weighted QP (eq. 12, §4.1).

Cost of a level over ``x = (v̇, f)``, written ``½ xᵀPx + cᵀx`` up to a constant::

    Σᵢ ‖√wᵢ ∘ (Jᵢ v̇ + J̇ᵢ v − v̇desᵢ)‖² + ατ ‖τ‖² + αf Σ_c w_c ‖f_c‖² + αv ‖v̇‖²

(wᵢ a task weight, a scalar or one per row; w_c a force term's weight). With
τ = T x + t₀ (eq. 1, τ eliminated) the regularisation is
``P_reg = 2ατ TᵀT + 2αv I_v̇ + diag(2αf w)``, ``c_reg = 2ατ Tᵀt₀`` and the
constant ``ατ‖t₀‖²``; a task level adds ``2 JᵀWJ`` and ``2 JᵀW d`` with
``d = J̇v − v̇des``. In weighted mode every task of every level is in one QP
(:func:`solve_weighted`); the cascade (§4.2) is :mod:`lqpscen.qp.cascade`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from lqpscen.errors import CompileError
from lqpscen.qp.layout import Constraints
from lqpscen.qp.solution import LevelReport
from lqpscen.solve import QP, Solver

FloatArray = NDArray[np.float64]
Weight = float | FloatArray
_SCALAR = (float, int)
_INF = math.inf


class TermLike(Protocol):
    """A task at one instant (``lqpscen.tasks.TaskTerm``): cost ``‖J v̇ + drift − vdot_des‖²``."""

    @property
    def J(self) -> FloatArray: ...
    @property
    def drift(self) -> FloatArray: ...
    @property
    def vdot_des(self) -> FloatArray: ...


Level = Sequence[tuple[TermLike, Weight]]


class Regularisation(NamedTuple):
    """``ατ ‖τ‖² + αf Σ w_c ‖f_c‖² + αv ‖v̇‖² = ½ xᵀ P x + cᵀ x + k``."""

    P: FloatArray
    c: FloatArray
    k: float


class LevelsResult(NamedTuple):
    """The QPs of one step solved: the last level's ``x``, a report and the QP of
    each level, and the time spent in the solver (s)."""

    x: FloatArray
    reports: list[LevelReport]
    qps: list[QP]
    solve_s: float


SolverFor = Callable[[str], Solver]


def regularisation(
    cons: Constraints,
    torque: float,
    acceleration: float,
    force_diagonal: FloatArray,
) -> Regularisation:
    """The regularisation of every level (module docstring): ``torque`` ατ,
    ``acceleration`` αv, ``force_diagonal`` 2αf w per force variable."""
    n, nv = cons.n, cons.nv
    T, t0 = cons.torque
    TT = T.T
    P = TT @ T
    P *= 2.0 * torque
    flat = P.reshape(-1)
    if acceleration:
        flat[: nv * n : n + 1] += 2.0 * acceleration
    if n > nv:
        flat[nv * n + nv :: n + 1] += force_diagonal
    c = TT @ t0
    c *= 2.0 * torque
    return Regularisation(P, c, float(torque * (t0 @ t0)))


class _Widened(NamedTuple):
    J: FloatArray
    drift: FloatArray
    vdot_des: FloatArray


def _widen(term: TermLike, blocks: Mapping[str, slice], nv: int, n: int) -> TermLike:
    """``term`` with J over all of x (n columns): v̇ columns, or its force block's."""
    block = getattr(term, "block", "vdot")
    J = np.asarray(term.J)
    m = J.shape[0]
    wide = np.zeros((m, n))
    if block == "vdot":
        wide[:, :nv] = J
        return _Widened(wide, term.drift, term.vdot_des)
    cols = blocks.get(block)
    if cols is None:  # the block's term is inactive this step: nothing to act on
        return _Widened(wide, np.zeros(m), np.zeros(m))
    width = cols.stop - cols.start
    if J.shape[1] > width:
        raise CompileError(
            f"a task over '{block}' has {J.shape[1]} columns, the block has {width} variables"
        )
    wide[:, cols.start : cols.start + J.shape[1]] = J
    return _Widened(wide, term.drift, term.vdot_des)


def stack_tasks(
    terms: Sequence[tuple[TermLike, Weight]],
    nv: int,
    blocks: Mapping[str, slice] | None = None,
    n: int | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """All tasks of a level as one ``(J, drift − vdot_des, w)`` with per-row weights.

    J has ``nv`` columns (over v̇) when every task acts on v̇; when one acts on a force
    block (its ``block``, see ``lqpscen.tasks.TaskTerm``) J spans all ``n`` variables
    of x, v̇ first, each task's columns placed at its block's leading columns
    (``blocks`` name → columns of x); a task whose block is absent (its contact
    inactive) contributes void rows (J and d zero)."""
    if not terms:
        return np.zeros((0, nv)), np.zeros(0), np.zeros(0)
    if blocks is not None and n is not None and n > nv:
        for term, _ in terms:
            if getattr(term, "block", "vdot") != "vdot":
                terms = [(_widen(t, blocks, nv, n), wt) for t, wt in terms]
                break
    # plain loops, not comprehensions: this runs for every level of every step
    if len(terms) == 1:  # a level of one task (common in a cascade): nothing to stack
        term, weight = terms[0]
        J = np.asarray(term.J)
        d = term.drift - term.vdot_des
        weights, sizes = [weight], [len(term.drift)]
    else:
        Js, drifts, targets, weights, sizes = [], [], [], [], []
        for term, weight in terms:
            Js.append(term.J)
            drifts.append(term.drift)
            targets.append(term.vdot_des)
            weights.append(weight)
            sizes.append(len(term.drift))
        J = np.concatenate(Js)
        d = np.concatenate(drifts)
        d -= np.concatenate(targets)
    if J.ndim != 2 or J.shape[1] not in (nv, n):
        raise CompileError(f"task Jacobians have {J.shape[-1]} columns, the robot has nv = {nv}")
    # scalar weights (the usual case): checked in Python, one repeat builds the rows
    scalar = True
    for wt in weights:
        if not isinstance(wt, _SCALAR):
            scalar = False
            break
        if not 0.0 <= wt < _INF:  # also refuses NaN
            raise CompileError(f"task weights must be finite and ≥ 0, got {weights}")
    if scalar:
        return J, d, np.array(weights, dtype=float).repeat(sizes)
    w = np.concatenate(
        [
            np.broadcast_to(np.asarray(wt, dtype=float), (m,))
            for wt, m in zip(weights, sizes, strict=True)
        ]
    )
    if not w.min() >= 0.0 or not np.isfinite(w.max()):
        raise CompileError(f"task weights must be finite and ≥ 0, got {weights}")
    return J, d, w


def task_meta(
    names: Sequence[str], terms: Sequence[tuple[TermLike, Weight]]
) -> list[dict[str, Any]]:
    """``[{name, rows, weight}]`` for a QP's ``meta`` (JSON-serialisable)."""
    if len(names) != len(terms):
        raise CompileError(f"{len(names)} task names given for {len(terms)} tasks")
    return [
        {
            "name": str(n),
            "rows": len(t.drift),
            "weight": float(w) if np.ndim(w) == 0 else np.asarray(w, dtype=float).tolist(),
        }
        for n, (t, w) in zip(names, terms, strict=True)
    ]


def level_qp(
    cons: Constraints,
    reg: Regularisation,
    tasks: tuple[FloatArray, FloatArray, FloatArray],
    A: FloatArray,
    b: FloatArray,
    name: str,
    meta: dict[str, Any],
    *,
    mode: str,
    last: bool = False,
) -> QP:
    """One level's QP: the constraints (with equalities ``A x = b``, which the
    cascade extends) and the cost of its stacked ``tasks`` (J, d, w) plus the
    regularisation. The ``last`` (or only) level may take the regularisation's
    arrays themselves. ``mode`` is recorded in the QP's ``meta``."""
    Jt, dt, w = tasks
    P = reg.P if last else reg.P.copy()
    c = reg.c if last else reg.c.copy()
    if Jt.shape[0]:
        # 2 (Jᵀ W J) and 2 Jᵀ W d with the 2 folded into W: scaling by 2 is exact
        Jw = Jt * (2.0 * w)[:, None]
        k = Jt.shape[1]  # nv, or n when a task acts on force variables
        P[:k, :k] += Jt.T @ Jw
        c[:k] += Jw.T @ dt
    meta = {**meta, "level": name, "mode": mode}
    meta["cost_constant"] = float(reg.k + dt @ (w * dt))
    return QP(
        P, c, A, b, cons.G, cons.h_l, cons.h_u, cons.x_l, cons.x_u,
        blocks=dict(cons.blocks), meta=meta,
    )  # fmt: skip


def report(
    qp: QP, res: Any, tasks: tuple[FloatArray, FloatArray, FloatArray], nv: int
) -> LevelReport:
    """The level's :class:`LevelReport` from the solver's result."""
    Jt, dt, w = tasks
    delta = Jt @ res.x[: Jt.shape[1]] + dt
    return LevelReport(
        qp.name,
        res.status,
        res.iterations,
        res.solve_time * 1e3,
        float(res.objective + qp.meta["cost_constant"]),
        float(delta @ (w * delta)),
        qp.n,
        qp.n_eq,
        qp.n_in,  # the assembly never builds rows with two infinite bounds
    )


def solve_weighted(
    cons: Constraints,
    reg: Regularisation,
    levels: Sequence[Level],
    names: Sequence[Sequence[str]] | None,
    meta: Mapping[str, Any],
    solver: SolverFor,
) -> LevelsResult:
    """Eq. 12 (§4.1): the tasks of every level in one QP, named "weighted"."""
    flat = [term for level in levels for term in level]
    tasks = stack_tasks(flat, cons.nv, cons.blocks, cons.n)
    qp_meta = dict(meta)
    if names is not None:
        qp_meta["tasks"] = task_meta([n for level in names for n in level], flat)
    qp = level_qp(cons, reg, tasks, cons.A, cons.b, "weighted", qp_meta, mode="weighted", last=True)
    res = solver("weighted").solve(qp)
    return LevelsResult(res.x, [report(qp, res, tasks, cons.nv)], [qp], res.solve_time)
