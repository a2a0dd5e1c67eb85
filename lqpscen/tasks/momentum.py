"""The ``momentum`` task kind: the centroidal linear and/or angular momentum.

Language (``kind = "momentum"``)::

    [tasks.angular_momentum]
    kind = "momentum"
    angular = { target = [0.0, 0.0, 0.0] }   # kg·m²/s, world axes, about the CoM
    linear = { target = [0.0, 0.0, 0.0] }    # kg·m/s (optional)
    angular_axes = "xyz"                     # masks (world axes)
    stiffness = 10                           # Kp (1/s here): the gain of this task

The centroidal momentum ``h = [p; L] = A_G(q) v`` (Orin and Goswami's centroidal
momentum matrix, Pinocchio's ``computeCentroidalMap``) stacks the linear momentum
``p = m ċ`` (kg·m/s) and the angular momentum ``L`` about the centre of mass
(kg·m²/s), both in world axes. Its rate is ``ḣ = A_G v̇ + Ȧ_G v`` (Pinocchio's
``computeCentroidalMapTimeVariation``), so the task's rows are eq. 10 with
``J = A_G`` and drift ``Ȧ_G v``.

Momentum is a velocity-level quantity (``h`` is the rate of no configuration
function in general: ``A_G`` is not integrable), so eq. 11 has one term: the error
is the momentum's, ``err_p = href − h``, ``err_d = 0``, and
``ḣdes = ḣref + Kp (href − h)`` — here the stiffness Kp is in 1/s and ``damping`` is
unused; ``ḣref`` is the reference's rate (a trajectory's feed-forward). The trace's
task error is ``‖href − h‖`` (kg·m/s, kg·m²/s), recorded even at weight 0 — which
shows the momentum of a run that does not regulate it.

The momentum is that of every body of the controller's model — the robot and any
free object it holds (a held box moves with the hands), about their common CoM:
what gravity and the contact forces change (``ḣ = Σ f + m g``,
``L̇ = Σ (pᵢ − c) × fᵢ``). Regulating ``L`` to zero is the classic balance
objective against fast arm motions. Events may retarget ``linear`` and
``angular`` (``set_target``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field, model_validator

from lqpscen.errors import CompileError
from lqpscen.spec.kinds import Checks, TaskKind, register_task_kind
from lqpscen.spec.models import Axes, PositionRef, TaskSpec
from lqpscen.tasks.base import FullTerm, Task
from lqpscen.tasks.references import Fixed, Reference, StackedReference
from lqpscen.tasks.targets import stacked_reference

if TYPE_CHECKING:
    from lqpscen.model.robot import Robot
    from lqpscen.spec.source import Key
    from lqpscen.tasks.context import BuildContext


class MomentumSpec(TaskSpec):
    """The centroidal momentum ``h = A_G v``: linear (kg·m/s) and/or angular about the
    CoM (kg·m²/s), world axes; ``ḣdes = ḣref + Kp (href − h)`` (Kp in 1/s)."""

    kind: Literal["momentum"] = Field(default="momentum", description="task kind")
    linear: PositionRef | None = Field(  # type: ignore[valid-type]
        None, description="linear momentum reference m·ċ (kg·m/s, world axes); omitted: free"
    )
    angular: PositionRef | None = Field(  # type: ignore[valid-type]
        None, description="angular momentum reference about the CoM (kg·m²/s, world axes)"
    )
    linear_axes: Axes = "xyz"
    angular_axes: Axes = "xyz"

    @model_validator(mode="after")
    def _something(self) -> MomentumSpec:
        if self.linear is None and self.angular is None:
            raise ValueError("a momentum task needs 'linear', 'angular' or both")
        return self


class MomentumTask(Task):
    """``h = A_G(q) v`` (6,) = [linear (kg·m/s); angular about the CoM (kg·m²/s)].

    The reference's ``value`` is ``href`` and its ``velocity`` is ``ḣref``:
    ``err_p = href − h``, ``err_d = 0``, ``acc_ref = ḣref``. Mask: the rows
    (lx, ly, lz, ax, ay, az). The centroidal terms are computed on the task's own
    Pinocchio data at the robot's last updated state, leaving the robot's untouched.
    """

    full_dim = 6
    axis_names = ("lx", "ly", "lz", "ax", "ay", "az")
    expected_shape = (6,)

    def __init__(
        self,
        name: str,
        robot: Robot,
        reference: Reference,
        *,
        kp: float,
        kd: float | None = None,
        mask: Any = None,
    ) -> None:
        self._data = robot.model.createData()
        self._zero = np.zeros(6)
        super().__init__(name, reference, kp=kp, kd=kd, mask=mask)

    def _centroidal(self, robot: Robot) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(A_G (6, nv), Ȧ_G v (6,)) at the robot's current state."""
        data = self._data
        import pinocchio as pin  # lazily: validation imports the kinds, not Pinocchio

        pin.computeCentroidalMapTimeVariation(robot.model, data, robot.q, robot.v)
        return data.Ag, data.dAg @ robot.v

    def current(self, robot: Robot) -> NDArray[np.float64]:
        """The centroidal momentum h (6,): [kg·m/s; kg·m²/s]."""
        Ag, _ = self._centroidal(robot)
        return np.asarray(Ag @ robot.v, dtype=np.float64)

    def _full(self, robot: Robot, t: float) -> FullTerm:
        ref = self._sample(t)
        Ag, drift = self._centroidal(robot)
        h = Ag @ robot.v
        return FullTerm(Ag.copy(), drift, ref.value - h, self._zero, ref.velocity)


def _check(spec: MomentumSpec, key: Key, checks: Checks) -> None:
    for field in ("linear", "angular"):
        ref = getattr(spec, field)
        if ref is not None and isinstance(getattr(ref, "target", None), str):
            checks.err(
                (*key, field, "target"),
                f"a momentum reference is a vector (kg·m/s or kg·m²/s), not a point name "
                f"('{ref.target}')",
            )


def _reference(spec: Any, current: NDArray[np.float64], t0: float, old: Any = None) -> Reference:
    return stacked_reference(spec, ("linear", "angular"), current, t0, old)


def _build(name: str, spec: MomentumSpec, ctx: BuildContext) -> MomentumTask:
    mask = [spec.linear is not None and a in spec.linear_axes for a in "xyz"]
    mask += [spec.angular is not None and a in spec.angular_axes for a in "xyz"]
    task = MomentumTask(
        name, ctx.robot, Fixed(np.zeros(6)), kp=spec.stiffness, kd=spec.damping, mask=mask
    )
    task.set_reference(_reference(spec, task.current(ctx.robot), 0.0))
    return task


def _retarget(task: MomentumTask, refs: Mapping[str, Any], ctx: BuildContext, t: float) -> None:
    old = task.reference
    if not isinstance(old, StackedReference):  # pragma: no cover - _build makes these only
        raise CompileError(f"task '{task.name}' is not a momentum task")
    task.set_reference(_reference(refs, task.current(ctx.robot), t, old))


KIND = register_task_kind(
    TaskKind(
        name="momentum",
        spec=MomentumSpec,
        build=_build,
        check=_check,
        targets={"linear": "position", "angular": "position"},
        retarget=_retarget,
    )
)
