"""Dependent kinematic equalities reduced to independent, consistent rows.

The kinematic equalities of a step — eq. 5's contact rows ``J_c v̇ = −J̇_c v`` and
eq. 8's closure rows — are rank-deficient when the contacts over-constrain the
robot: a robot seated with its thighs on a chair and its feet on the ground has,
per leg, a foot (6 rows) and a thigh point (3 rows) on the same chain, 18 rows
in all for the base and the legs, of rank 17 (the pelvis can still tilt about the
common hip axis). Their right-hand sides, computed from the measured state, are
then only approximately in the range of ``J``: the equalities have no solution
and the QP is primal infeasible, although the physical contacts are perfectly
compatible.

:func:`reduce_kinematic_rows` replaces such rows ``K v̇ = k`` by the same number of
independent directions as their rank, ``Vᵣᵀ v̇ = Σᵣ⁻¹ Uᵣᵀ k`` (the truncated SVD
``K = U Σ Vᵀ``): the affine set of the accelerations nearest to satisfying all
rows in the least-squares sense — the set itself when they are consistent. The
rows that carry forces (eq. 1's base rows) are left exactly as they are, so the
dynamics hold to the solver's precision. The reduced system has as many kinematic
rows as their rank (the QP then has fewer equalities than the layout's rows).

The SVD is taken from the eigendecomposition of ``K Kᵀ = U Σ² Uᵀ`` (m × m, m the
kinematic rows: 18 for the seated robot, against K's 18 × nv), ``Vᵣᵀ = Σᵣ⁻¹ Uᵣᵀ K``;
the directions kept (``σ > √rtol σ_max``, a gap of 10¹⁵ on the seated robot, whose
dependent direction has σ ≈ 1e-17) are orthonormal to ``ε σ_max² / σᵣ²``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import lapack

FloatArray = NDArray[np.float64]

#: The kinematic rows are dependent when the reciprocal condition number of ``K Kᵀ``
#: is below this; directions whose singular value is below its square root times the
#: largest are the dependent ones (the rows are Jacobians: dimensionless or metres).
RANK_RTOL = 1e-9


def reduce_kinematic_rows(
    A: FloatArray, b: FloatArray, nv: int, rtol: float = RANK_RTOL
) -> tuple[FloatArray, FloatArray] | None:
    """``(A', b')`` with the kinematic rows of ``A x = b`` (no entry in the force
    columns ``x[nv:]``) replaced by independent, consistent ones (see the module
    docstring), or None when they already are of full row rank (the usual case,
    decided by a Cholesky factorisation of ``K Kᵀ`` and LAPACK's estimate of its
    condition number)."""
    if A.shape[0] == 0:
        return None
    # (ufuncs and methods rather than their Python-level wrappers: a per-step path)
    kin = np.logical_not(np.logical_or.reduce(A[:, nv:], axis=1))
    rows = kin.nonzero()[0]
    m = rows.size
    if m < 2:
        return None
    K = A[rows, :nv]
    H = K @ K.T
    L, info = lapack.dpotrf(H, lower=1, clean=0)
    if info == 0:
        # a Cholesky pivot is no rank test (18 seated rows of rank 17 factor with pivots
        # ≥ 3e-5): LAPACK's estimate of the reciprocal condition number of K Kᵀ is
        norm1 = float(np.maximum.reduce(np.add.reduce(np.abs(H), axis=0)))
        rcond, _ = lapack.dpocon(L, norm1, uplo="L")
        if rcond > rtol:
            return None
    # the truncated SVD K = U Σ Vᵀ from the eigendecomposition K Kᵀ = U Σ² Uᵀ (one
    # small symmetric LAPACK call, half the cost of K's SVD): Vᵣᵀ = Σᵣ⁻¹ Uᵣᵀ K
    lam, U, info = lapack.dsyevd(H, lower=1)
    if info != 0:
        U, sv, Vt = np.linalg.svd(K, full_matrices=False)
        keep = sv > np.sqrt(rtol) * max(float(sv[0]), 1e-300)
        U, sv, Vt = U[:, keep], sv[keep], Vt[keep]
    else:
        # ascending eigenvalues; σ > √rtol σ_max ⇔ λ > rtol λ_max
        keep = lam > rtol * max(float(lam[-1]), 1e-300)
        U = U[:, keep]
        sv = np.sqrt(lam[keep])
        Vt = (U.T @ K) / sv[:, None]
    r = sv.size
    dyn = np.flatnonzero(~kin)
    A2 = np.zeros((dyn.size + r, A.shape[1]))
    A2[: dyn.size] = A[dyn]
    A2[dyn.size :, :nv] = Vt
    b2 = np.concatenate((b[dyn], (U.T @ b[rows]) / sv))
    return A2, b2
