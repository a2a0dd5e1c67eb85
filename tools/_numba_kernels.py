"""numba kernels for ``tools/bench_numba.py`` (see its docstring), and
:func:`apply` / :func:`restore`, which put them in place of lqpscen's Python code
for a measurement.

``screen``: the active-set screening's KKT solve for one held active set
(``lqpscen.solve.piqp_solver.Solver._screen``), the same arithmetic calling the
same LAPACK routines — SciPy's ``cython_lapack``, registered as LLVM symbols so
that numba can cache the kernel (a ctypes pointer in a kernel makes it
uncacheable: "dynamic globals"). ``assemble``: one weighted level's ``P``, ``c``
and constant (``lqpscen.qp.assembly.regularisation`` and ``level_qp``).

Importing this module imports numba (not a dependency of lqpscen);
``LQPSCEN_BENCH_NUMBA_CACHE=1`` turns numba's on-disk cache on.
"""

from __future__ import annotations

import os
from typing import Any

import llvmlite.binding as ll
import numba
import numpy as np
from numba import types
from numba.extending import get_cython_function_address

_CACHE = os.environ.get("LQPSCEN_BENCH_NUMBA_CACHE") == "1"

for _name in ("dpotrf", "dtrtrs", "dposv", "dpotrs"):
    ll.add_symbol(
        f"lqpscen_bench_{_name}",
        get_cython_function_address("scipy.linalg.cython_lapack", _name),
    )
_vp = types.voidptr
potrf = types.ExternalFunction("lqpscen_bench_dpotrf", types.void(*(_vp,) * 5))
trtrs = types.ExternalFunction("lqpscen_bench_dtrtrs", types.void(*(_vp,) * 10))
posv = types.ExternalFunction("lqpscen_bench_dposv", types.void(*(_vp,) * 8))
potrs = types.ExternalFunction("lqpscen_bench_dpotrs", types.void(*(_vp,) * 8))


