"""The one interface every constraint kind implements: :class:`ConstraintTerm`.

Every QP of the controller (:mod:`lqpscen.qp`) is over ``x = (v̇ ∈ R^nv, f)``,
where ``f`` stacks the force variables of the terms that have some (contact
point forces, loop-closure wrenches; N, N·m, world axes). τ is eliminated
(eq. 1, :mod:`lqpscen.constraints.dynamics`): ``τ = T x + t₀``. A term
contributes any of

* equality rows ``A x = b`` (the base rows of eq. 1, eqs. 5 and 8);
* inequality rows ``lo ≤ G x ≤ hi`` (the friction pyramids of eq. 6);
* bounds on τ, ``τ_lo ≤ T x + t₀ ≤ τ_hi`` (eq. 2), which the layout turns into
  inequality rows of the torque map ``T`` itself;
* variable bounds ``x_l ≤ x ≤ x_u`` (eqs. 3–4 on v̇ⱼ), intersected over terms;
* force variables ``f_i`` with their columns ``Φᵢ`` of the force map of eq. 1
  (``Σ Jᵢᵀ fᵢ = Φ f``) and a weight ``w_i`` of the regularisation ``αf w_i ‖f_i‖²``.

Life cycle, for one term and the per-step input it is given (a
:class:`~lqpscen.constraints.contacts.ContactState`, a
:class:`~lqpscen.constraints.closure.ClosureState`, or None):

1. :meth:`~ConstraintTerm.declare` — what it contributes for this input (a
   :class:`Declaration`: row and force counts). The layout of the QP is built
   from the declarations of all terms and rebuilt only when one changes (a
   contact made or broken), so ``declare`` must be cheap and return equal
   declarations for equal structures.
2. :meth:`~ConstraintTerm.constants` — once per layout: the parts of its rows
   that do not change from step to step (a cone matrix, torque bounds).
3. :meth:`~ConstraintTerm.fill` — every step (unless the term does not
   override it: rows that are all constants): its rows at the current state,
   written into :class:`TermRows`, views of one preallocated per-layout buffer
   (so a step makes few, large numpy calls and no per-row Python work). The
   views are the same arrays at every step of a layout: a term writes, each
   step, every entry that varies; what :meth:`constants` wrote stays.
4. :meth:`~ConstraintTerm.read` — its forces back from the solution.

Model: TSID's ``ContactBase`` (its motion rows, force cone and force generator
in one object) and mink's ``Limit.compute_qp_inequalities``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any, ClassVar, Generic, Literal, NamedTuple, TypeVar

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
#: rows or columns of an array: a slice when contiguous, else an index array
Index = slice | NDArray[np.intp]
#: which per-step input a term takes (``Controller.solve(contacts=…, closures=…)``)
#: and which part of the solution its forces go to; "" for neither
Group = Literal["", "contact", "closure"]

S = TypeVar("S")


class Declaration(NamedTuple):
    """What one term contributes to the QP for the current structure.

    ``equalities`` rows of ``A x = b``; ``inequalities`` rows of
    ``lo ≤ G x ≤ hi``; ``forces`` force variables, named ``block`` in the QP's
    ``blocks`` (e.g. ``"f/l_foot"``); ``bounds`` whether it tightens the
    variable bounds at every step; ``torque_bounds`` whether it bounds τ
    (in :meth:`ConstraintTerm.constants`); ``torque_map`` whether it writes
    ``τ = T x + t₀`` (the equation of motion: exactly one term)."""

    equalities: int = 0
    inequalities: int = 0
    forces: int = 0
    block: str = ""
    bounds: bool = False
    torque_bounds: bool = False
    torque_map: bool = False


#: a term that contributes nothing (e.g. an inactive contact)
NOTHING = Declaration()


class Workspace(NamedTuple):
    """The parts of one layout that every term may read (and the terms that
    declared them, write): per-layout arrays, the same at every step.

    ``n`` variables, ``nv`` of them v̇; ``blocks`` name → columns of x
    (``"vdot"`` and every force block); ``actuated`` / ``unactuated`` the rows
    of v with / without a torque (τ order); ``force_map`` Φ (nv × nf), the
    columns of every force variable, ``Σ Jᵀ f = Φ f`` (written by the terms
    with forces, then read by those with ``needs_force_map``);
    ``torque_map`` T (na × n) and ``torque_offset`` t₀ (na,) of
    ``τ = T x + t₀`` (N·m); ``torque_lower`` / ``torque_upper`` (na,) the bounds
    on τ (N·m, ∓inf where unbounded; tightened in ``constants``)."""

    n: int
    nv: int
    blocks: Mapping[str, slice]
    actuated: Index
    unactuated: Index
    force_map: FloatArray
    torque_map: FloatArray
    torque_offset: FloatArray
    torque_lower: FloatArray
    torque_upper: FloatArray


class TermRows(NamedTuple):
    """Where one term writes, for one layout (views of the layout's buffers).

    ``A`` (m_eq × n) and ``b`` (m_eq,): its equality rows ``A x = b``; ``G``
    (m_in × n), ``lower`` and ``upper`` (m_in,): its inequality rows
    ``lower ≤ G x ≤ upper`` (initially ``−inf ≤ 0 x ≤ +inf``: a term sets both
    sides, and never leaves both infinite); ``force_map`` (nv × nf_i) its own
    columns of Φ; ``columns`` its force variables in x (an empty slice if none).
    Unwritten entries of A and G are zero."""

    A: FloatArray
    b: FloatArray
    G: FloatArray
    lower: FloatArray
    upper: FloatArray
    force_map: FloatArray
    columns: slice


class Step(NamedTuple):
    """One control step as a term sees it: the ``robot`` (updated at ``state``),
    the ``state``, this step's variable bounds ``lower`` / ``upper`` (n,) — to
    be tightened in place, never loosened — and the layout's ``workspace``."""

    robot: Any
    state: Any
    lower: FloatArray
    upper: FloatArray
    workspace: Workspace


class Reading(NamedTuple):
    """A term's forces in one solution: ``forces`` (its own shape: (k, 3) N for a
    contact of k points, (3,) or (6,) for a closure), zeros when it had no force
    variables; ``points`` (k, 3) world positions (m) where they act, or None."""

    forces: FloatArray
    points: FloatArray | None = None


class ConstraintTerm(ABC, Generic[S]):
    """One constraint kind of the LQP; see the module docstring for the maths and
    the life cycle. ``S`` is the type of its per-step input (None for a term
    without one).

    ``name`` must be unique among a controller's terms. ``group`` routes the
    per-step input (``contacts[name]`` / ``closures[name]`` of
    ``Controller.solve``) and the forces (``Solution.contact_forces`` /
    ``closure_forces``; a term of group "" with forces goes to
    ``Solution.forces``). ``needs_force_map``: the term reads the whole force
    map Φ in :meth:`fill`, so it is filled after every term without it."""

    group: ClassVar[Group] = ""
    needs_force_map: ClassVar[bool] = False

    def __init__(self, name: str) -> None:
        self.name = name

    @abstractmethod
    def declare(self, state: S | None) -> Declaration:
        """What the term contributes with this input (None: its initial state): a
        function of the input alone (a term without one is declared once)."""

    def constants(self, workspace: Workspace, rows: TermRows) -> None:
        """Write the parts of the rows that are the same at every step of this
        layout (called once, when the layout is built). Default: none."""
        return None

    def fill(self, step: Step, rows: TermRows, state: S | None) -> None:
        """Write this step's rows (see :class:`TermRows` and :class:`Step`). Called
        only for terms that declared something and override it; the default, for
        terms whose rows are all constant, writes nothing."""
        return None

    def force_weight(self, state: S | None) -> float:
        """``w_i`` of the regularisation ``αf w_i ‖f_i‖²`` of its force variables."""
        return 1.0

    def read(self, forces: FloatArray | None, state: S | None) -> Reading:
        """Its forces from the solution: ``forces`` is its block of x (a view:
        copy what is kept), or None when it had no force variables."""
        return Reading(np.zeros(0) if forces is None else forces.copy())


def tighten(
    lower: FloatArray, upper: FloatArray, index: Index, lo: FloatArray, hi: FloatArray
) -> None:
    """``lower[index] ← max(lower[index], lo)`` and ``upper[index] ← min(upper[index], hi)``:
    intersect variable bounds in place (for :meth:`ConstraintTerm.fill`)."""
    if isinstance(index, slice):
        view_lo, view_hi = lower[index], upper[index]
        np.maximum(view_lo, lo, out=view_lo)
        np.minimum(view_hi, hi, out=view_hi)
    else:
        lower[index] = np.maximum(lower[index], lo)
        upper[index] = np.minimum(upper[index], hi)


__all__ = [
    "NOTHING",
    "ConstraintTerm",
    "Declaration",
    "FloatArray",
    "Group",
    "Index",
    "Reading",
    "Step",
    "TermRows",
    "Workspace",
    "tighten",
]
