"""Centre-of-mass task."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from lqpscen.tasks.base import FullTerm, Task
from lqpscen.tasks.references import Reference

if TYPE_CHECKING:
    from lqpscen.model.robot import Robot


class ComTask(Task):
    """Centre of mass ``c`` (m, world) towards a reference.

    ``ċ = J_com v``, ``J̇_com v`` = the CoM acceleration at v̇ = 0;
    ``err_p = c_ref − c`` (m), ``err_d = ċ_ref − ċ`` (m/s),
    ``v̇des = c̈_ref + Kp err_p + Kd err_d`` (m/s²). Mask: world axes (x, y, z),
    e.g. (True, True, False) for balance over the support polygon only.
    A preview controller (walking) sets ``c̈_ref`` through an ``Attached`` reference.
    """

    kind = "com"
    full_dim = 3
    axis_names = ("x", "y", "z")
    expected_shape = (3,)

    def __init__(
        self,
        name: str,
        robot: Robot,
        reference: Reference,
        *,
        kp: float,
        kd: float | None = None,
        mask: Sequence[bool] | None = None,
    ) -> None:
        super().__init__(name, reference, kp=kp, kd=kd, mask=mask)

    def current(self, robot: Robot) -> NDArray[np.float64]:
        """The CoM position (m)."""
        return robot.com()

    def _full(self, robot: Robot, t: float) -> FullTerm:
        ref = self._sample(t)
        err = ref.value - robot.com()
        err_d = ref.velocity - robot.com_velocity()
        return FullTerm(robot.com_jacobian(), robot.com_drift(), err, err_d, ref.acceleration)