@numba.njit(cache=_CACHE)
def screen(P, A, b, c, G, h_l, h_u, x_l, x_u, ru, rl, bu, bl, eps):  # noqa: C901, PLR0912, PLR0915
    """Codes: 0 optimal (x, λ), 1 P not definite, 2 a factorisation or the
    equalities failed, 3 a held multiplier of the wrong sign, 4 a slack violated."""
    n, m0 = P.shape[0], A.shape[0]
    nu, nl, nbu, nbl = ru.size, rl.size, bu.size, bl.size
    m = m0 + nu + nl + nbu + nbl
    chars = np.array([76, 78, 84], dtype=np.uint8)  # 'L', 'N', 'T'
    L_, N_, T_ = chars[0:1], chars[1:2], chars[2:3]
    ints = np.array([n, 0, 1, 0], dtype=np.int32)  # n, nrhs, 1, m
    info = np.zeros(1, dtype=np.int32)
    x = np.zeros(n)
    lam = np.zeros(m)
    L = P.copy()  # C order: as Fortran it is Pᵀ = P; its 'L' factor is ours
    potrf(L_.ctypes, ints[0:1].ctypes, L.ctypes, ints[0:1].ctypes, info.ctypes)
    if info[0] != 0:
        return 1, x, lam
    # [Ãᵀ c] as Fortran n × (m + 1) = C (m + 1) × n
    Bt = np.zeros((m + 1, n))
    bt = np.empty(m)
    Bt[:m0] = A
    bt[:m0] = b
    k = m0
    for i in range(nu):
        Bt[k] = G[ru[i]]
        bt[k] = h_u[ru[i]]
        k += 1
    for i in range(nl):
        Bt[k] = G[rl[i]]
        bt[k] = h_l[rl[i]]
        k += 1
    for i in range(nbu):
        Bt[k, bu[i]] = 1.0
        bt[k] = x_u[bu[i]]
        k += 1
    for i in range(nbl):
        Bt[k, bl[i]] = 1.0
        bt[k] = x_l[bl[i]]
        k += 1
    Bt[m] = c
    At = Bt[:m].copy()  # Ã, C order
    ints[1] = m + 1
    trtrs(
        L_.ctypes, N_.ctypes, N_.ctypes, ints[0:1].ctypes, ints[1:2].ctypes,
        L.ctypes, ints[0:1].ctypes, Bt.ctypes, ints[0:1].ctypes, info.ctypes,
    )  # fmt: skip
    if info[0] != 0:
        return 2, x, lam
    wc = Bt[m].copy()
    if m:
        Wa = Bt[:m]  # Wₐᵀ, C order m × n
        S = Wa @ Wa.T
        d = 1.0 / np.sqrt(np.diag(S) + 1e-300)
        for i in range(m):
            for j in range(m):
                S[i, j] *= d[i] * d[j]
        rhs = d * (-bt - Wa @ wc)
        ints[3] = m
        posv(
            L_.ctypes, ints[3:4].ctypes, ints[2:3].ctypes, S.ctypes, ints[3:4].ctypes,
            rhs.ctypes, ints[3:4].ctypes, info.ctypes,
        )  # fmt: skip
        if info[0] != 0:
            return 2, x, lam
        lam = d * rhs
        v = wc + Wa.T @ lam
        trtrs(
            L_.ctypes, T_.ctypes, N_.ctypes, ints[0:1].ctypes, ints[2:3].ctypes,
            L.ctypes, ints[0:1].ctypes, v.ctypes, ints[0:1].ctypes, info.ctypes,
        )  # fmt: skip
        x = -v
        scale = 1e-9 * (1.0 + np.max(np.abs(bt)))
        ok = False
        for _ in range(2):
            r2 = At @ x - bt
            if np.max(np.abs(r2)) <= scale:
                ok = True
                break
            u1 = P @ x + At.T @ lam + c
            trtrs(
                L_.ctypes, N_.ctypes, N_.ctypes, ints[0:1].ctypes, ints[2:3].ctypes,
                L.ctypes, ints[0:1].ctypes, u1.ctypes, ints[0:1].ctypes, info.ctypes,
            )  # fmt: skip
            dl = d * (r2 - Wa @ u1)
            potrs(
                L_.ctypes, ints[3:4].ctypes, ints[2:3].ctypes, S.ctypes, ints[3:4].ctypes,
                dl.ctypes, ints[3:4].ctypes, info.ctypes,
            )  # fmt: skip
            dlam = d * dl
            dx = u1 + Wa.T @ dlam
            trtrs(
                L_.ctypes, T_.ctypes, N_.ctypes, ints[0:1].ctypes, ints[2:3].ctypes,
                L.ctypes, ints[0:1].ctypes, dx.ctypes, ints[0:1].ctypes, info.ctypes,
            )  # fmt: skip
            x = x - dx
            lam = lam + dlam
        if not ok and not np.max(np.abs(At @ x - bt)) <= scale:
            return 2, x, lam
        if m > m0:
            top = 1.0
            for i in range(m):
                top = max(top, abs(lam[i]))
            tol = eps * top
            for i in range(m - m0):
                sgn = -1.0 if (i < nu or nu + nl <= i < nu + nl + nbu) else 1.0
                if lam[m0 + i] * sgn > tol:
                    return 3, x, lam
    else:
        trtrs(
            L_.ctypes, T_.ctypes, N_.ctypes, ints[0:1].ctypes, ints[2:3].ctypes,
            L.ctypes, ints[0:1].ctypes, wc.ctypes, ints[0:1].ctypes, info.ctypes,
        )  # fmt: skip
        x = -wc
    gx = G @ x
    # every slack ≤ eps, written so that a NaN (in x or a bound) fails it as well
    for i in range(gx.size):
        if not (gx[i] - h_u[i] <= eps and h_l[i] - gx[i] <= eps):
            return 4, x, lam
    for i in range(n):
        if not (x[i] - x_u[i] <= eps and x_l[i] - x[i] <= eps):
            return 4, x, lam
    return 0, x, lam


@numba.njit(cache=_CACHE)
def assemble(T, t0, fdiag, a_tau, a_v, J, d, w, nv):
    """P, c and the constant of one level (``lqpscen.qp.assembly``'s regularisation
    and level_qp): ``2ατ TᵀT + 2αv I + diag(fdiag) + 2 JᵀWJ``, ``2ατ Tᵀt₀ + 2 JᵀWd``."""
    n = T.shape[1]
    P = T.T @ T
    P *= 2.0 * a_tau
    for i in range(nv):
        P[i, i] += 2.0 * a_v
    for i in range(n - nv):
        P[nv + i, nv + i] += fdiag[i]
    c = T.T @ t0
    c *= 2.0 * a_tau
    k = J.shape[1]
    Jw = J * (2.0 * w).reshape(-1, 1)
    P[:k, :k] += J.T @ Jw
    c[:k] += Jw.T @ d
    return P, c, a_tau * (t0 @ t0) + d @ (w * d)


_ORIGINAL: dict[str, Any] = {}


