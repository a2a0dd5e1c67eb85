"""Torque bounds (paper eq. 2) through the eliminated torque.

``−τ_max ≤ τ ≤ τ_max`` (N·m) with ``τ = T x + t₀`` (see
:mod:`lqpscen.constraints.dynamics`) becomes the inequality rows

    −τ_max − t₀ ≤ T x ≤ τ_max − t₀.

Joints whose bound is infinite contribute no row (PIQP must not see rows with
both bounds infinite).

As a constraint term (:class:`TorqueLimitTerm`) eq. 2 declares bounds on τ; the
layout (:mod:`lqpscen.qp.layout`) places the rows ``T x`` of the bounded joints
first among the inequality rows, with ``τ_lo − t₀`` and ``τ_hi − t₀`` as their
sides, so for a robot whose every joint is bounded G begins with T itself.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from lqpscen.constraints.base import ConstraintTerm, Declaration, TermRows, Workspace
from lqpscen.constraints.dynamics import TorqueMap

FloatArray = NDArray[np.float64]


class InequalityRows(NamedTuple):
    """``lo ≤ G x ≤ hi``."""

    G: FloatArray
    lo: FloatArray
    hi: FloatArray


class TorqueBounds:
    """Eq. 2 on the actuated joints; ``tau_max`` (na,) N·m, symmetric bounds."""

    def __init__(self, tau_max: FloatArray) -> None:
        self.tau_max = np.asarray(tau_max, dtype=float)
        #: the joints whose bound is finite (the rows :meth:`rows` gives), in τ order
        self.finite_rows = np.flatnonzero(np.isfinite(self.tau_max))
        #: whether every joint is bounded (then the rows are T itself)
        self.all_finite = bool(self.finite_rows.size == self.tau_max.size)

    def rows(self, torque: TorqueMap) -> InequalityRows:
        T, t0 = torque
        if self.all_finite:
            return InequalityRows(T, -self.tau_max - t0, self.tau_max - t0)
        r = self.finite_rows
        return InequalityRows(T[r], -self.tau_max[r] - t0[r], self.tau_max[r] - t0[r])

    def violation(self, tau: FloatArray) -> float:
        """Largest |τ| − τ_max (≤ 0 when satisfied), N·m."""
        return float(np.max(np.abs(tau) - self.tau_max, initial=-np.inf))


class TorqueLimitTerm(ConstraintTerm[None]):
    """Eq. 2 as a constraint term: ``−τ_max ≤ τ ≤ τ_max`` (N·m) declared as
    bounds on τ, constant for every layout (nothing to fill per step)."""

    def __init__(self, bounds: TorqueBounds, name: str = "torque limits (eq. 2)") -> None:
        super().__init__(name)
        self.bounds = bounds
        self._declaration = Declaration(torque_bounds=True)

    def declare(self, state: None = None) -> Declaration:
        return self._declaration

    def constants(self, workspace: Workspace, rows: TermRows) -> None:
        tau_max = self.bounds.tau_max
        np.maximum(workspace.torque_lower, -tau_max, out=workspace.torque_lower)
        np.minimum(workspace.torque_upper, tau_max, out=workspace.torque_upper)
