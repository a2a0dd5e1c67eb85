"""The ``relative_frame`` task kind: one frame's pose in another frame.

Language (``kind = "relative_frame"``)::

    [tasks.hands_apart]
    kind = "relative_frame"
    frame = "l_hand"                    # the controlled frame A
    relative_to = "r_hand"              # the frame B it is expressed in
    position = { target = [0.0, 0.3, 0.0] }        # m, B's axes; "initial": as at activation
    orientation = { target = "initial" }            # roll-pitch-yaw of A in B (rad)
    position_axes = "xyz"               # masks, B's axes

With ``d = p_A − p_B`` (world), the relative position is ``p = R_Bᵀ d`` and the
relative orientation ``R = R_Bᵀ R_A``. Their velocities, in B's axes (frame
Jacobians J = [J_lin; J_ang], world axes)::

    ṗ = R_Bᵀ (ḋ − ω_B × d)   → J_p = R_Bᵀ (J_A,lin − J_B,lin + [d]× J_B,ang)
    ω = R_Bᵀ (ω_A − ω_B)     → J_ω = R_Bᵀ (J_A,ang − J_B,ang)

and, with ``u = ḋ − ω_B × d``, the drifts (v̇ = 0; a the frames' classical
accelerations, α their angular ones)::

    p̈|₀ = R_Bᵀ (a_A − a_B − α_B × d − ω_B × ḋ − ω_B × u)
    ω̇|₀ = R_Bᵀ (α_A − α_B − ω_B × (ω_A − ω_B))

The errors are those of the frame task in B's axes: ``p_ref − p`` (m) and the
imaginary part of the error quaternion of ``R_ref Rᵀ`` (rad, paper §3.2); eq. 11
as usual. Both frames may move: a bimanual task holds the hands' distance
whatever the arms do together. Events may retarget ``position`` and
``orientation`` (``set_target``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field, model_validator

from lqpscen.errors import CompileError
from lqpscen.spec.kinds import Checks, TaskKind, register_task_kind
from lqpscen.spec.models import Axes, OrientationRef, PositionRef, TaskSpec
from lqpscen.tasks.base import FullTerm, Task
from lqpscen.tasks.frame_orientation import orientation_error
from lqpscen.tasks.frame_pose import PoseReference
from lqpscen.tasks.references import Fixed, FixedRotation, Reference
from lqpscen.tasks.targets import INITIAL, rotation_reference, vector_reference

if TYPE_CHECKING:
    from lqpscen.model.robot import Robot
    from lqpscen.spec.source import Key
    from lqpscen.tasks.context import BuildContext


class RelativeFrameSpec(TaskSpec):
    """A frame's pose in another frame: position (m) and/or orientation (rad), both in
    the axes of ``relative_to``; axis masks select rows."""

    kind: Literal["relative_frame"] = Field(default="relative_frame", description="task kind")
    frame: str = Field(description="controlled robot frame A")
    relative_to: str = Field(description="robot frame B that A's pose is expressed in")
    position: PositionRef | None = Field(  # type: ignore[valid-type]
        None, description="A's position in B (m, B's axes), or 'initial'"
    )
    orientation: OrientationRef | None = Field(  # type: ignore[valid-type]
        None, description="A's orientation in B, roll-pitch-yaw (rad), or 'initial'"
    )
    position_axes: Axes = "xyz"
    orientation_axes: Axes = "xyz"

    @model_validator(mode="after")
    def _something(self) -> RelativeFrameSpec:
        if self.position is None and self.orientation is None:
            raise ValueError("a relative_frame task needs 'position', 'orientation' or both")
        return self


def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """a × b (np.cross costs several µs on 3-vectors; this is one small product)."""
    import pinocchio as pin  # lazily: validation imports the kinds, not Pinocchio

    return np.asarray(pin.skew(a) @ b, dtype=np.float64)


class RelativeFrameTask(Task):
    """Frame A's pose in frame B: 6 rows (position, then orientation; B's axes).

    ``current`` is the relative pose as a 4×4 matrix; the reference is a
    :class:`~lqpscen.tasks.frame_pose.PoseReference` in B. Mask: (x, y, z, rx, ry, rz).
    """

    full_dim = 6
    axis_names = ("x", "y", "z", "rx", "ry", "rz")
    expected_shape = (4, 4)

    def __init__(
        self,
        name: str,
        robot: Robot,
        reference: Reference,
        *,
        frame: str,
        relative_to: str,
        kp: float,
        kd: float | None = None,
        mask: Sequence[bool] | None = None,
    ) -> None:
        robot.frame_id(frame)
        robot.frame_id(relative_to)
        if frame == relative_to:
            raise CompileError(f"task '{name}': a frame relative to itself is constant")
        self.frame, self.relative_to = frame, relative_to
        super().__init__(name, reference, kp=kp, kd=kd, mask=mask)

    @property
    def frames(self) -> tuple[str, ...]:
        return (self.frame, self.relative_to)

    def current(self, robot: Robot) -> NDArray[np.float64]:
        """A's pose in B (4, 4)."""
        a, b = robot.frame_pose(self.frame), robot.frame_pose(self.relative_to)
        return np.asarray(b.actInv(a).homogeneous, dtype=np.float64)

    def _full(self, robot: Robot, t: float) -> FullTerm:
        ref = self._sample(t)
        A = robot.frame_kinematics(self.frame)
        B = robot.frame_kinematics(self.relative_to)
        RB = B.pose.rotation
        RBt = RB.T
        d = A.pose.translation - B.pose.translation
        wB, wA = B.velocity[3:], A.velocity[3:]
        dd = A.velocity[:3] - B.velocity[:3]
        u = dd - _cross(wB, d)
        import pinocchio as pin  # lazily: validation imports the kinds, not Pinocchio

        skew_d = pin.skew(d)
        J = np.empty((6, A.jacobian.shape[1]))
        J[:3] = RBt @ (A.jacobian[:3] - B.jacobian[:3] + skew_d @ B.jacobian[3:])
        J[3:] = RBt @ (A.jacobian[3:] - B.jacobian[3:])
        drift = np.empty(6)
        aB = B.drift[3:]
        drift[:3] = RBt @ (
            A.drift[:3] - B.drift[:3] - _cross(aB, d) - _cross(wB, dd) - _cross(wB, u)
        )
        drift[3:] = RBt @ (A.drift[3:] - aB - _cross(wB, wA - wB))
        p = RBt @ d
        R = RBt @ A.pose.rotation
        err = np.concatenate((ref.value[:3, 3] - p, orientation_error(ref.value[:3, :3], R)))
        vel = np.concatenate((RBt @ u, RBt @ (wA - wB)))
        return FullTerm(J, drift, err, ref.velocity - vel, ref.acceleration)


