"""Centre-of-mass task."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from lqpscen.tasks.base import FullTerm, Task, _vector_target
from lqpscen.tasks.references import Fixed, Reference, Trajectory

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

    def retarget(
        self,
        robot: Robot,
        t: float,
        target: ArrayLike | pin.SE3,
        duration: float,
        profile: str = "min_jerk",
    ) -> None:
        """Move the CoM from where it is to ``target`` (m) over ``duration`` (s) from t."""
        self.set_reference(
            Trajectory(self.current(robot), _vector_target(target, self.name), t, duration, profile)
        )

    def hold(self, robot: Robot) -> None:
        """Reference = the current CoM."""
        self.set_reference(Fixed(self.current(robot)))