def _screen(self: Any, qp: Any, G: Any, h_l: Any, h_u: Any, active: Any) -> Any:
    """``Solver._screen`` through :func:`screen`; the rare refinements in Python, as
    the original computes them."""
    from lqpscen.solve.piqp_solver import _EMPTY, _max, _push_signs

    ru, rl, bu, bl = active
    eps = self.settings.eps_abs
    code, x, lam = screen(qp.P, qp.A, qp.b, qp.c, G, h_l, h_u, qp.x_l, qp.x_u, ru, rl, bu, bl, eps)
    if code == 0:
        return x
    if code in (1, 2):
        return None
    n, m0 = qp.n, qp.n_eq
    nu, nl, nbu = ru.size, rl.size, bu.size
    m = m0 + nu + nl + nbu + bl.size
    if code == 3:
        sign = lam[m0:] * _push_signs(nu, nl, nbu, bl.size)
        keep = sign <= eps * max(1.0, float(_max(np.abs(lam))))
        ends = (0, nu, nu + nl, nu + nl + nbu, m - m0)
        parts = tuple(p[keep[ends[i] : ends[i + 1]]] for i, p in enumerate(active))
        self._refined = parts if any(p.size for p in parts) else _EMPTY
        return None
    gx = G @ x
    m_in = gx.size
    slack = np.concatenate((gx - h_u, h_l - gx, x - qp.x_u, qp.x_l - x))
    violated = np.flatnonzero(slack > eps)
    starts = (0, m_in, 2 * m_in, 2 * m_in + n, 2 * m_in + 2 * n)
    grown = []
    for i, held in enumerate(active):
        add = violated[(violated >= starts[i]) & (violated < starts[i + 1])] - starts[i]
        grown.append(np.union1d(held, add).astype(np.intp) if add.size else held)
    if violated.size:
        self._refined = tuple(grown)
    return None


class _Deferred:
    """The regularisation's inputs; its ``P``, ``c``, ``k`` computed by the original
    function only if a cascade level asks (the weighted QP uses :func:`assemble`)."""

    def __init__(self, *args: Any) -> None:
        self.args = args
        self._reg: Any = None

    def _get(self) -> Any:
        if self._reg is None:
            self._reg = _ORIGINAL["regularisation"](*self.args)
        return self._reg

    P = property(lambda self: self._get().P)
    c = property(lambda self: self._get().c)
    k = property(lambda self: self._get().k)


def _solve_weighted(cons: Any, reg: Any, levels: Any, names: Any, meta: Any, solver: Any) -> Any:
    """``solve_weighted`` with the level's P and c from :func:`assemble`."""
    from lqpscen.qp.assembly import LevelsResult, report, stack_tasks, task_meta
    from lqpscen.solve import QP

    flat = [term for level in levels for term in level]
    tasks = stack_tasks(flat, cons.nv, cons.blocks, cons.n)
    qp_meta = dict(meta)
    if names is not None:
        qp_meta["tasks"] = task_meta([n for level in names for n in level], flat)
    _, torque, acceleration, fd = reg.args
    T, t0 = cons.torque
    J, d, w = tasks
    P, c, k = assemble(T, t0, fd, torque, acceleration, np.ascontiguousarray(J), d, w, cons.nv)
    qp_meta.update(level="weighted", mode="weighted", cost_constant=float(k))
    qp = QP(P, c, cons.A, cons.b, cons.G, cons.h_l, cons.h_u, cons.x_l, cons.x_u,
            blocks=dict(cons.blocks), meta=qp_meta)  # fmt: skip
    res = solver("weighted").solve(qp)
    return LevelsResult(res.x, [report(qp, res, tasks, cons.nv)], [qp], res.solve_time)


def apply() -> None:
    """Put the kernels in place (controllers built afterwards use them)."""
    from lqpscen.qp import controller
    from lqpscen.solve.piqp_solver import Solver

    if _ORIGINAL:
        return
    _ORIGINAL.update(
        screen=Solver._screen,
        regularisation=controller.regularisation,
        solve_weighted=controller.solve_weighted,
    )
    Solver._screen = _screen  # type: ignore[method-assign]
    controller.regularisation = lambda *args: _Deferred(*args)  # type: ignore[assignment]
    controller.solve_weighted = _solve_weighted  # type: ignore[assignment]


def restore() -> None:
    """Undo :func:`apply`."""
    from lqpscen.qp import controller
    from lqpscen.solve.piqp_solver import Solver

    if not _ORIGINAL:
        return
    Solver._screen = _ORIGINAL.pop("screen")  # type: ignore[method-assign]
    controller.regularisation = _ORIGINAL.pop("regularisation")
    controller.solve_weighted = _ORIGINAL.pop("solve_weighted")
