"""The task interface: a Jacobian, a drift and a desired acceleration (paper §3).

A task controls a quantity x of the robot (joint angles, a point, an
orientation, the CoM) whose velocity is ``ẋ = J v`` (eq. 9) and acceleration
``ẍ = J v̇ + J̇ v`` (eq. 10). Its controller (eq. 11) asks for

    v̇des = v̇ref + Kp · err_p + Kd · err_d,   err_d = ẋref − ẋ,

and its cost, weighted by the QP assembly, is ``‖J v̇ + J̇ v − v̇des‖²``.
Damping defaults to critical, ``Kd = 2 √Kp``, and follows Kp when Kp changes
unless it was set explicitly. A mask keeps a subset of the rows (axes).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lqpscen.errors import CompileError
from lqpscen.tasks.references import Reference, RefSample

if TYPE_CHECKING:
    from lqpscen.model.robot import Robot


class TaskTerm(NamedTuple):
    """One task at one instant (m rows after masking).

    ``J`` (m, nv), ``drift`` = J̇ v (m,), ``vdot_des`` (m,) from eq. 11,
    ``error`` = err_p (target − current) (m,), ``error_dot`` = err_d (m,).

    ``block`` names the variables the rows act on: ``"vdot"`` (the default, J over
    v̇) or a force block of the QP (``"f/<contact>"``, ``"closure/<name>"``,
    :mod:`lqpscen.constraints.base`), J then over that block's leading columns — a
    task in the space of the force variables (:mod:`lqpscen.tasks.force`,
    :mod:`lqpscen.tasks.cop`). Its cost is ``‖J f − vdot_des‖²`` (drift zero);
    while the block is not in the QP (the contact inactive) the rows are void.
    """

    J: NDArray[np.float64]
    drift: NDArray[np.float64]
    vdot_des: NDArray[np.float64]
    error: NDArray[np.float64]
    error_dot: NDArray[np.float64]
    block: str = "vdot"


class FullTerm(NamedTuple):
    """A task's unmasked rows and its reference acceleration, before eq. 11
    (``block``: the variables J acts on, as in :class:`TaskTerm`)."""

    J: NDArray[np.float64]
    drift: NDArray[np.float64]
    error: NDArray[np.float64]
    error_dot: NDArray[np.float64]
    acc_ref: NDArray[np.float64]
    block: str = "vdot"


def _gain(value: float, what: str, task: str) -> float:
    g = float(value)
    if not np.isfinite(g) or g < 0:
        raise CompileError(f"task '{task}': {what} must be a finite number >= 0, got {value}")
    return g


class Task(ABC):
    """Base of every task kind. Subclasses implement :meth:`_full` and :meth:`current`.

    ``name`` identifies the task; ``kp`` (1/s²) and ``kd`` (1/s) are the gains
    of eq. 11 (mutable); ``mask`` (one bool per row of the full task) selects
    the rows kept, ``None`` keeps all.
    """

    full_dim: int = 0
    axis_names: tuple[str, ...] = ()

    def __init__(
        self,
        name: str,
        reference: Reference,
        *,
        kp: float,
        kd: float | None = None,
        mask: Sequence[bool] | None = None,
    ) -> None:
        self.name = name
        self._kp = _gain(kp, "stiffness kp", name)
        self._kd: float | None = None if kd is None else _gain(kd, "damping kd", name)
        self._kd_value = self._damping()
        self._rows: NDArray[np.intp] | slice | None = None
        self.mask: tuple[bool, ...] | None = None
        if mask is not None:
            self.set_mask(mask)
        self.reference = reference
        self.set_reference(reference)

    # ------------------------------------------------------------------ gains
    @property
    def kp(self) -> float:
        """Stiffness Kp (1/s²)."""
        return self._kp

    @kp.setter
    def kp(self, value: float) -> None:
        self._kp = _gain(value, "stiffness kp", self.name)
        self._kd_value = self._damping()

    def _damping(self) -> float:
        return 2.0 * math.sqrt(self._kp) if self._kd is None else self._kd

    @property
    def kd(self) -> float:
        """Damping Kd (1/s); critical (2 √Kp) unless set explicitly."""
        return self._kd_value

    @kd.setter
    def kd(self, value: float | None) -> None:
        """Set Kd; ``None`` returns to critical damping."""
        self._kd = None if value is None else _gain(value, "damping kd", self.name)
        self._kd_value = self._damping()

    @property
    def frames(self) -> tuple[str, ...]:
        """The robot frames this task moves (the trace records their positions)."""
        return ()

    # ------------------------------------------------------------------ rows
    def set_mask(self, mask: Sequence[bool]) -> None:
        """Keep only the rows whose mask entry is True (axes, in ``axis_names`` order)."""
        m = tuple(bool(x) for x in mask)
        if len(m) != self.full_dim:
            raise CompileError(
                f"task '{self.name}': mask has {len(m)} entries, expected {self.full_dim} "
                f"({', '.join(self.axis_names)})"
            )
        if not any(m):
            raise CompileError(f"task '{self.name}': mask selects no axis")
        self.mask = m
        rows = np.flatnonzero(m)
        self._rows = None
        if not all(m):
            # consecutive rows (axes "xy", a momentum's angular part) are a slice: the
            # same entries, without the copies of fancy indexing
            consecutive = rows[-1] - rows[0] + 1 == len(rows)
            self._rows = slice(int(rows[0]), int(rows[-1]) + 1) if consecutive else rows

    @property
    def dim(self) -> int:
        """Number of rows m of the task after masking."""
        if self._rows is None:
            return self.full_dim
        if isinstance(self._rows, slice):
            return self._rows.stop - self._rows.start
        return len(self._rows)

    # ------------------------------------------------------------------ reference
    expected_shape: tuple[int, ...] = ()

    def set_reference(self, reference: Reference) -> None:
        """Replace the reference (events change targets at run time)."""
        shape = reference.shape
        if shape is not None and shape != self.expected_shape:
            raise CompileError(
                f"task '{self.name}': reference has shape {shape}, expected {self.expected_shape}"
            )
        self.reference = reference

    def _sample(self, t: float) -> RefSample:
        ref = self.reference.sample(t)
        value = ref.value
        shape = value.shape if type(value) is np.ndarray else np.shape(value)
        if shape != self.expected_shape:
            raise CompileError(
                f"task '{self.name}': reference value at t={t:.6g} s has shape "
                f"{np.shape(ref.value)}, expected {self.expected_shape}"
            )
        return ref

    # ------------------------------------------------------------------ evaluation
    @abstractmethod
    def _full(self, robot: Robot, t: float) -> FullTerm:
        """All rows of the task and the reference acceleration at time t."""

    @abstractmethod
    def current(self, robot: Robot) -> NDArray[np.float64]:
        """The controlled quantity's current value (robot already updated)."""

    def evaluate(self, robot: Robot, t: float) -> TaskTerm:
        """J, J̇v, v̇des (eq. 11), err_p, err_d at time t; ``robot.update`` already called."""
        f = self._full(robot, t)
        vdot_des = f.acc_ref + self._kp * f.error + self._kd_value * f.error_dot
        rows = self._rows
        if rows is None:
            return TaskTerm(f.J, f.drift, vdot_des, f.error, f.error_dot, f.block)
        return TaskTerm(
            f.J[rows], f.drift[rows], vdot_des[rows], f.error[rows], f.error_dot[rows], f.block
        )


class FramePointTask(Task):
    """Base of the tasks controlling the point at ``offset`` (m, in ``frame``): it checks
    the frame against the robot and keeps the offset as (3,) and as the (1, 3) rows
    ``robot.points_kinematics`` takes. Subclasses implement :meth:`_full` and :meth:`current`.
    """

    def __init__(
        self,
        name: str,
        robot: Robot,
        reference: Reference,
        *,
        frame: str,
        offset: ArrayLike = (0.0, 0.0, 0.0),
        kp: float,
        kd: float | None = None,
        mask: Sequence[bool] | None = None,
    ) -> None:
        #: the frame's id (an unknown frame fails now, with did-you-mean)
        self._frame_id = robot.frame_id(frame)
        self.frame = frame
        self.offset = np.array(offset, dtype=float).reshape(3)
        self._offsets = self.offset.reshape(1, 3)
        #: the point is the frame's origin: its rows are the frame's own (no lever arm)
        self._at_origin = not self.offset.any()
        super().__init__(name, reference, kp=kp, kd=kd, mask=mask)

    @property
    def frames(self) -> tuple[str, ...]:
        return (self.frame,)
