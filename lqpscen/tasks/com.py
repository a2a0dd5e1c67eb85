"""The ``com`` task kind: the centre of mass towards a reference.

Language (``kind = "com"``)::

    [tasks.balance]
    kind = "com"
    axes = "xy"                 # world axes controlled; default "xyz"
    position = { target = [0.0, 0.0, 0.5] }   # m; omitted: the CoM at t = 0
    stiffness = 50              # Kp (1/s²), damping critical by default

Events may retarget ``position`` (``set_target``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from lqpscen.spec.kinds import TaskKind, register_task_kind
from lqpscen.spec.models import Axes, PositionRef, TaskSpec
from lqpscen.tasks.base import FullTerm, Task
from lqpscen.tasks.references import Fixed, Reference
from lqpscen.tasks.targets import vector_reference

if TYPE_CHECKING:
    from lqpscen.model.robot import Robot
    from lqpscen.tasks.context import BuildContext


class ComSpec(TaskSpec):
    """The centre of mass: ``err_p = c_ref − c`` (m, world axes)."""

    kind: Literal["com"] = Field(default="com", description="task kind")
    position: PositionRef | None = Field(  # type: ignore[valid-type]
        None, description="reference (m); omitted: the initial CoM"
    )
    axes: Axes = "xyz"


class ComTask(Task):
    """Centre of mass ``c`` (m, world) towards a reference.

    ``ċ = J_com v``, ``J̇_com v`` = the CoM acceleration at v̇ = 0;
    ``err_p = c_ref − c`` (m), ``err_d = ċ_ref − ċ`` (m/s),
    ``v̇des = c̈_ref + Kp err_p + Kd err_d`` (m/s²). Mask: world axes (x, y, z),
    e.g. (True, True, False) for balance over the support polygon only.
    A preview controller (walking) sets ``c̈_ref`` through an ``Attached`` reference.
    """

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
        c, c_dot, J, drift = robot.com_kinematics()
        return FullTerm(J, drift, ref.value - c, ref.velocity - c_dot, ref.acceleration)


def _build(name: str, spec: ComSpec, ctx: BuildContext) -> ComTask:
    c0 = ctx.robot.com().copy()
    ref = (
        Fixed(c0)
        if spec.position is None
        else vector_reference(spec.position, current=c0, t0=0.0, resolve=ctx.point)
    )
    mask = [a in spec.axes for a in "xyz"]
    return ComTask(name, ctx.robot, ref, kp=spec.stiffness, kd=spec.damping, mask=mask)


def _retarget(task: ComTask, refs: Mapping[str, Any], ctx: BuildContext, t: float) -> None:
    current = task.current(ctx.robot)
    task.set_reference(vector_reference(refs["position"], current=current, t0=t, resolve=ctx.point))


KIND = register_task_kind(
    TaskKind(
        name="com",
        spec=ComSpec,
        build=_build,
        targets={"position": "position"},
        retarget=_retarget,
        unit=lambda spec: "m",
    )
)
