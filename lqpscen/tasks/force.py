"""The ``force`` task kind: a desired force (and torque) at a contact or a grasp.

Language (``kind = "force"``)::

    [tasks.press]
    kind = "force"
    contact = "hand_on_table"                 # a contact of the scenario, or
    # grasp = { hand = "l_hand", point = "box.left_handle" }   # a grasp's loop closure
    force = { target = [0.0, 0.0, 20.0], duration = 0.5 }   # N, world axes
    torque = { target = [0.0, 0.0, 0.0] }      # N·m about the contact frame's origin (contacts)
    force_axes = "z"                          # masks (world axes)
    weight = 1e-2

The task's space is the force variables (``TaskTerm.block``): the force the
environment exerts on the robot at a contact — the QP's block ``f/<contact>`` of k
point forces ``fᵢ`` (N, world axes) — or the force a grasp's loop closure exerts on
the hand (``closure/<hand>-<point>``, eq. 8: 3 components, or 6 for a weld, whose
leading 3 are the force). The rows are the resultant wrench about the contact
frame's origin ``o``::

    F = Σ fᵢ,   T = Σ rᵢ × fᵢ  (rᵢ = pᵢ − o, world)      → J = [I … I; [r₁]× … [r_k]×]

(the wrench map of eq. 1's contact forces) and ``J = [I₃]`` for a closure. The cost
is ``weight · ‖J f − F_ref‖²``: there is no state between a force variable and
itself, so eq. 11 reduces to the reference (``v̇des = F_ref(t)``, a trajectory's value
at t); ``stiffness`` and ``damping`` are unused and ``err_p`` / ``err_d`` are zero
(the achieved force is the trace's contact or closure force). "Press the table
with 20 N" is ``force = [0, 0, 20]`` at the hand's contact: the table pushes the
hand up with 20 N. "Squeeze the box with 15 N" is a force along the hands' axis at
each grasp. While the contact or grasp is inactive the rows are void. Events may
retarget ``force`` and ``torque`` (``set_target``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field, model_validator

from lqpscen.errors import CompileError
from lqpscen.spec.kinds import Checks, TaskKind, register_task_kind
from lqpscen.spec.models import Axes, Grasp, PositionRef, TaskSpec
from lqpscen.tasks.base import FullTerm, Task
from lqpscen.tasks.checks import point_force_contact
from lqpscen.tasks.references import Reference, StackedReference
from lqpscen.tasks.targets import stacked_reference

if TYPE_CHECKING:
    from lqpscen.model.robot import Robot
    from lqpscen.spec.source import Key
    from lqpscen.tasks.context import BuildContext


class GraspRef(Grasp):
    """The grasp whose loop-closure force is controlled (as in an event's ``grasp``)."""


class ForceSpec(TaskSpec):
    """A desired force (N) and/or torque (N·m) at a contact or grasp, world axes, in the
    force variables: ``‖J f − F_ref‖²``."""

    kind: Literal["force"] = Field(default="force", description="task kind")
    contact: str | None = Field(None, description="the contact whose force is controlled")
    grasp: GraspRef | None = Field(None, description="or the grasp whose closure force is")
    force: PositionRef | None = Field(  # type: ignore[valid-type]
        None, description="resultant force on the robot (N, world axes)"
    )
    torque: PositionRef | None = Field(  # type: ignore[valid-type]
        None, description="resultant torque about the contact frame's origin (N·m, world axes)"
    )
    force_axes: Axes = "xyz"
    torque_axes: Axes = "xyz"

    @model_validator(mode="after")
    def _one_place(self) -> ForceSpec:
        if (self.contact is None) == (self.grasp is None):
            raise ValueError("a force task needs exactly one of 'contact' and 'grasp'")
        if self.force is None and self.torque is None:
            raise ValueError("a force task needs 'force', 'torque' or both")
        if self.grasp is not None and self.torque is not None:
            raise ValueError("a grasp's force task controls its force only, not 'torque'")
        return self


def closure_block(hand: str, point: str) -> str:
    """The QP block of a grasp's closure force (its closure is named ``<hand>-<point>``)."""
    return f"closure/{hand}-{point}"


class ForceTask(Task):
    """The resultant wrench (6,) [F; T] at a contact, or the force (3 rows, torque
    rows void) of a closure, over its force block. The reference is the wrench."""

    full_dim = 6
    axis_names = ("fx", "fy", "fz", "tx", "ty", "tz")
    expected_shape = (6,)

    def __init__(
        self,
        name: str,
        robot: Robot,
        reference: Reference,
        *,
        block: str,
        frame: str | None = None,
        points: NDArray[np.float64] | None = None,
        kp: float = 0.0,
        kd: float | None = None,
        mask: Any = None,
    ) -> None:
        if frame is not None:
            robot.frame_id(frame)
        self.block, self.frame = block, frame
        self.points = None if points is None else np.asarray(points, dtype=float).reshape(-1, 3)
        self._zero = np.zeros(6)
        self._last_t = 0.0
        super().__init__(name, reference, kp=kp, kd=kd, mask=mask)

    @property
    def frames(self) -> tuple[str, ...]:
        return () if self.frame is None else (self.frame,)

    def wrench_map(self, robot: Robot) -> NDArray[np.float64]:
        """J (6 × width): the contact's wrench map, or ``[I₃; 0]`` (6 × 3) for a closure."""
        if self.points is None or self.frame is None:
            J = np.zeros((6, 3))
            J[:3] = np.eye(3)
            return J
        R = robot.frame_pose(self.frame).rotation
        r = self.points @ R.T
        k = len(r)
        J = np.zeros((6, 3 * k))
        for i in range(k):
            J[:3, 3 * i : 3 * i + 3] = np.eye(3)
            x, y, z = r[i]
            J[3:, 3 * i : 3 * i + 3] = [[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]]
        return J

    def current(self, robot: Robot) -> NDArray[np.float64]:
        """The reference wrench at the last evaluated time (0 s before the first): the
        force variables are known only after the solve, so this is what was asked."""
        return np.asarray(self.reference.sample(self._last_t).value, dtype=np.float64)

    def _full(self, robot: Robot, t: float) -> FullTerm:
        self._last_t = t
        ref = self._sample(t)
        zero = self._zero
        return FullTerm(self.wrench_map(robot), zero, zero, zero, ref.value, self.block)


def _check(spec: ForceSpec, key: Key, checks: Checks) -> None:
    if spec.contact is not None:
        point_force_contact(key, spec.contact, checks)
    if spec.grasp is not None:
        g = spec.grasp
        grasps = [
            (x.hand, x.point) for e in (checks.scenario.events or []) for x in (e.grasp or [])
        ]
        if (g.hand, g.point) not in grasps:
            listed = ", ".join(f"{h} / {p}" for h, p in grasps) or "none"
            checks.err(
                (*key, "grasp"),
                f"no event grasps '{g.point}' with '{g.hand}' (grasps of the events: {listed})",
            )
    for field in ("force", "torque"):
        target = getattr(getattr(spec, field), "target", None)
        if isinstance(target, str):
            checks.err((*key, field, "target"), f"a {field} target is a vector, not '{target}'")


def _reference(spec: Any, t0: float, old: Any = None) -> StackedReference:
    start = old.sample(t0).value if old is not None else np.zeros(6)
    return stacked_reference(spec, ("force", "torque"), start, t0, old)


def _build(name: str, spec: ForceSpec, ctx: BuildContext) -> ForceTask:
    mask = [spec.force is not None and a in spec.force_axes for a in "xyz"]
    mask += [spec.torque is not None and a in spec.torque_axes for a in "xyz"]
    ref = _reference(spec, 0.0)
    if spec.contact is not None:
        cps = ctx.contacts[spec.contact]
        return ForceTask(
            name,
            ctx.robot,
            ref,
            block=f"f/{spec.contact}",
            frame=cps.frame,
            points=cps.points,
            kp=spec.stiffness,
            kd=spec.damping,
            mask=mask,
        )
    if spec.grasp is None:  # pragma: no cover - the spec's validator ensures one
        raise CompileError(f"task '{name}': a force task needs a contact or a grasp")
    return ForceTask(
        name,
        ctx.robot,
        ref,
        block=closure_block(spec.grasp.hand, spec.grasp.point),
        kp=spec.stiffness,
        kd=spec.damping,
        mask=mask,
    )


def _retarget(task: ForceTask, refs: Mapping[str, Any], ctx: BuildContext, t: float) -> None:
    old = task.reference
    if not isinstance(old, StackedReference):  # pragma: no cover - _build makes these only
        raise CompileError(f"task '{task.name}' is not a force task")
    task.set_reference(_reference(refs, t, old))


KIND = register_task_kind(
    TaskKind(
        name="force",
        spec=ForceSpec,
        build=_build,
        check=_check,
        targets={"force": "position", "torque": "position"},
        retarget=_retarget,
    )
)
