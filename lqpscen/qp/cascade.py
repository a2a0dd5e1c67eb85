"""The strict hierarchy of §4.2: one QP per level, in priority order.

Level k's QP holds its own tasks as the cost (:mod:`lqpscen.qp.assembly`) and
the optimal task residuals of every level above it as equalities ``δ = δ*``.
With ``δᵢ = Jᵢ v̇ + dᵢ`` those rows are ``Jᵢ v̇ = Jᵢ v̇*`` (v̇* level i's
solution). They are redundant with each other and with the physical
equalities as soon as tasks overlap (a posture and a hand task, a foot task and
its contact); they are therefore reduced to the new directions they constrain
(:func:`independent_rows`: the rows projected off the equalities already
present, and an orthonormal basis of those when they are rank-deficient),
which is the same affine set without the rank deficiency that slows an
interior-point solver down and makes the active-set screening's Schur
complement singular.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import lapack

from lqpscen.errors import CompileError, SolverError
from lqpscen.qp.assembly import (
    Level,
    LevelsResult,
    Regularisation,
    SolverFor,
    level_qp,
    report,
    stack_tasks,
    task_meta,
)
from lqpscen.qp.layout import Constraints
from lqpscen.qp.solution import LevelReport
from lqpscen.solve import QP

FloatArray = NDArray[np.float64]


def solve_cascade(
    cons: Constraints,
    reg: Regularisation,
    levels: Sequence[Level],
    names: Sequence[Sequence[str]] | None,
    meta: Mapping[str, Any],
    solver: SolverFor,
) -> LevelsResult:
    """Solve ``levels`` in turn, level k named ``"level k"`` (its solver is
    ``solver("level k")``); each level's task rows, reduced, join the
    equalities of the levels below it. A level that fails raises
    ``SolverError`` with its QP attached."""
    if not levels:
        raise CompileError("hierarchical mode needs at least one level of tasks")
    A, b = cons.A, cons.b
    x = np.zeros(cons.n)
    solve_s = 0.0
    reports: list[LevelReport] = []
    qps: list[QP] = []
    for k, level in enumerate(levels):
        tasks = stack_tasks(level, cons.nv, cons.blocks, cons.n)
        name = f"level {k}"
        level_meta = {**meta, "index": k}
        if names is not None:
            level_meta["tasks"] = task_meta(names[k], level)
        last = k + 1 == len(levels)
        qp = level_qp(cons, reg, tasks, A, b, name, level_meta, mode="hierarchical", last=last)
        try:
            res = solver(name).solve(qp)
        except SolverError as exc:
            # the levels above, solved, with the one that failed: kept with the step
            exc.levels = [*qps, qp]
            raise
        solve_s += res.solve_time
        x = res.x
        reports.append(report(qp, res, tasks, cons.nv))
        qps.append(qp)
        Jt = tasks[0]
        if not last and Jt.shape[0] > 0:
            # δ = δ*: this level's task rows, reduced to the new directions
            A, b = extend_equalities(A, b, Jt, x)
    return LevelsResult(x, reports, qps, solve_s)


def extend_equalities(
    A: FloatArray, b: FloatArray, J: FloatArray, x: FloatArray, rtol: float = 1e-9
) -> tuple[FloatArray, FloatArray]:
    """The equalities of the next level, ``[A; R] x = [b; R x*]``, with ``R =
    independent_rows(E, A)`` for the level's task rows ``E = [J 0]`` (J over the
    leading columns of x) and its solution ``x*``.

    The usual case, ``[A; E]`` of full row rank, is decided by one Cholesky
    factorisation of the Gram matrix of ``[A; E]``: its trailing block ``L₂₂``
    satisfies ``L₂₂ L₂₂ᵀ = E′E′ᵀ`` (``E′`` as in :func:`independent_rows`, the
    Schur complement of ``A Aᵀ``), so its pivots are the ones that function tests,
    and ``[A; E]`` is then the next level's matrix as it is. Any other case goes
    through :func:`independent_rows`."""
    mA, n = A.shape
    m = J.shape[0]
    K = np.zeros((mA + m, n))
    K[:mA] = A
    E = K[mA:]
    E[:, : J.shape[1]] = J
    L, info = lapack.dpotrf(K @ K.T, lower=1, clean=0, overwrite_a=1)
    if info == 0:
        scale = max(float(np.maximum.reduce(np.abs(J), axis=None)), 1.0) ** 2
        if float(np.minimum.reduce(np.abs(L.diagonal()[mA:]))) ** 2 > rtol * scale * n:
            return K, np.concatenate((b, E @ x))
    new = independent_rows(E, A, rtol)
    if not new.shape[0]:
        return A, b
    return np.vstack((A, new)), np.concatenate((b, new @ x))


def row_basis(A: FloatArray, rtol: float = 1e-10) -> FloatArray:
    """Orthonormal basis (r×n) of the row space of ``A`` (SVD)."""
    if A.shape[0] == 0:
        return np.zeros((0, A.shape[1]))
    _, sv, Vt = np.linalg.svd(A, full_matrices=False)
    keep = sv > rtol * max(float(sv[0]), 1.0)
    return np.asarray(Vt[keep], dtype=np.float64)


def independent_rows(E: FloatArray, B: FloatArray, rtol: float = 1e-9) -> FloatArray:
    """Rows R with ``{x : B x = B x*, R x = R x*} = {x : B x = B x*, E x = E x*}``
    and ``[B; R]`` of full row rank.

    ``E' = E − E Bᵀ (B Bᵀ)⁻¹ B`` is E with its components along B's rows removed.
    When E' has full row rank (the usual case: tasks of different levels act on
    different things) E itself is returned; otherwise an orthonormal basis of
    the row space of E' (eigendecomposition of E'E'ᵀ). Cholesky factorisations
    decide the ranks cheaply; a rank-deficient B falls back to SVDs."""
    m = E.shape[0]
    if m == 0:
        return E
    if B.shape[0]:
        L, info = lapack.dpotrf(B @ B.T, lower=1, clean=0)
        if info != 0:  # B itself rank-deficient: orthonormalise it first
            Q = row_basis(B)
            Ep = E - (E @ Q.T) @ Q
        else:
            Z, info = lapack.dpotrs(L, B @ E.T, lower=1)
            Ep = E - Z.T @ B
    else:
        Ep = E
    H = Ep @ Ep.T
    scale = max(float(np.abs(E).max()), 1.0) ** 2
    Lh, info = lapack.dpotrf(H, lower=1, clean=0)
    if info == 0 and float(np.abs(Lh.diagonal()).min()) ** 2 > rtol * scale * E.shape[1]:
        return E
    lam, U = np.linalg.eigh(H)
    keep = lam > rtol * scale * E.shape[1]
    return np.asarray((U[:, keep].T @ Ep) / np.sqrt(lam[keep])[:, None], dtype=np.float64)
