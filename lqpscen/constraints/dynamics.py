"""Equation of motion (paper eq. 1), with the torques eliminated.

The model's dynamics, linearised at the current state (q, v)::

    M(q) v̇ + h(q, v) = Sᵀ τ + Φ f                                   (eq. 1)

``M`` (nv×nv) inertia, ``h = C v + g`` nonlinear effects (N, N·m), ``S``
(na×nv) selects the actuated rows, ``f`` stacks every force variable of the QP
(contact point forces in N, loop-closure wrenches in N / N·m) and ``Φ``
(nv×nf) maps them to generalised forces (``Φ = Σ Jᵢᵀ`` blockwise).

Because ``S Sᵀ = I`` and the base rows of ``Sᵀ`` are zero, eq. 1 splits into

* the ``n_base`` unactuated rows, ``M_b v̇ − Φ_b f = −h_b`` — the only equality
  the dynamics contribute to the QP (none for a fixed base);
* the ``na`` actuated rows, which *define* the torque:
  ``τ = S (M v̇ + h − Φ f) = T x + t₀`` with ``x = (v̇, f)``,
  ``T = [S M, −S Φ]``, ``t₀ = S h``.

So τ is not a QP variable: every expression in τ (torque bounds, the
regularisation ατ‖τ‖²) is written through ``T x + t₀``, and τ is recovered
from the solution by the same formula. The split is exact: a solution of the
reduced QP with its τ satisfies all nv rows of eq. 1 (tests check the residual).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


class TorqueMap(NamedTuple):
    """``τ = T x + t0``: ``T`` (na×n) over ``x = (v̇, f)``, ``t0`` (na,) in N·m."""

    T: FloatArray
    t0: FloatArray


class EquationOfMotion:
    """Eq. 1 with τ eliminated (see the module docstring).

    ``n_base`` is 6 for a free-flyer base (its rows come first in v), 0 for a
    fixed base; the actuated rows are the last ``nv − n_base``. ``actuated``
    (the velocity row of each torque, in τ order, i.e. S's column per row)
    overrides that layout, e.g. when a held object's free-flyer joins the model
    and adds unactuated rows after the robot's joints.
    """

    def __init__(
        self, nv: int, n_base: int = 0, *, actuated: NDArray[np.intp] | None = None
    ) -> None:
        self.nv = nv
        if actuated is None:
            actuated = np.arange(n_base, nv)
        self.actuated = np.asarray(actuated, dtype=np.intp)
        self.unactuated = np.setdiff1d(np.arange(nv), self.actuated)
        self.n_base = int(self.unactuated.size)

    def torque_map(self, M: FloatArray, h: FloatArray, Phi: FloatArray) -> TorqueMap:
        """``T = [S M, −S Φ]`` and ``t0 = S h``."""
        a = self.actuated
        return TorqueMap(np.hstack((M[a], -Phi[a])), h[a].copy())

    def base_rows(
        self, M: FloatArray, h: FloatArray, Phi: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """The unactuated rows as ``A x = b``: ``A = [M_b, −Φ_b]``, ``b = −h_b``."""
        u = self.unactuated
        return np.hstack((M[u], -Phi[u])), -h[u]

    @staticmethod
    def residual(
        M: FloatArray,
        h: FloatArray,
        S: FloatArray,
        vdot: FloatArray,
        tau: FloatArray,
        generalised_forces: FloatArray,
    ) -> FloatArray:
        """``M v̇ + h − Sᵀ τ − Σ Jᵀ f`` (nv,), for checking a solution against eq. 1."""
        return M @ vdot + h - S.T @ tau - generalised_forces
