"""PIQP back-end (dense and sparse) behind one small interface.

One :class:`Solver` per QP level lives for the whole run. The first problem (and
any problem whose dimensions or, for the sparse back-end, sparsity pattern
differ from the previous one) goes through PIQP's ``setup``; later ones only
``update`` the numbers in place, so PIQP keeps its allocations, its KKT
structure and (with ``preconditioner_reuse``) its equilibration. PIQP 0.7 has no
primal warm start; in-place update is the warm start it offers.

Traps handled here (NOTES.md): arguments are passed by keyword; rows of G whose
two bounds are infinite are left out (PIQP would zero them and print a warning
on every solve); non-finite inputs are refused before the solve (PIQP returns
NaN with ``max_iter_reached`` instead of failing); any status other than solved
raises :class:`SolverError` carrying the problem, because ``x`` is garbage then.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np
import piqp
import scipy.sparse as sp
from scipy.linalg import lapack

from lqpscen.errors import SolverError
from lqpscen.solve.problem import QP, FloatArray
from lqpscen.solve.settings import SolverSettings

_potrf = lapack.dpotrf
_potrs = lapack.dpotrs


class Result(NamedTuple):
    """A solved QP: ``x`` (n,), ``status`` (``"solved"``), PIQP's ``iterations``
    (0 when screening found the optimum), ``solve_time`` (s, wall clock of the
    screening, PIQP's update/setup and solve, seen from Python), the
    ``objective`` ½xᵀPx + cᵀx, and ``method``: ``"kkt"`` (the equality-only
    optimum was feasible) or ``"piqp"``."""

    x: FloatArray
    status: str
    iterations: int
    solve_time: float
    objective: float
    method: str = "piqp"


def status_name(status: object) -> str:
    """``Status.PIQP_PRIMAL_INFEASIBLE`` → ``"primal_infeasible"``."""
    name = getattr(status, "name", str(status))
    return name.removeprefix("PIQP_").lower()


class Solver:
    """Solves a sequence of QPs of one level, updating PIQP in place."""

    def __init__(self, settings: SolverSettings | None = None, name: str = "level 0") -> None:
        self.settings = settings if settings is not None else SolverSettings()
        self.name = name
        self._solver: piqp.DenseSolver | piqp.SparseSolver | None = None
        self._key: tuple[object, ...] | None = None
        self.setups = 0  # how many times PIQP was set up (tests and benchmarks read it)
        self.screened = 0  # how many problems the equality-only screening solved

    def _new_solver(self) -> piqp.DenseSolver | piqp.SparseSolver:
        solver = piqp.DenseSolver() if self.settings.backend == "dense" else piqp.SparseSolver()
        st = solver.settings
        st.eps_abs = float(self.settings.eps_abs)
        st.eps_rel = float(self.settings.eps_rel)
        st.max_iter = int(self.settings.max_iter)
        st.preconditioner_iter = int(self.settings.preconditioner_iter)
        st.preconditioner_reuse_on_update = bool(self.settings.preconditioner_reuse)
        st.check_duality_gap = bool(self.settings.check_duality_gap)
        st.verbose = bool(self.settings.verbose)
        st.iterative_refinement_always_enabled = bool(self.settings.iterative_refinement)
        return solver

    def solve(self, qp: QP) -> Result:
        """Solve ``qp``; raise :class:`SolverError` unless PIQP reports solved."""
        qp.check()
        G, h_l, h_u = qp.G, qp.h_l, qp.h_u
        free = np.isneginf(h_l) & np.isposinf(h_u)
        if free.any():
            keep = ~free
            G, h_l, h_u = G[keep], h_l[keep], h_u[keep]
        start = time.perf_counter()
        if self.settings.screening:
            x_eq = self._screen(qp, G, h_l, h_u)
            if x_eq is not None:
                elapsed = time.perf_counter() - start
                self.screened += 1
                return Result(x_eq, "solved", 0, elapsed, qp.objective(x_eq), "kkt")
        if self.settings.backend == "dense":
            self._load_dense(qp, G, h_l, h_u)
        else:
            self._load_sparse(qp, G, h_l, h_u)
        solver = self._solver
        if solver is None:  # unreachable: _load_* always sets it; keeps mypy exact
            raise SolverError(f"{self.name}: solver not set up", status="unsolved", problem=qp)
        status = solver.solve()
        elapsed = time.perf_counter() - start
        name = status_name(status)
        if status != piqp.PIQP_SOLVED:
            # a failed factorisation can leave PIQP's state unusable: start afresh
            self._key = None
            raise SolverError(
                f"QP {self.name} ({qp.n} variables, {qp.n_eq} equalities, {G.shape[0]} "
                f"inequalities) not solved: status {name} after "
                f"{solver.result.info.iter} iterations",
                status=name,
                problem=qp,
            )
        x = np.array(solver.result.x, dtype=np.float64)
        return Result(x, name, int(solver.result.info.iter), elapsed, qp.objective(x))

    def _screen(self, qp: QP, G: FloatArray, h_l: FloatArray, h_u: FloatArray) -> FloatArray | None:
        """Optimum of the problem with its equalities only, if it satisfies every
        inequality and bound within ``eps_abs`` (then it is the QP's optimum);
        else ``None``.

        KKT system ``[P Aᵀ; A 0] [x; λ] = [−c; b]``, solved by its Schur
        complement: ``P = LLᵀ``, ``(A P⁻¹ Aᵀ) λ = −b − A P⁻¹ c``,
        ``x = −P⁻¹ (c + Aᵀ λ)`` (LAPACK potrf/potrs, called directly because their
        Python wrappers' overhead dominates at this size). A P that is not
        positive definite, or rank-deficient equalities, make a factorisation fail:
        PIQP then solves the problem."""
        n, m = qp.n, qp.n_eq
        L, info = _potrf(qp.P, lower=1, clean=0, overwrite_a=0)
        if info != 0:
            return None
        B = np.empty((n, m + 1), order="F")
        B[:, :m] = qp.A.T
        B[:, m] = qp.c
        Y, info = _potrs(L, B, lower=1, overwrite_b=1)
        if info != 0:
            return None
        if m:
            S = qp.A @ Y[:, :m]
            Ls, info = _potrf(S, lower=1, clean=0, overwrite_a=1)
            if info != 0:
                return None
            lam, info = _potrs(Ls, -qp.b - qp.A @ Y[:, m], lower=1)
            if info != 0:
                return None
            x = -(Y[:, m] + Y[:, :m] @ lam)
            scale = 1.0 + float(np.max(np.abs(qp.b)))
            if not float(np.max(np.abs(qp.A @ x - qp.b))) <= 1e-9 * scale:
                return None  # ill-conditioned equalities: let PIQP decide
        else:
            x = -Y[:, 0]
        # every inequality and bound as "≤ 0" in one vector: one reduction decides
        gx = G @ x
        slack = np.concatenate((gx - h_u, h_l - gx, x - qp.x_u, qp.x_l - x))
        if slack.size and not slack.max() <= self.settings.eps_abs:
            return None
        return np.asarray(x, dtype=np.float64)

    def _load_dense(self, qp: QP, G: FloatArray, h_l: FloatArray, h_u: FloatArray) -> None:
        key = ("dense", qp.n, qp.n_eq, G.shape[0])
        # P is symmetric: its transpose is the Fortran-ordered copy PIQP wants, for free
        P = qp.P.T if qp.P.flags.c_contiguous else np.asfortranarray(qp.P)
        A = np.asfortranarray(qp.A)
        Gf = np.asfortranarray(G)
        if key != self._key or self._solver is None:
            self._solver = self._new_solver()
            self._solver.setup(
                P=P, c=qp.c, A=A, b=qp.b, G=Gf, h_l=h_l, h_u=h_u, x_l=qp.x_l, x_u=qp.x_u
            )
            self._key = key
            self.setups += 1
        else:
            self._solver.update(
                P=P, c=qp.c, A=A, b=qp.b, G=Gf, h_l=h_l, h_u=h_u, x_l=qp.x_l, x_u=qp.x_u
            )

    def _load_sparse(self, qp: QP, G: FloatArray, h_l: FloatArray, h_u: FloatArray) -> None:
        # PIQP reads the upper triangle of P only
        P = sp.csc_matrix(np.triu(qp.P))
        A = sp.csc_matrix(qp.A)
        Gs = sp.csc_matrix(G)
        pattern = tuple((m.shape, m.indptr.tobytes(), m.indices.tobytes()) for m in (P, A, Gs))
        key = ("sparse", *pattern)
        if key != self._key or self._solver is None:
            self._solver = self._new_solver()
            self._solver.setup(
                P=P, c=qp.c, A=A, b=qp.b, G=Gs, h_l=h_l, h_u=h_u, x_l=qp.x_l, x_u=qp.x_u
            )
            self._key = key
            self.setups += 1
        else:
            self._solver.update(
                P=P, c=qp.c, A=A, b=qp.b, G=Gs, h_l=h_l, h_u=h_u, x_l=qp.x_l, x_u=qp.x_u
            )
