"""The ``frame`` task kind: a robot frame's position, orientation, or both.

Language (``kind = "frame"``)::

    [tasks.reach]
    kind = "frame"
    frame = "l_hand"
    position = { target = "box.left_handle", duration = 1.2 }    # m, world axes
    orientation = { target = [0, 0, 0] }                          # roll-pitch-yaw (rad)
    position_axes = "xyz"                                         # masks (world axes)
    orientation_axes = "xyz"

With a position only it is a :class:`FramePositionTask` (3 rows), an orientation
only a :class:`FrameOrientationTask` (3 rows, the error is the imaginary part of the
error quaternion, paper §3.2), both a :class:`FramePoseTask` (6 rows). Events may
retarget ``position`` and ``orientation`` (``set_target``), each where the task
controls it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Literal

from pydantic import Field, model_validator

from lqpscen.errors import CompileError
from lqpscen.spec.kinds import Checks, TaskKind, register_task_kind
from lqpscen.spec.models import Axes, OrientationRef, PositionRef, TaskSpec
from lqpscen.tasks.base import Task
from lqpscen.tasks.frame_orientation import FrameOrientationTask
from lqpscen.tasks.frame_pose import FramePoseTask, PoseReference
from lqpscen.tasks.frame_position import FramePositionTask
from lqpscen.tasks.targets import rotation_reference, vector_reference

if TYPE_CHECKING:
    from lqpscen.spec.source import Key
    from lqpscen.tasks.context import BuildContext


class FrameSpec(TaskSpec):
    """A robot frame's position (m, world axes) and/or orientation; the orientation error
    is the imaginary part of the error quaternion (paper §3.2). Axis masks select rows."""

    kind: Literal["frame"] = Field(default="frame", description="task kind")
    frame: str = Field(description="controlled robot frame")
    position: PositionRef | None = Field(default=None, description="position reference (m)")  # type: ignore[valid-type]
    orientation: OrientationRef | None = Field(  # type: ignore[valid-type]
        None, description="orientation reference, roll-pitch-yaw (rad) or a frame to align with"
    )
    position_axes: Axes = "xyz"
    orientation_axes: Axes = "xyz"

    @model_validator(mode="after")
    def _something(self) -> FrameSpec:
        if self.position is None and self.orientation is None:
            raise ValueError("a frame task needs 'position', 'orientation' or both")
        return self


def _check(spec: FrameSpec, key: Key, checks: Checks) -> None:
    checks.frame((*key, "frame"), spec.frame)


def _build(name: str, spec: FrameSpec, ctx: BuildContext) -> Task:
    robot = ctx.robot
    kp, kd = spec.stiffness, spec.damping
    pose = robot.frame_pose(spec.frame)
    p0, R0 = pose.translation.copy(), pose.rotation.copy()
    pmask = [a in spec.position_axes for a in "xyz"]
    omask = [a in spec.orientation_axes for a in "xyz"]
    if spec.position is not None and spec.orientation is not None:
        ref = PoseReference(
            vector_reference(spec.position, current=p0, t0=0.0, resolve=ctx.point),
            rotation_reference(spec.orientation, current=R0, t0=0.0, resolve=ctx.rotation),
        )
        return FramePoseTask(name, robot, ref, frame=spec.frame, kp=kp, kd=kd, mask=pmask + omask)
    if spec.position is not None:
        pref = vector_reference(spec.position, current=p0, t0=0.0, resolve=ctx.point)
        return FramePositionTask(name, robot, pref, frame=spec.frame, kp=kp, kd=kd, mask=pmask)
    oref = rotation_reference(spec.orientation, current=R0, t0=0.0, resolve=ctx.rotation)
    return FrameOrientationTask(name, robot, oref, frame=spec.frame, kp=kp, kd=kd, mask=omask)


def _retarget(task: Task, refs: Mapping[str, Any], ctx: BuildContext, t: float) -> None:
    """New position and/or orientation references from the frame's pose now; with
    ``ctx.continue_reference`` (the task was active) a position trajectory with
    ``start = "reference"`` starts from the state of the position reference it
    replaces (continuous to second order: no step of the task error at the retarget,
    paper §4.3). Orientations start from the measured pose."""
    frame = getattr(task, "frame", None)
    if not isinstance(frame, str):  # pragma: no cover - _build makes only frame tasks
        raise CompileError(f"task '{task.name}' is not a frame task")
    pose = ctx.robot.frame_pose(frame)
    pos = ori = None
    if refs.get("position") is not None:
        previous = None
        if ctx.continue_reference:
            old_ref = task.reference
            old_pos = old_ref.position if isinstance(old_ref, PoseReference) else old_ref
            if isinstance(task, (FramePoseTask, FramePositionTask)):
                previous = old_pos.sample(t)
        pos = vector_reference(
            refs["position"],
            current=pose.translation.copy(),
            t0=t,
            resolve=ctx.point,
            previous=previous,
        )
    if refs.get("orientation") is not None:
        ori = rotation_reference(
            refs["orientation"], current=pose.rotation.copy(), t0=t, resolve=ctx.rotation
        )
    if isinstance(task, FramePoseTask):
        old = task.reference
        if not isinstance(old, PoseReference):  # pragma: no cover
            raise CompileError(f"task '{task.name}': pose task without a pose reference")
        task.set_reference(PoseReference(pos or old.position, ori or old.orientation))
    elif isinstance(task, FramePositionTask) and pos is not None:
        task.set_reference(pos)
    elif isinstance(task, FrameOrientationTask) and ori is not None:
        task.set_reference(ori)
    else:
        given = "position" if pos is not None else "orientation"
        raise CompileError(
            f"task '{task.name}': set_target gives {given}, which this task does not control"
        )


KIND = register_task_kind(
    TaskKind(
        name="frame",
        spec=FrameSpec,
        build=_build,
        check=_check,
        targets={"position": "position", "orientation": "orientation"},
        retarget=_retarget,
        continues=frozenset({"position"}),
        # one unit when the task has one part (a pose's rows mix m and rad)
        unit=lambda spec: (
            "m" if spec.orientation is None else "rad" if spec.position is None else ""
        ),
    )
)