def _check(spec: RelativeFrameSpec, key: Key, checks: Checks) -> None:
    checks.frame((*key, "frame"), spec.frame)
    checks.frame((*key, "relative_to"), spec.relative_to)
    if spec.frame == spec.relative_to:
        checks.err((*key, "relative_to"), "a frame relative to itself is constant")
    for field in ("position", "orientation"):
        target = getattr(getattr(spec, field), "target", None)
        if isinstance(target, str) and target != INITIAL:
            checks.err(
                (*key, field, "target"),
                f"a relative_frame target is a value in '{spec.relative_to}' or 'initial', "
                f"not a point name ('{target}')",
            )


def _reference(
    position: Any, orientation: Any, current: NDArray[np.float64], t0: float, old: Any = None
) -> PoseReference:
    p0, R0 = current[:3, 3].copy(), current[:3, :3].copy()
    if position is not None:
        pos = vector_reference(position, current=p0, t0=t0)
    else:
        pos = old.position if old is not None else Fixed(p0)
    if orientation is not None:
        ori = rotation_reference(orientation, current=R0, t0=t0)
    else:
        ori = old.orientation if old is not None else FixedRotation(R0)
    return PoseReference(pos, ori)


def _build(name: str, spec: RelativeFrameSpec, ctx: BuildContext) -> RelativeFrameTask:
    mask = [spec.position is not None and a in spec.position_axes for a in "xyz"]
    mask += [spec.orientation is not None and a in spec.orientation_axes for a in "xyz"]
    robot = ctx.robot
    a, b = robot.frame_pose(spec.frame), robot.frame_pose(spec.relative_to)
    ref = _reference(spec.position, spec.orientation, b.actInv(a).homogeneous, 0.0)
    return RelativeFrameTask(
        name,
        robot,
        ref,
        frame=spec.frame,
        relative_to=spec.relative_to,
        kp=spec.stiffness,
        kd=spec.damping,
        mask=mask,
    )


def _retarget(
    task: RelativeFrameTask, refs: Mapping[str, Any], ctx: BuildContext, t: float
) -> None:
    old = task.reference
    if not isinstance(old, PoseReference):  # pragma: no cover - _build makes these only
        raise CompileError(f"task '{task.name}' is not a relative_frame task")
    current = task.current(ctx.robot)
    task.set_reference(_reference(refs.get("position"), refs.get("orientation"), current, t, old))


KIND = register_task_kind(
    TaskKind(
        name="relative_frame",
        spec=RelativeFrameSpec,
        build=_build,
        check=_check,
        targets={"position": "position", "orientation": "orientation"},
        retarget=_retarget,
    )
)
