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

:class:`DynamicsTerm` is eq. 1 as a constraint term
(:mod:`lqpscen.constraints.base`): the base rows as equalities, and the torque
map written into the layout for the torque bounds (eq. 2) and the
regularisation ατ‖τ‖² to use.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from lqpscen.constraints.base import ConstraintTerm, Declaration, Index, Step, TermRows
from lqpscen.errors import CompileError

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


def actuated_rows(S: FloatArray, na: int, nv: int) -> NDArray[np.intp]:
    """The velocity row of each torque (τ order) from the selection matrix ``S``
    (na × nv) of eq. 1, which must select distinct rows of v."""
    S = np.asarray(S)
    act = np.argmax(S, axis=1) if S.size else np.zeros(0, dtype=np.intp)
    if (
        S.shape != (na, nv)
        or not np.array_equal(S[np.arange(len(act)), act], np.ones(len(act)))
        or np.count_nonzero(S) != len(act)
        or len(set(act.tolist())) != len(act)
    ):
        raise CompileError("the robot's actuation matrix S must select distinct velocity rows")
    return np.asarray(act, dtype=np.intp)


def row_index(rows: NDArray[np.intp]) -> Index:
    """``rows`` as a slice when they are consecutive and increasing (views, and
    cheaper indexing), else as they are."""
    if rows.size and np.array_equal(rows, np.arange(rows[0], rows[0] + rows.size)):
        return slice(int(rows[0]), int(rows[0]) + rows.size)
    if rows.size == 0:
        return slice(0, 0)
    return rows


class DynamicsTerm(ConstraintTerm[None]):
    """Eq. 1 with τ eliminated, as a constraint term (see the module docstring).

    Equalities, the base rows ``[M_b, −Φ_b] x = −h_b`` (n_base rows, none for a
    fixed base); and the torque map ``T = [S M, −S Φ]``, ``t₀ = S h`` written
    into the layout's workspace. It reads the force map Φ of every force
    variable, so it is filled after the terms that write Φ."""

    needs_force_map = True

    def __init__(self, eom: EquationOfMotion, name: str = "dynamics (eq. 1)") -> None:
        super().__init__(name)
        self.eom = eom
        self.actuated = row_index(eom.actuated)
        self.unactuated = row_index(eom.unactuated)
        self._declaration = Declaration(equalities=eom.n_base, torque_map=True)

    def declare(self, state: None = None) -> Declaration:
        return self._declaration

    def fill(self, step: Step, rows: TermRows, state: None = None) -> None:
        ws = step.workspace
        M, h = step.robot.M, step.robot.h
        nv, Phi, T = ws.nv, ws.force_map, ws.torque_map
        act, unact = self.actuated, self.unactuated
        rows.A[:, :nv] = M[unact]
        T[:, :nv] = M[act]
        if Phi.shape[1]:
            np.negative(Phi[unact], out=rows.A[:, nv:])
            np.negative(Phi[act], out=T[:, nv:])
        np.negative(h[unact], out=rows.b)
        # copied: the robot overwrites h in place at every update
        ws.torque_offset[...] = h[act]
