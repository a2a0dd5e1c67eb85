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

The controller calls it through :class:`KinematicRows`, which skips the rank test at
the steps where a perturbation bound proves its answer (full rank) unchanged.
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


#: the certificate's margin on top of the factor m that separates the 2-norm and the
#: 1-norm condition numbers (:class:`KinematicRows`)
CERTIFICATE_MARGIN = 10.0


class KinematicRows:
    """:func:`reduce_kinematic_rows` with its full-rank decision reused between steps
    while a perturbation bound proves it.

    When the rows ``K`` (m × nv) of a step are found of full rank, their extreme
    singular values ``σ₁ ≥ … ≥ σₘ`` are kept with ``K`` itself. At a later step with
    rows ``K′`` of the same shape, Weyl's inequality bounds those of ``K′`` by
    ``δ = ‖K′ − K‖_F`` (≥ ‖K′ − K‖₂): ``σₘ′ ≥ σₘ − δ`` and ``σ₁′ ≤ σ₁ + δ``. If
    ``(σₘ − δ)² > c m rtol (σ₁ + δ)²`` (c = :data:`CERTIFICATE_MARGIN`), then the
    2-norm reciprocal condition number of ``K′K′ᵀ`` exceeds ``c m rtol``, hence its
    1-norm one exceeds ``c rtol`` (``κ₁ ≤ m κ₂`` for m × m matrices), and so does
    LAPACK's estimate of it (which bounds ``‖H⁻¹‖₁`` from below): the function's own
    test would find ``K′`` of full rank too, and the step keeps its rows — without
    the Gram matrix, its Cholesky factorisation and the condition estimate (one
    difference and one dot product instead). When the bound does not hold, the
    function decides as before and a full-rank answer becomes the new reference.

    One instance per controller; :meth:`reset` when the layout (the set of rows)
    changes."""

    def __init__(self, rtol: float = RANK_RTOL) -> None:
        self.rtol = rtol
        self._ref: tuple[FloatArray, float, float] | None = None
        self.certified = 0  # steps decided by the bound (tests and benchmarks read it)

    def reset(self) -> None:
        self._ref = None

    def __call__(
        self, A: FloatArray, b: FloatArray, nv: int
    ) -> tuple[FloatArray, FloatArray] | None:
        """What :func:`reduce_kinematic_rows` returns for ``A x = b`` (see the class
        docstring for when its decision is reused)."""
        ref = self._ref
        if ref is not None and A.shape[0]:
            kin = np.logical_not(np.logical_or.reduce(A[:, nv:], axis=1))
            rows = kin.nonzero()[0]
            K_ref, s_min, s_max = ref
            if rows.size == K_ref.shape[0]:
                D = A[rows, :nv]
                D -= K_ref
                flat = D.reshape(-1)
                delta = float(np.dot(flat, flat)) ** 0.5
                lo, hi = s_min - delta, s_max + delta
                if lo > 0.0 and lo * lo > CERTIFICATE_MARGIN * rows.size * self.rtol * hi * hi:
                    self.certified += 1
                    return None
        reduced = reduce_kinematic_rows(A, b, nv, self.rtol)
        self._ref = None if reduced is not None else _reference(A, nv)
        return reduced


def _reference(A: FloatArray, nv: int) -> tuple[FloatArray, float, float] | None:
    """The kinematic rows of ``A`` (of full rank) with their extreme singular values,
    or None when there are fewer than two (nothing to decide)."""
    if A.shape[0] == 0:
        return None
    kin = np.logical_not(np.logical_or.reduce(A[:, nv:], axis=1))
    rows = kin.nonzero()[0]
    if rows.size < 2:
        return None
    K = A[rows, :nv]
    lam, _, info = lapack.dsyevd(K @ K.T, compute_v=0, lower=1)
    if info != 0 or not lam[0] > 0.0:
        return None
    return K, float(np.sqrt(lam[0])), float(np.sqrt(lam[-1]))
