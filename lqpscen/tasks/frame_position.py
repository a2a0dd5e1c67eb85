"""Frame position task: a point fixed on a frame towards a position reference."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from lqpscen.tasks.base import FramePointTask, FullTerm

if TYPE_CHECKING:
    from lqpscen.model.robot import Robot


class FramePositionTask(FramePointTask):
    """World position ``p`` (m) of the point at ``offset`` (m, in ``frame``).

    ``ṗ = J v`` with ``J = J_lin − [R r]× J_ang`` (LOCAL_WORLD_ALIGNED,
    r = R offset), ``J̇ v`` = the point's classical acceleration at v̇ = 0;
    ``err_p = p_ref − p`` (m), ``err_d = ṗ_ref − ṗ`` (m/s),
    ``v̇des = p̈_ref + Kp err_p + Kd err_d`` (m/s²). Mask: world axes (x, y, z).
    """

    full_dim = 3
    axis_names = ("x", "y", "z")
    expected_shape = (3,)

    def current(self, robot: Robot) -> NDArray[np.float64]:
        """The point's world position (m)."""
        return robot.point_position(self.frame, self.offset)

    def _full(self, robot: Robot, t: float) -> FullTerm:
        ref = self._sample(t)
        pk = robot.points_kinematics(self._frame_id, self._offsets)
        err = ref.value - pk.positions[0]
        err_d = ref.velocity - pk.velocities[0]
        return FullTerm(pk.jacobian, pk.drift, err, err_d, ref.acceleration)
