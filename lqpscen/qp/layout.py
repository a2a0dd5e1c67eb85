"""The QP's layout, built from the constraint terms' declarations, and every
step's constraint rows filled into it.

Variables ``x = (v̇ ∈ R^nv, f)``: the force blocks of the terms that declare
forces, in term order. Rows, in one buffer ``K`` ((m_eq + na + m_in) × n),
each section in term order::

    K = [ equality rows      A x = b          (eq. 1 base rows, eqs. 5, 8, …) ]
        [ torque map T       τ = T x + t₀     (eq. 1 actuated rows)           ]
        [ inequality rows    lo ≤ G_t x ≤ hi  (eq. 6, …)                      ]

``A = K[:m_eq]`` and ``T`` are views of it. The bounds on τ that terms declare
(eq. 2) become the rows ``τ_lo − t₀ ≤ T_r x ≤ τ_hi − t₀`` of the bounded joints
r, placed before the terms' inequality rows: when every joint is bounded,
``G = K[m_eq:]`` is a view as well. Variable bounds start at ±inf and each
term tightens them.

A layout is built when the structure changes (a contact made or broken); its
buffers persist, and at every step the terms write into their views of them
(:class:`~lqpscen.constraints.base.TermRows`), which are then copied once
each into the step's QP (the QPs of earlier steps stay valid). So a step makes
a few large numpy calls whatever the number of rows, and no per-row Python.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from lqpscen.constraints.base import (
    NOTHING,
    ConstraintTerm,
    Declaration,
    Index,
    Step,
    TermRows,
    Workspace,
)
from lqpscen.constraints.dynamics import TorqueMap
from lqpscen.errors import CompileError

FloatArray = NDArray[np.float64]


class Constraints(NamedTuple):
    """One step's constraint rows over ``x`` (n,) whose first ``nv`` entries are
    v̇: ``A x = b``, ``h_l ≤ G x ≤ h_u``, ``x_l ≤ x ≤ x_u``; ``blocks`` name →
    columns of x; ``torque`` τ = T x + t₀ (N·m); ``force_map`` Φ (nv × nf),
    ``Σ Jᵀ f = Φ x[nv:]``. ``torque.t0`` and ``force_map`` are the layout's
    buffers: valid until the next step."""

    n: int
    nv: int
    blocks: dict[str, slice]
    A: FloatArray
    b: FloatArray
    G: FloatArray
    h_l: FloatArray
    h_u: FloatArray
    x_l: FloatArray
    x_u: FloatArray
    torque: TorqueMap
    force_map: FloatArray


class Layout:
    """Variables, rows and persistent buffers for one tuple of declarations
    (``key``, one per term, in term order); see the module docstring.

    ``nv`` velocity variables; ``actuated`` / ``unactuated`` the rows of v with /
    without a torque (na = the number of actuated rows)."""

    def __init__(
        self,
        terms: Sequence[ConstraintTerm[Any]],
        declarations: tuple[Declaration, ...],
        nv: int,
        actuated: Index,
        unactuated: Index,
        na: int,
    ) -> None:
        if len(terms) != len(declarations):
            raise CompileError(f"{len(declarations)} declarations for {len(terms)} terms")
        writers = [t.name for t, d in zip(terms, declarations, strict=True) if d.torque_map]
        if len(writers) != 1:
            raise CompileError(
                "exactly one constraint term must write the torque map τ = T x + t₀ (eq. 1), "
                f"got {len(writers)}: {', '.join(writers) or 'none'}"
            )
        self.key = declarations
        self.nv, self.na = nv, na
        blocks: dict[str, slice] = {"vdot": slice(0, nv)}
        spans: list[tuple[slice, slice, slice]] = []
        col, m_eq, m_in = nv, 0, 0
        for term, d in zip(terms, declarations, strict=True):
            cols = slice(col, col + d.forces)
            if d.forces:
                if not d.block or d.block in blocks:
                    raise CompileError(
                        f"constraint term '{term.name}': its force block needs a name not used "
                        f"by another term, got {d.block!r}"
                    )
                blocks[d.block] = cols
            spans.append(
                (slice(m_eq, m_eq + d.equalities), slice(m_in, m_in + d.inequalities), cols)
            )
            col, m_eq, m_in = col + d.forces, m_eq + d.equalities, m_in + d.inequalities
        n = col
        self.n, self.m_eq, self.m_in = n, m_eq, m_in
        self.blocks = blocks
        self._K = np.zeros((m_eq + na + m_in, n))
        self._b = np.zeros(m_eq)
        Phi = np.zeros((nv, n - nv))
        tau_lo, tau_hi = np.full(na, -np.inf), np.full(na, np.inf)
        in_lo, in_hi = np.full(m_in, -np.inf), np.full(m_in, np.inf)
        self._tr = slice(m_eq, m_eq + na)
        self.workspace = Workspace(
            n,
            nv,
            blocks,
            actuated,
            unactuated,
            Phi,
            self._K[self._tr],
            np.zeros(na),
            tau_lo,
            tau_hi,
        )
        G_terms = self._K[m_eq + na :]

        def views(lo: FloatArray, hi: FloatArray) -> list[TermRows]:
            return [
                TermRows(
                    self._K[eq],
                    self._b[eq],
                    G_terms[ineq],
                    lo[ineq],
                    hi[ineq],
                    Phi[:, cols.start - nv : cols.stop - nv],
                    cols,
                )  # fmt: skip
                for eq, ineq, cols in spans
            ]

        # the constant parts first (cones, bounds on τ), then the sides of the
        # inequality rows, which start with the bounded torque rows
        for term, d, rows in zip(terms, declarations, views(in_lo, in_hi), strict=True):
            if d != NOTHING:
                term.constants(self.workspace, rows)
        if any(d.torque_bounds for d in declarations):
            bounded = np.flatnonzero(np.isfinite(tau_lo) | np.isfinite(tau_hi))
        else:
            bounded = np.zeros(0, dtype=np.intp)
        self._bounded = bounded
        self._all_bounded = bool(na and bounded.size == na)
        self._h_l = np.concatenate((tau_lo[bounded], in_lo))
        self._h_u = np.concatenate((tau_hi[bounded], in_hi))
        nb = bounded.size
        self.rows = tuple(views(self._h_l[nb:], self._h_u[nb:]))
        self._x_template = np.empty((2, n))
        self._x_template[0], self._x_template[1] = -np.inf, np.inf
        # the terms to fill each step: those that contribute and have rows that vary
        # (they override fill), the readers of Φ last
        active = [
            i
            for i, (t, d) in enumerate(zip(terms, declarations, strict=True))
            if d != NOTHING and type(t).fill is not ConstraintTerm.fill
        ]
        order = [i for i in active if not terms[i].needs_force_map]
        order += [i for i in active if terms[i].needs_force_map]
        self._fills = tuple((terms[i].fill, self.rows[i], i) for i in order)
        #: each term's force columns in x, None for a term without force variables
        self.columns = tuple(
            r.columns if d.forces else None for r, d in zip(self.rows, declarations, strict=True)
        )
        #: indices of the terms with force variables, and their sizes
        self.force_terms = tuple(i for i, d in enumerate(declarations) if d.forces)
        self.force_sizes = np.array([declarations[i].forces for i in self.force_terms], np.intp)
        self._diagonal: tuple[tuple[float, ...], float, FloatArray] | None = None

    def fill(
        self,
        terms: Sequence[ConstraintTerm[Any]],
        inputs: Sequence[object],
        robot: Any,
        state: Any,
    ) -> Constraints:
        """This step's constraint rows: every contributing term writes its rows at
        ``state`` (the robot updated at it), then the buffers are copied out."""
        xb = self._x_template.copy()
        step = Step(robot, state, xb[0], xb[1], self.workspace)
        for fill, rows, i in self._fills:
            fill(step, rows, inputs[i])
        K = self._K.copy()
        b = self._b.copy()
        h_l = self._h_l.copy()
        h_u = self._h_u.copy()
        m_eq, na = self.m_eq, self.na
        T = K[self._tr]
        t0 = self.workspace.torque_offset
        if self._all_bounded:
            G = K[m_eq:]
            h_l[:na] -= t0
            h_u[:na] -= t0
        elif self._bounded.size == 0:
            G = K[m_eq + na :]
        else:
            r = self._bounded
            G = np.vstack((T[r], K[m_eq + na :]))
            t0r = t0[r]
            h_l[: r.size] -= t0r
            h_u[: r.size] -= t0r
        return Constraints(
            self.n, self.nv, self.blocks, K[:m_eq], b, G, h_l, h_u, xb[0], xb[1],
            TorqueMap(T, t0), self.workspace.force_map,
        )  # fmt: skip

    @property
    def bounded_torques(self) -> NDArray[np.intp]:
        """The joints (τ order) whose torque-bound rows open ``G``, in that order."""
        return self._bounded

    def force_diagonal(self, weights: tuple[float, ...], alpha: float) -> FloatArray:
        """``2 αf w_i`` for every force variable (the Hessian's diagonal of
        ``αf Σ w_i ‖f_i‖²``), ``weights`` one per force term; cached while they are
        unchanged (they move only during transitions such as a lift-off)."""
        cached = self._diagonal
        if cached is not None and cached[0] == weights and cached[1] == alpha:
            return cached[2]
        diagonal = (2.0 * alpha) * np.repeat(np.asarray(weights, dtype=float), self.force_sizes)
        self._diagonal = (weights, alpha, diagonal)
        return diagonal
