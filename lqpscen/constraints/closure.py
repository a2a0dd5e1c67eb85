"""Kinematic loop closure between two points (paper eq. 8).

Point ``a`` at ``offset_a`` (m) in ``frame_a`` and point ``b`` at ``offset_b`` in
``frame_b`` are held together. With 3 DoF (a ball joint) their velocities are
equal, ``v_a = v_b``, and at the acceleration level::

    (J_a − J_b) v̇ + (J̇_a v − J̇_b v) = 0                  (eq. 8, 3 rows)

with the point Jacobians ``J = J_lin − [R offset]× J_ang`` and the points'
classical accelerations as drifts. With 6 DoF (a weld) the angular velocities
are equal too: 3 more rows ``(J_ang,a − J_ang,b) v̇ + (ω̇_a − ω̇_b)|_{v̇=0} = 0``.

The closure force ``f`` (N, and N·m for the 3 moment components of a weld,
world axes) acts on ``a`` and its opposite on ``b``, so it enters eq. 1 as
``J_aᵀ f − J_bᵀ f = J_relᵀ f`` — the transpose of the very rows above. Both
frames may belong to any kinematic chain of the model (e.g. a hand and a held
object's free-flyer), which keeps the constraint general.

:class:`ClosureTerm` is one closure as a constraint term
(:mod:`lqpscen.constraints.base`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from lqpscen.constraints.base import (
    NOTHING,
    ConstraintTerm,
    Declaration,
    Reading,
    Step,
    TermRows,
)
from lqpscen.errors import CompileError

FloatArray = NDArray[np.float64]


class PointKinematics(Protocol):
    def point_jacobian(self, frame: str, offset: FloatArray | None = None) -> FloatArray: ...
    def point_drift(self, frame: str, offset: FloatArray | None = None) -> FloatArray: ...
    def frame_jacobian(self, name: str) -> FloatArray: ...
    def frame_drift(self, name: str) -> FloatArray: ...


@dataclass(frozen=True, eq=False)
class ClosureSpec:
    """A loop closure (immutable: its run-time state is a :class:`ClosureState`
    given at every step): ``frame_a``/``offset_a`` and ``frame_b``/``offset_b``
    (m, in each frame), ``dofs`` 3 (ball joint) or 6 (weld), ``active`` whether
    it holds initially (the state of a step that gives it none; a grasp starts
    inactive), ``weight`` multiplying the force regularisation αf of its force.
    The offsets are read-only copies."""

    name: str
    frame_a: str
    frame_b: str
    offset_a: FloatArray = field(default_factory=lambda: np.zeros(3))
    offset_b: FloatArray = field(default_factory=lambda: np.zeros(3))
    dofs: int = 3
    active: bool = False
    weight: float = 1.0

    def __post_init__(self) -> None:
        offset_a = np.array(self.offset_a, dtype=float)
        offset_b = np.array(self.offset_b, dtype=float)
        if self.dofs not in (3, 6):
            raise CompileError(
                f"closure '{self.name}': dofs must be 3 (ball joint) or 6 (weld), got {self.dofs!r}"
            )
        if offset_a.shape != (3,) or offset_b.shape != (3,):
            raise CompileError(f"closure '{self.name}': offsets must be 3-vectors")
        if not (np.isfinite(self.weight) and self.weight >= 0):
            raise CompileError(f"closure '{self.name}': weight must be ≥ 0, got {self.weight!r}")
        offset_a.setflags(write=False)
        offset_b.setflags(write=False)
        object.__setattr__(self, "offset_a", offset_a)
        object.__setattr__(self, "offset_b", offset_b)


class ClosureState(NamedTuple):
    """A loop closure at one control step (``Controller.solve(closures=…)``):
    ``active`` whether it holds (eq. 8) or not (no rows, no force);
    ``offset_a`` the point's position (m) in ``frame_a``, e.g. the handle's
    position in the hand frame fixed at the instant of a grasp; None: the
    spec's ``offset_a``."""

    active: bool
    offset_a: FloatArray | None = None


class ClosureRows(NamedTuple):
    """``J`` (d×nv), ``drift`` (d,): ``J v̇ + drift = 0``; the force map is ``Jᵀ``."""

    J: FloatArray
    drift: FloatArray


class LoopClosure:
    """Eq. 8 for one :class:`ClosureSpec` (see the module docstring)."""

    def __init__(self, spec: ClosureSpec) -> None:
        self.spec = spec

    @property
    def n_forces(self) -> int:
        return int(self.spec.dofs)

    def rows(self, robot: PointKinematics, offset_a: FloatArray | None = None) -> ClosureRows:
        """The rows at the robot's current state, with point a at ``offset_a``
        (m, in ``frame_a``; None: the spec's)."""
        s = self.spec
        off_a = s.offset_a if offset_a is None else offset_a
        J = robot.point_jacobian(s.frame_a, off_a) - robot.point_jacobian(s.frame_b, s.offset_b)
        drift = robot.point_drift(s.frame_a, off_a) - robot.point_drift(s.frame_b, s.offset_b)
        if s.dofs == 6:
            Ja, Jb = robot.frame_jacobian(s.frame_a), robot.frame_jacobian(s.frame_b)
            da, db = robot.frame_drift(s.frame_a), robot.frame_drift(s.frame_b)
            J = np.vstack((J, Ja[3:] - Jb[3:]))
            drift = np.concatenate((drift, da[3:] - db[3:]))
        return ClosureRows(J, drift)


class ClosureTerm(ConstraintTerm[ClosureState]):
    """Eq. 8 for one :class:`ClosureSpec` as a constraint term; its per-step input
    is a :class:`ClosureState`. While active: the ``dofs`` rows
    ``J_rel v̇ = −drift`` as equalities and the closure force with its columns
    ``J_relᵀ`` of the force map (the transpose of the very rows); inactive,
    nothing."""

    group = "closure"

    def __init__(self, spec: ClosureSpec) -> None:
        super().__init__(spec.name)
        self.spec = spec
        self.model = LoopClosure(spec)
        self._declaration = Declaration(
            equalities=spec.dofs, forces=spec.dofs, block=f"closure/{spec.name}"
        )

    def is_active(self, state: ClosureState | None) -> bool:
        """Whether the closure holds with this input (None: ``spec.active``)."""
        return bool(self.spec.active if state is None else state.active)

    def offset(self, state: ClosureState | None) -> FloatArray:
        """Point a's offset (m, in ``frame_a``) with this input."""
        if state is None or state.offset_a is None:
            return self.spec.offset_a
        offset = np.asarray(state.offset_a, dtype=float)
        if offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise CompileError(
                f"closure '{self.name}': offset_a must be a finite 3-vector, got {state.offset_a!r}"
            )
        return offset

    def declare(self, state: ClosureState | None) -> Declaration:
        return self._declaration if self.is_active(state) else NOTHING

    def fill(self, step: Step, rows: TermRows, state: ClosureState | None) -> None:
        nv = step.workspace.nv
        crow = self.model.rows(step.robot, self.offset(state))
        rows.A[:, :nv] = crow.J
        np.negative(crow.drift, out=rows.b)
        rows.force_map[...] = crow.J.T

    def force_weight(self, state: ClosureState | None) -> float:
        return float(self.spec.weight)

    def read(self, forces: FloatArray | None, state: ClosureState | None) -> Reading:
        """The closure force (N; and N·m for a weld's moment), world axes, acting
        on point a (its opposite on b); zeros when inactive."""
        return Reading(np.zeros(self.spec.dofs) if forces is None else forces.copy())
