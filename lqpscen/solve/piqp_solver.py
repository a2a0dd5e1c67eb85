"""PIQP back-end (dense and sparse) behind one small interface.

One :class:`Solver` per QP level lives for the whole run. The first problem (and
any problem whose dimensions or, for the sparse back-end, sparsity pattern
differ from the previous one) goes through PIQP's ``setup``; later ones only
``update`` the numbers in place, so PIQP keeps its allocations, its KKT
structure and (with ``preconditioner_reuse``) its equilibration. PIQP 0.7 has no
primal warm start; in-place update is the warm start it offers.

Active-set screening (``SolverSettings.screening``) is the warm start that pays:
consecutive control steps 1 ms apart almost always have the same optimal
active set (often the empty one). The solver remembers the active set of its
last solution; the next problem is first solved as the equality-constrained QP
with those constraints held as equalities (one Cholesky-based KKT solve), and
that point is accepted only if it passes the QP's optimality conditions —
every other constraint satisfied, every held constraint's multiplier of the
right sign, within ``eps_abs``. Otherwise the next set is one primal active-set
step from it — the held constraints whose multipliers pull released, or the
violated constraints added — or the empty set; after a few sets (``_SCREENS``)
PIQP solves the problem and its duals give the next active set. The answer is
exact either way: the screening never accepts a non-optimal point. The steps
matter because PIQP's duals often flag a constraint resting weakly on its bound
as active (a joint at its limit with a near-zero multiplier), so its active set
alone would fail every following step; and because a contact switch or a
reference change moves a constraint or two in or out at a time.

Traps of PIQP 0.7 handled here: arguments are passed by keyword; rows of G whose
two bounds are infinite are left out (PIQP would zero them and print a warning
on every solve); non-finite inputs are refused before the solve (PIQP returns
NaN with ``max_iter_reached`` instead of failing); any status other than solved
raises :class:`SolverError` carrying the problem, because ``x`` is garbage then.
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

import numpy as np
import piqp
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.linalg import lapack

from lqpscen.errors import SolverError
from lqpscen.solve.problem import QP, FloatArray
from lqpscen.solve.settings import SolverSettings

#: indices of (G rows at h_u, G rows at h_l, variables at x_u, variables at x_l)
_ActiveSet = tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.intp], NDArray[np.intp]]
_NONE = np.zeros(0, dtype=np.intp)
_EMPTY: _ActiveSet = (_NONE, _NONE, _NONE, _NONE)

#: active sets the screening tries per problem before PIQP (the remembered one, then
#: each refinement of it or the empty one)
_SCREENS = 4

_potrf = lapack.dpotrf
_potrs = lapack.dpotrs
_trtrs = lapack.dtrtrs
_posv = lapack.dposv
#: ``ndarray.max`` without its Python-level wrapper (the same reduction)
_max = np.maximum.reduce

#: the sign that makes a held constraint's multiplier ≤ 0 when it pushes, per part of
#: an active set (upper rows, lower rows, upper bounds, lower bounds)
_PUSH = np.array([-1.0, 1.0, -1.0, 1.0])


def _push_signs(*sizes: int) -> FloatArray:
    """``_PUSH`` repeated over the parts of an active set of these sizes."""
    return _PUSH.repeat(sizes)


class Result(NamedTuple):
    """A solved QP: ``x`` (n,), ``status`` (``"solved"``), PIQP's ``iterations``
    (0 when screening found the optimum), ``solve_time`` (s, wall clock of the
    screening, PIQP's update/setup and solve, seen from Python), the
    ``objective`` ½xᵀPx + cᵀx, and ``method``: ``"kkt"`` (the screening's
    active set was optimal) or ``"piqp"``."""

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
        self.screened = 0  # how many problems the active-set screening solved
        self._active: _ActiveSet = _EMPTY
        #: set by _screen when the active set it tried had multipliers of the wrong sign
        self._refined: _ActiveSet | None = None
        self._active_shape: tuple[int, int, int] | None = None
        #: the problem whose P was last factored, and its factor (None: not definite)
        self._factored: QP | None = None
        self._factor_L: FloatArray | None = None
        self._units: tuple[_ActiveSet, int, NDArray[np.intp], NDArray[np.intp]] | None = None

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
        # The values are checked only before PIQP: the screening accepts a point only
        # if every slack is ≤ eps_abs and the objective is finite, which no NaN or
        # wrong-signed infinity in the inputs lets through (it propagates into x, the
        # slacks or ½xᵀPx); a rejected problem then reaches the check below.
        qp.check_shapes()
        G, h_l, h_u = qp.G, qp.h_l, qp.h_u
        if h_u.size and _max(h_u) == np.inf:  # rarely: only then look for rows free on both sides
            keep = ~(np.isneginf(h_l) & np.isposinf(h_u))
            G, h_l, h_u = G[keep], h_l[keep], h_u[keep]
        start = time.perf_counter()
        shape = (qp.n, qp.n_eq, G.shape[0])
        if self.settings.screening:
            active = self._active if self._active_shape == shape else _EMPTY
            tried_empty = active is _EMPTY
            x_eq = None
            self._factored = None  # P is factored once per call, whatever its sets
            for _ in range(_SCREENS):
                self._refined = None
                x_eq = self._screen(qp, G, h_l, h_u, active)
                if x_eq is not None:
                    break
                # next: the set _screen refined (held constraints that pulled released,
                # or violated ones added), else the empty set, else PIQP
                following = self._refined
                if following is None:
                    if tried_empty:
                        break
                    following = _EMPTY
                active = following
                tried_empty = tried_empty or following is _EMPTY
            if x_eq is not None:
                objective = qp.objective(x_eq)
                if math.isfinite(objective):
                    elapsed = time.perf_counter() - start
                    self.screened += 1
                    self._active, self._active_shape = active, shape
                    return Result(x_eq, "solved", 0, elapsed, objective, "kkt")
        qp.check_values()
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
        if self.settings.screening:
            self._active, self._active_shape = self._active_from_piqp(G.shape[0], qp.n), shape
        return Result(x, name, int(solver.result.info.iter), elapsed, qp.objective(x))

    def _factor(self, qp: QP) -> FloatArray | None:
        """The Cholesky factor L (lower) of ``qp.P``, computed once per problem and
        shared by the active sets tried on it (None: P is not positive definite)."""
        if self._factored is not qp:
            L, info = _potrf(qp.P, lower=1, clean=0, overwrite_a=0)
            self._factored, self._factor_L = qp, (L if info == 0 else None)
        return self._factor_L

    def _screen(
        self, qp: QP, G: FloatArray, h_l: FloatArray, h_u: FloatArray, active: _ActiveSet
    ) -> FloatArray | None:
        """The QP's optimum if ``active`` is its optimal active set, else ``None``.

        The constraints of ``active`` are made equalities with the problem's own
        ``A x = b``, giving ``Ã x = b̃``; the KKT system ``[P Ãᵀ; Ã 0] [x; λ] =
        [−c; b̃]`` is solved by its Schur complement (``P = LLᵀ``, factored once per
        problem by :meth:`_factor`; ``(Ã P⁻¹ Ãᵀ) λ = −b̃ − Ã P⁻¹ c``,
        ``x = −P⁻¹ (c + Ãᵀ λ)``; LAPACK potrf/trtrs/posv called directly, their
        Python wrappers' overhead dominating at this size). ``x`` is optimal for the
        convex QP iff it satisfies every other inequality and bound and the
        multipliers of the active ones have the sign of a pushing constraint (KKT
        conditions) — both checked within ``eps_abs``. A P that is not positive
        definite or dependent active rows make a factorisation fail: PIQP then
        decides."""
        L = self._factor(qp)
        if L is None:
            return None
        n, m0 = qp.n, qp.n_eq
        ru, rl, bu, bl = active
        nu, nl, nbu = ru.size, rl.size, bu.size
        m = m0 + nu + nl + nbu + bl.size
        # [Ãᵀ c] in one Fortran-ordered buffer, the layout trtrs wants; Ã is its
        # transpose (a C-ordered view). Held bounds are unit columns.
        B = np.empty((n, m + 1), order="F")
        B[:, :m0] = qp.A.T
        if m > m0:
            k = m0 + nu + nl
            pieces = [qp.b]
            if nu:
                B[:, m0 : m0 + nu] = G[ru].T
                pieces.append(h_u[ru])
            if nl:
                B[:, m0 + nu : k] = G[rl].T
                pieces.append(h_l[rl])
            if k < m:
                B[:, k:m] = 0.0
                rows, cols = self._unit_columns(active, k)
                B[rows, cols] = 1.0
                if nbu:
                    pieces.append(qp.x_u[bu])
                if bl.size:
                    pieces.append(qp.x_l[bl])
            bt = np.concatenate(pieces)
        else:
            bt = qp.b
        B[:, m] = qp.c
        At = B[:, :m].T
        # W = L⁻¹ [Ãᵀ c]: one triangular solve instead of potrs's two, since
        # Ã P⁻¹ Ãᵀ = Wₐᵀ Wₐ and P⁻¹ v = L⁻ᵀ (L⁻¹ v)
        W, info = _trtrs(L, B, lower=1)
        if info != 0:
            return None
        if m:
            Wa, wc = W[:, :m], W[:, m]
            S = Wa.T @ Wa
            # Jacobi-scale the Schur complement: the base rows of eq. 1 see the
            # weakly regularised forces (P⁻¹ ~ 1/αf) and dwarf the task rows
            # (its diagonal holds sums of squares: ≥ 0 as computed)
            d = 1.0 / np.sqrt(S.diagonal() + 1e-300)
            S *= d[:, None]
            S *= d
            # potrf and potrs of the scaled complement in one LAPACK call
            Ls, lt, info = _posv(S, d * (-bt - Wa.T @ wc), lower=1, overwrite_a=1)
            if info != 0:
                return None
            lam = d * lt
            x, _ = _trtrs(L, wc + Wa @ lam, lower=1, trans=1)
            x = -x
            scale = 1e-9 * (1.0 + float(_max(np.abs(bt))))
            for _ in range(2):  # iterative refinement with the same factors
                r2 = At @ x - bt
                if float(_max(np.abs(r2))) <= scale:
                    break
                r1 = qp.P @ x + At.T @ lam + qp.c
                u1, _ = _trtrs(L, r1, lower=1)  # L⁻¹ r1; Ã P⁻¹ r1 = Wₐᵀ u1
                dl, _ = _potrs(Ls, d * (r2 - Wa.T @ u1), lower=1)
                dlam = d * dl
                dx, _ = _trtrs(L, u1 + Wa @ dlam, lower=1, trans=1)
                x = x - dx
                lam = lam + dlam
            else:
                if not float(_max(np.abs(At @ x - bt))) <= scale:
                    return None  # ill-conditioned equalities: let PIQP decide
            if m > m0:
                # multipliers: ≥ 0 on upper bounds met, ≤ 0 on lower bounds met, i.e.
                # sign · λ ≤ 0 with sign −1 on the upper ones and +1 on the lower ones
                sign = lam[m0:] * _push_signs(nu, nl, nbu, bl.size)
                tol = self.settings.eps_abs * max(1.0, float(_max(np.abs(lam))))
                if _max(sign) > tol:
                    # the active set without the constraints of the wrong sign: one
                    # primal active-set step, tried next (PIQP's duals often flag a
                    # constraint held weakly at its bound as active)
                    keep = sign <= tol
                    ends = (0, nu, nu + nl, nu + nl + nbu, m - m0)
                    parts: _ActiveSet = (
                        ru[keep[ends[0] : ends[1]]],
                        rl[keep[ends[1] : ends[2]]],
                        bu[keep[ends[2] : ends[3]]],
                        bl[keep[ends[3] : ends[4]]],
                    )
                    self._refined = parts if any(p.size for p in parts) else _EMPTY
                    return None
        else:
            x, _ = _trtrs(L, W[:, 0], lower=1, trans=1)
            x = -x
        # every inequality and bound as "≤ 0" in one vector: one reduction decides
        gx = G @ x
        m_in = gx.size
        slack = np.empty(2 * (m_in + n))
        np.subtract(gx, h_u, out=slack[:m_in])
        np.subtract(h_l, gx, out=slack[m_in : 2 * m_in])
        np.subtract(x, qp.x_u, out=slack[2 * m_in : 2 * m_in + n])
        np.subtract(qp.x_l, x, out=slack[2 * m_in + n :])
        if slack.size and not _max(slack) <= self.settings.eps_abs:
            # the violated constraints join the set tried next (a primal active-set step)
            violated = np.flatnonzero(slack > self.settings.eps_abs)
            m_in = gx.size
            starts = (0, m_in, 2 * m_in, 2 * m_in + n, 2 * m_in + 2 * n)
            grown = []
            for i, held in enumerate(active):
                add = violated[(violated >= starts[i]) & (violated < starts[i + 1])] - starts[i]
                grown.append(np.union1d(held, add).astype(np.intp) if add.size else held)
            if violated.size:  # not when the slacks are NaN
                self._refined = (grown[0], grown[1], grown[2], grown[3])
            return None
        return np.asarray(x, dtype=np.float64)

    def _unit_columns(
        self, active: _ActiveSet, start: int
    ) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """Where the held bounds of ``active`` put their 1 in ``[Ãᵀ c]``: the rows of
        their variables and the columns from ``start`` on; kept for the last active
        set asked about (the screening tries the same set step after step)."""
        cached = self._units
        if cached is not None and cached[0] is active and cached[1] == start:
            return cached[2], cached[3]
        rows = np.concatenate((active[2], active[3]))
        cols = np.arange(start, start + rows.size)
        self._units = (active, start, rows, cols)
        return rows, cols

    def _active_from_piqp(self, n_in: int, n: int) -> _ActiveSet:
        """The constraints PIQP's solution holds with a positive multiplier."""
        res = self._solver.result  # type: ignore[union-attr]
        duals = [np.asarray(d) for d in (res.z_u, res.z_l, res.z_bu, res.z_bl)]
        top = max(1.0, max((float(d.max()) for d in duals if d.size), default=0.0))
        tol = 1e-7 * top
        sets = [np.flatnonzero(d > tol) for d in duals]
        if sets[0].size and sets[0].max() >= n_in or sets[2].size and sets[2].max() >= n:
            return _EMPTY
        return (sets[0], sets[1], sets[2], sets[3])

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
