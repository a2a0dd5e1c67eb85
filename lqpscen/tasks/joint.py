"""The ``joint`` task kind: one joint's angle towards a reference.

Language (``kind = "joint"``)::

    [tasks.elbow]
    kind = "joint"
    joint = "l_elbow"
    position = { target = 0.8, duration = 1.0 }   # rad; omitted: the initial angle

Events may retarget ``position`` (``set_target``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from pydantic import Field

from lqpscen.spec.kinds import Checks, TaskKind, register_task_kind
from lqpscen.spec.models import JointRef, TaskSpec
from lqpscen.tasks.posture import PostureTask, retarget_joints
from lqpscen.tasks.references import Reference
from lqpscen.tasks.targets import joint_reference

if TYPE_CHECKING:
    from lqpscen.model.robot import Robot
    from lqpscen.spec.source import Key
    from lqpscen.tasks.context import BuildContext


class JointSpec(TaskSpec):
    """One joint: ``err_p = q_ref − q`` (rad)."""

    kind: Literal["joint"] = Field(default="joint", description="task kind")
    joint: str = Field(description="controlled joint")
    position: JointRef | None = Field(  # type: ignore[valid-type]
        None, description="reference (rad); omitted: the initial position"
    )


class JointTask(PostureTask):
    """One joint's angle (rad): a posture task of one row; reference shape (1,)."""

    def __init__(
        self,
        name: str,
        robot: Robot,
        reference: Reference,
        *,
        joint: str,
        kp: float,
        kd: float | None = None,
    ) -> None:
        self.joint = joint
        super().__init__(name, robot, reference, joints=(joint,), kp=kp, kd=kd)


def _check(spec: JointSpec, key: Key, checks: Checks) -> None:
    checks.joint((*key, "joint"), spec.joint)


def _build(name: str, spec: JointSpec, ctx: BuildContext) -> JointTask:
    robot = ctx.robot
    q0 = robot.joint_positions(ctx.initial_state)[robot.joint_indices([spec.joint])].copy()
    ref = joint_reference(spec.position, [spec.joint], q0, 0.0)
    return JointTask(name, robot, ref, joint=spec.joint, kp=spec.stiffness, kd=spec.damping)


KIND = register_task_kind(
    TaskKind(
        name="joint",
        spec=JointSpec,
        build=_build,
        check=_check,
        targets={"position": "joint"},
        retarget=retarget_joints,
        unit=lambda spec: "rad",
    )
)
