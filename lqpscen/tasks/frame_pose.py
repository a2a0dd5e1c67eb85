"""Frame pose task: position and orientation of a frame, 6 rows, per-axis masks."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lqpscen.errors import CompileError
from lqpscen.tasks.base import FramePointTask, FullTerm
from lqpscen.tasks.frame_orientation import orientation_error
from lqpscen.tasks.references import (
    Reference,
    RefSample,
)

if TYPE_CHECKING:
    import pinocchio as pin

    from lqpscen.model.robot import Robot


class PoseReference:
    """A pose reference from a position reference (3,) and a rotation reference (3, 3).

    ``sample(t)`` gives ``value`` = the 4×4 homogeneous matrix, ``velocity`` =
    ``[ṗ; ω]`` (6,) and ``acceleration`` = ``[p̈; ω̇]`` (6,), world axes.
    """

    def __init__(self, position: Reference, orientation: Reference) -> None:
        if position.shape not in (None, (3,)):
            raise CompileError(
                f"pose reference: position has shape {position.shape}, expected (3,)"
            )
        if orientation.shape not in (None, (3, 3)):
            raise CompileError(
                f"pose reference: orientation has shape {orientation.shape}, expected (3, 3)"
            )
        self.position = position
        self.orientation = orientation

    @property
    def shape(self) -> tuple[int, ...]:
        return (4, 4)

    def sample(self, t: float) -> RefSample:
        p, r = self.position.sample(t), self.orientation.sample(t)
        T = np.eye(4)
        T[:3, :3] = r.value
        T[:3, 3] = p.value
        return RefSample(
            T,
            np.concatenate((p.velocity, r.velocity)),
            np.concatenate((p.acceleration, r.acceleration)),
        )


def _as_homogeneous(target: pin.SE3 | ArrayLike) -> NDArray[np.float64]:
    import pinocchio as pin  # lazily: validation imports the kinds, not Pinocchio

    if isinstance(target, pin.SE3):
        return np.asarray(target.homogeneous)
    T = np.asarray(target, dtype=float)
    if T.shape != (4, 4):
        raise CompileError(f"pose target must be an SE3 or a 4x4 matrix, got shape {T.shape}")
    return T


class FramePoseTask(FramePointTask):
    """Pose of ``frame`` (the point at ``offset`` and the frame's orientation), 6 rows.

    Rows ``[position x y z (m); orientation rx ry rz (rad)]``, world axes:
    ``J = [J_lin − [R r]× J_ang; J_ang]`` (LOCAL_WORLD_ALIGNED, r = R offset),
    ``J̇ v = [point classical acceleration; angular acceleration]`` at v̇ = 0;
    ``err_p = [p_ref − p; orientation_error(R_ref, R)]``,
    ``err_d = [ṗ_ref − ṗ; ω_ref − ω]``, ``v̇des = acc_ref + Kp err_p + Kd err_d``.
    Reference: a :class:`PoseReference` (or any reference sampling 4×4 values).
    """

    full_dim = 6
    axis_names = ("x", "y", "z", "rx", "ry", "rz")
    expected_shape = (4, 4)

    def current(self, robot: Robot) -> NDArray[np.float64]:
        """The controlled pose as a 4×4 homogeneous matrix (world ← frame, at the point)."""
        T = np.eye(4)
        T[:3, :3] = robot.frame_pose(self.frame).rotation
        T[:3, 3] = robot.point_position(self.frame, self.offset)
        return T

    def _full(self, robot: Robot, t: float) -> FullTerm:
        ref = self._sample(t)
        fk = robot.frame_kinematics(self._frame_id)
        if self._at_origin:
            # the frame's origin (a sole, a hand): the point's rows are the frame's own
            # linear rows, so J, J̇v and the velocity are the frame's, stacked as they are
            err = np.empty(6)
            np.subtract(ref.value[:3, 3], fk.pose.translation, out=err[:3])
            err[3:] = orientation_error(ref.value[:3, :3], fk.pose.rotation)
            return FullTerm(
                fk.jacobian, fk.drift, err, ref.velocity - fk.velocity, ref.acceleration
            )
        pk = robot.points_kinematics(self._frame_id, self._offsets)
        err = np.concatenate(
            (
                ref.value[:3, 3] - pk.positions[0],
                orientation_error(ref.value[:3, :3], fk.pose.rotation),
            )
        )
        vel = np.concatenate((pk.velocities[0], fk.velocity[3:]))
        J = np.vstack((pk.jacobian, fk.jacobian[3:]))
        drift = np.concatenate((pk.drift, fk.drift[3:]))
        return FullTerm(J, drift, err, ref.velocity - vel, ref.acceleration)
