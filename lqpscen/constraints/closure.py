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
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from lqpscen.errors import CompileError

FloatArray = NDArray[np.float64]


class PointKinematics(Protocol):
    def point_jacobian(self, frame: str, offset: FloatArray | None = None) -> FloatArray: ...
    def point_drift(self, frame: str, offset: FloatArray | None = None) -> FloatArray: ...
    def frame_jacobian(self, name: str) -> FloatArray: ...
    def frame_drift(self, name: str) -> FloatArray: ...


@dataclass
class ClosureSpec:
    """A loop closure (plain, mutable data): ``frame_a``/``offset_a`` and
    ``frame_b``/``offset_b`` (m, in each frame), ``dofs`` 3 (ball joint) or 6
    (weld), ``active`` whether it holds now, ``weight`` multiplying the force
    regularisation αf of its force."""

    name: str
    frame_a: str
    frame_b: str
    offset_a: FloatArray = field(default_factory=lambda: np.zeros(3))
    offset_b: FloatArray = field(default_factory=lambda: np.zeros(3))
    dofs: int = 3
    active: bool = True
    weight: float = 1.0

    def __post_init__(self) -> None:
        self.offset_a = np.asarray(self.offset_a, dtype=float)
        self.offset_b = np.asarray(self.offset_b, dtype=float)
        if self.dofs not in (3, 6):
            raise CompileError(
                f"closure '{self.name}': dofs must be 3 (ball joint) or 6 (weld), got {self.dofs!r}"
            )
        if self.offset_a.shape != (3,) or self.offset_b.shape != (3,):
            raise CompileError(f"closure '{self.name}': offsets must be 3-vectors")
        if not (np.isfinite(self.weight) and self.weight >= 0):
            raise CompileError(f"closure '{self.name}': weight must be ≥ 0, got {self.weight!r}")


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

    def rows(self, robot: PointKinematics) -> ClosureRows:
        s = self.spec
        J = robot.point_jacobian(s.frame_a, s.offset_a) - robot.point_jacobian(
            s.frame_b, s.offset_b
        )
        drift = robot.point_drift(s.frame_a, s.offset_a) - robot.point_drift(s.frame_b, s.offset_b)
        if s.dofs == 6:
            Ja, Jb = robot.frame_jacobian(s.frame_a), robot.frame_jacobian(s.frame_b)
            da, db = robot.frame_drift(s.frame_a), robot.frame_drift(s.frame_b)
            J = np.vstack((J, Ja[3:] - Jb[3:]))
            drift = np.concatenate((drift, da[3:] - db[3:]))
        return ClosureRows(J, drift)
