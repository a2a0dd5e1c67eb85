"""The ``posture`` task kind: joint angles of a set of joints towards a reference.

Language (``kind = "posture"``)::

    [tasks.posture]
    kind = "posture"
    joints = ["l_knee", "r_knee"]          # omitted: every actuated joint
    position = { target = { l_knee = -0.5 } }   # rad by joint; others keep the initial posture
    level = 2
    weight = 0.1

or, for a robot profile with an SRDF, one of its states as the target::

    position = { state = "half_sitting", duration = 2.0 }   # s; omitted: at once

Events may retarget ``position`` (``set_target``) with joint tables.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Discriminator, Field, Tag

from lqpscen.errors import CompileError, ModelError, unknown_name
from lqpscen.spec import models as sm
from lqpscen.spec.kinds import Checks, TaskKind, register_task_kind
from lqpscen.spec.models import PostureRef, Profile, SpecModel, TaskSpec
from lqpscen.tasks.base import FullTerm, Task
from lqpscen.tasks.references import Reference
from lqpscen.tasks.targets import joint_reference

if TYPE_CHECKING:
    from lqpscen.model.robot import Robot
    from lqpscen.spec.source import Key
    from lqpscen.tasks.context import BuildContext


class PostureState(SpecModel):
    """A state of the robot profile's SRDF as the target: its angles of the task's joints
    (rad), reached from the posture at activation over ``duration``."""

    state: str = Field(description="SRDF state (talos: 'half_sitting')")
    duration: float | None = Field(
        default=None, gt=0, description="time to reach it (s); omitted: at once"
    )
    profile: Profile = Field(default="min_jerk", description="time profile")


def _state_tag(v: Any) -> str:
    has_state = isinstance(v, PostureState) or isinstance(v, dict) and "state" in v
    return "ref=state" if has_state else "ref=joints"


#: joint targets, or an SRDF state (the tags use the prefix the loader strips)
PostureTarget = Annotated[
    Annotated[PostureRef, Tag("ref=joints")] | Annotated[PostureState, Tag("ref=state")],  # type: ignore[valid-type]
    Discriminator(_state_tag),
]


class PostureSpec(TaskSpec):
    """Joint-space posture: ``err_p = q_ref − q`` on the listed joints (all actuated joints
    when omitted); the reference defaults to the initial posture (rad)."""

    kind: Literal["posture"] = Field(default="posture", description="task kind")
    joints: list[str] | None = Field(default=None, description="controlled joints; omitted: all")
    position: PostureTarget | None = Field(  # type: ignore[valid-type]
        None,
        description="joint targets by name (rad), unlisted joints keeping the initial "
        "posture; or { state, duration } for a state of the robot's SRDF",
    )


class PostureTask(Task):
    """Joint angles ``q_j`` (rad) of a subset of the actuated joints (all by default).

    ``x = q_j``, ``J = S_j`` (rows of the actuation selection, constant), ``J̇ v = 0``;
    ``err_p = q_ref − q_j`` (rad), ``err_d = q̇_ref − q̇_j`` (rad/s),
    ``v̇des = q̈_ref + Kp err_p + Kd err_d`` (rad/s²). No mask: choose the joints.
    """

    def __init__(
        self,
        name: str,
        robot: Robot,
        reference: Reference,
        *,
        joints: Sequence[str] | None = None,
        kp: float,
        kd: float | None = None,
    ) -> None:
        self.joints: tuple[str, ...] = tuple(robot.joint_names if joints is None else joints)
        if not self.joints:
            raise CompileError(f"task '{name}': a posture task needs at least one joint")
        if len(set(self.joints)) != len(self.joints):
            raise CompileError(f"task '{name}': a joint is listed twice in {list(self.joints)}")
        self._idx = robot.joint_indices(self.joints)
        self._qi = self._idx + robot.nq_base  # position index of each joint in q
        self._vi = self._idx + robot.n_base  # velocity index of each joint in v
        self.full_dim = len(self.joints)
        self.axis_names = self.joints
        self.expected_shape = (self.full_dim,)
        J = robot.S[self._idx].copy()
        J.setflags(write=False)  # shared by every evaluation: refuse accidental edits
        self._J = J
        self._drift = np.zeros(self.full_dim)
        self._drift.setflags(write=False)
        super().__init__(name, reference, kp=kp, kd=kd)

    def current(self, robot: Robot) -> NDArray[np.float64]:
        """Joint angles (rad) from the configuration of the last ``robot.update``."""
        return robot.q[self._qi].copy()

    def _full(self, robot: Robot, t: float) -> FullTerm:
        ref = self._sample(t)
        err = ref.value - robot.q[self._qi]
        err_d = ref.velocity - robot.v[self._vi]
        return FullTerm(self._J, self._drift, err, err_d, ref.acceleration)


def _check(spec: PostureSpec, key: Key, checks: Checks) -> None:
    for i, j in enumerate(spec.joints or []):
        checks.joint((*key, "joints", i), j)
    if isinstance(spec.position, PostureState):
        skey: Key = (*key, "position", "state")
        model = checks.scenario.robot.builtin
        srdf = None
        if model is not None:
            from lqpscen.model.profiles import robot_profile

            srdf = robot_profile(model).read_srdf()
        if srdf is None:
            checks.err(skey, "the robot has no SRDF (only robot profiles with one do)")
        elif spec.position.state not in srdf.states:
            valid = ", ".join(srdf.states) or "none"
            message = unknown_name("SRDF state", spec.position.state, srdf.states)
            checks.err(skey, f"{message}; valid: {valid}")
        elif spec.position.duration is not None:
            start = checks.activation_time(str(key[-1]))
            if start is not None:
                checks.time(skey, start + spec.position.duration, "the trajectory ends")


def _state_reference(state: PostureState, robot: Robot, joints: Sequence[str]) -> Any:
    """The joint reference of the language that an SRDF state stands for."""
    try:
        values = robot.posture(state.state)
    except ModelError as exc:
        raise CompileError(str(exc)) from exc
    target = {j: values[j] for j in joints if j in values}
    if state.duration is None:
        return sm.FixedPosture(target=target)
    return sm.TrajectoryPosture(target=target, duration=state.duration, profile=state.profile)


def _build(name: str, spec: PostureSpec, ctx: BuildContext) -> PostureTask:
    robot = ctx.robot
    joints = list(spec.joints or robot.joint_names)
    q0 = robot.joint_positions(ctx.initial_state)[robot.joint_indices(joints)].copy()
    position = spec.position
    if isinstance(position, PostureState):
        position = _state_reference(position, robot, joints)
    ref = joint_reference(position, joints, q0, 0.0)
    return PostureTask(name, robot, ref, joints=joints, kp=spec.stiffness, kd=spec.damping)


def retarget_joints(
    task: PostureTask, refs: Mapping[str, Any], ctx: BuildContext, t: float
) -> None:
    """New joint references from the joints' angles now (posture and joint kinds)."""
    ref = joint_reference(refs["position"], task.joints, task.current(ctx.robot), t)
    task.set_reference(ref)


KIND = register_task_kind(
    TaskKind(
        name="posture",
        spec=PostureSpec,
        build=_build,
        check=_check,
        targets={"position": "posture"},
        retarget=retarget_joints,
        unit=lambda spec: "rad",
    )
)
