"""Frame orientation task: error from the imaginary part of the error quaternion."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from lqpscen.tasks.base import FullTerm, Task
from lqpscen.tasks.references import Reference

if TYPE_CHECKING:
    from lqpscen.model.robot import Robot


def orientation_error(R_ref: NDArray[np.float64], R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation error (rad, world axes) from the imaginary part of a quaternion (paper §3.2).

    With the error rotation ``R_e = R_ref Rᵀ`` (the world rotation taking the
    current orientation onto the reference) and its unit quaternion
    ``(w, u sin(θ/2))`` taken with ``w ≥ 0`` (shortest way round), the error is
    ``2 sign(w) · imag(q_e) = 2 sin(θ/2) u``: equal to the rotation vector θu to
    second order, bounded by 2, and pointing the way Kp · err must turn the frame.
    """
    import pinocchio as pin  # lazily: validation imports the kinds, not Pinocchio

    x, y, z, w = pin.Quaternion(R_ref @ R.T).coeffs().tolist()
    s = 2.0 if w >= 0.0 else -2.0  # a power of two: the products are exact
    return np.array((s * x, s * y, s * z))


class FrameOrientationTask(Task):
    """Orientation ``R`` of ``frame`` (world ← frame) towards a rotation reference.

    ``ω = J v`` with J the angular rows of the frame Jacobian (world axes),
    ``J̇ v`` = the frame's angular acceleration at v̇ = 0;
    ``err_p = orientation_error(R_ref, R)`` (rad), ``err_d = ω_ref − ω`` (rad/s),
    ``v̇des = ω̇_ref + Kp err_p + Kd err_d`` (rad/s²). Mask: world axes
    (rx, ry, rz), e.g. (True, True, False) keeps a body upright, yaw free.
    """

    full_dim = 3
    axis_names = ("rx", "ry", "rz")
    expected_shape = (3, 3)

    def __init__(
        self,
        name: str,
        robot: Robot,
        reference: Reference,
        *,
        frame: str,
        kp: float,
        kd: float | None = None,
        mask: Sequence[bool] | None = None,
    ) -> None:
        self._frame_id = robot.frame_id(frame)
        self.frame = frame
        super().__init__(name, reference, kp=kp, kd=kd, mask=mask)

    @property
    def frames(self) -> tuple[str, ...]:
        return (self.frame,)

    def current(self, robot: Robot) -> NDArray[np.float64]:
        """The frame's world orientation (3, 3)."""
        return robot.frame_pose(self.frame).rotation.copy()

    def _full(self, robot: Robot, t: float) -> FullTerm:
        ref = self._sample(t)
        fk = robot.frame_kinematics(self._frame_id)
        err = orientation_error(ref.value, fk.pose.rotation)
        err_d = ref.velocity - fk.velocity[3:]
        return FullTerm(fk.jacobian[3:], fk.drift[3:], err, err_d, ref.acceleration)
