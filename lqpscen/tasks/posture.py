"""Posture and joint tasks: joint angles towards a reference."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from lqpscen.errors import CompileError
from lqpscen.tasks.base import FullTerm, Task
from lqpscen.tasks.references import Reference

if TYPE_CHECKING:
    from lqpscen.model.robot import Robot


class PostureTask(Task):
    """Joint angles ``q_j`` (rad) of a subset of the actuated joints (all by default).

    ``x = q_j``, ``J = S_j`` (rows of the actuation selection, constant), ``J̇ v = 0``;
    ``err_p = q_ref − q_j`` (rad), ``err_d = q̇_ref − q̇_j`` (rad/s),
    ``v̇des = q̈_ref + Kp err_p + Kd err_d`` (rad/s²). No mask: choose the joints.
    """

    kind = "posture"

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


class JointTask(PostureTask):
    """One joint's angle (rad): a posture task of one row; reference shape (1,)."""

    kind = "joint"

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
