"""The ``cop`` task kind: a contact's centre of pressure, in the force variables.

Language (``kind = "cop"``)::

    [tasks.left_cop]
    kind = "cop"
    contact = "left_foot"                  # a contact of the scenario
    frame = "l_sole"                       # the sole frame S; omitted: the contact's frame
    position = { target = [0.02, 0.0, 0.0] }   # m, x and y in S (z is not controlled)
    weight = 1e-3

The contact's k points ``pᵢ`` (S's coordinates, read at the current state) carry the
forces ``fᵢ`` (N, world axes: the QP's force block ``f/<contact>``). Their normal
components along S's z axis are ``fᵢ,n = z_Sᵀ fᵢ``, and the centre of pressure on the
plane of the points is ``c = Σ pᵢ fᵢ,n / Σ fᵢ,n`` (x, y in S). ``c = c_ref`` is the
same as the two rows, linear in the forces::

    Σᵢ (pᵢ,a − c_ref,a) z_Sᵀ fᵢ = 0,   a ∈ {x, y}      (N·m)

so the task's space is the force variables (``TaskTerm.block = "f/<contact>"``), J
(2 × 3k) holds ``(pᵢ,a − c_ref,a) z_Sᵀ`` and its desired value is 0: the residual is
the moment of the normal forces about the reference point, weighted by ``weight``.
There is no state between the forces and the CoP, so eq. 11 has nothing to damp:
the reference (a trajectory of c_ref, m) is met as closely as the weights allow at
every step; ``stiffness`` and ``damping`` are unused. ``err_p`` / ``err_d`` are
zero (the forces are known only after the solve: the trace's contact forces give
the achieved CoP). While the contact is inactive the rows are void. Events may
retarget ``position`` (``set_target``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from lqpscen.spec.kinds import Checks, TaskKind, register_task_kind
from lqpscen.spec.models import PositionRef, TaskSpec
from lqpscen.tasks.base import FullTerm, Task
from lqpscen.tasks.checks import point_force_contact
from lqpscen.tasks.references import Fixed, Reference
from lqpscen.tasks.targets import vector_reference

if TYPE_CHECKING:
    from lqpscen.model.robot import Robot
    from lqpscen.spec.source import Key
    from lqpscen.tasks.context import BuildContext


class CopSpec(TaskSpec):
    """A contact's centre of pressure (m, x and y in its sole frame), rows linear in the
    contact forces: ``Σ (pᵢ − c_ref) fᵢ,n = 0`` (N·m)."""

    kind: Literal["cop"] = Field(default="cop", description="task kind")
    contact: str = Field(description="the contact whose forces are controlled")
    frame: str | None = Field(
        None, description="sole frame S (its z axis is the normal); omitted: the contact's frame"
    )
    position: PositionRef | None = Field(  # type: ignore[valid-type]
        None, description="CoP reference [x, y, 0] in S (m); omitted: the points' centre"
    )


class CopTask(Task):
    """The CoP rows over the contact's force block (module docstring).

    ``contact`` names the block ``f/<contact>``; ``body_frame`` / ``points`` (k, 3) are
    the contact's points in their frame, ``frame`` the sole frame S."""

    full_dim = 2
    axis_names = ("x", "y")
    expected_shape = (3,)

    def __init__(
        self,
        name: str,
        robot: Robot,
        reference: Reference,
        *,
        contact: str,
        body_frame: str,
        points: NDArray[np.float64],
        frame: str | None = None,
        kp: float = 0.0,
        kd: float | None = None,
    ) -> None:
        robot.frame_id(body_frame)
        self.frame = frame or body_frame
        robot.frame_id(self.frame)
        self.contact, self.body_frame = contact, body_frame
        self.points = np.asarray(points, dtype=float).reshape(-1, 3)
        self.block = f"f/{contact}"
        self._zero = np.zeros(2)
        super().__init__(name, reference, kp=kp, kd=kd)

    @property
    def frames(self) -> tuple[str, ...]:
        return (self.frame,)

    def sole_points(self, robot: Robot) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The points in S's coordinates (k, 3) and S's z axis in the world (3,)."""
        body, sole = robot.frame_pose(self.body_frame), robot.frame_pose(self.frame)
        world = self.points @ body.rotation.T + body.translation
        local = (world - sole.translation) @ sole.rotation
        return local, sole.rotation[:, 2].copy()

    def current(self, robot: Robot) -> NDArray[np.float64]:
        """The points' centre in S (3,): the CoP under equal normal forces."""
        local, _ = self.sole_points(robot)
        return np.asarray(local.mean(axis=0), dtype=np.float64)

    def rows(self, robot: Robot, c_ref: NDArray[np.float64]) -> NDArray[np.float64]:
        """J (2 × 3k): row a holds ``(pᵢ,a − c_ref,a) z_Sᵀ`` for each point i."""
        local, z = self.sole_points(robot)
        lever = local[:, :2] - np.asarray(c_ref, dtype=float)[:2]  # (k, 2)
        return np.asarray(np.einsum("ka,j->akj", lever, z).reshape(2, -1), dtype=np.float64)

    def _full(self, robot: Robot, t: float) -> FullTerm:
        ref = self._sample(t)
        zero = self._zero
        return FullTerm(self.rows(robot, ref.value), zero, zero, zero, zero, self.block)


def _check(spec: CopSpec, key: Key, checks: Checks) -> None:
    point_force_contact(key, spec.contact, checks)
    if spec.frame is not None:
        checks.frame((*key, "frame"), spec.frame)
    target = getattr(spec.position, "target", None)
    if isinstance(target, str) and target != "initial":
        checks.err(
            (*key, "position", "target"),
            f"a CoP target is [x, y, 0] in the sole frame (m), not a point name ('{target}')",
        )


def _build(name: str, spec: CopSpec, ctx: BuildContext) -> CopTask:
    cps = ctx.contacts[spec.contact]
    task = CopTask(
        name,
        ctx.robot,
        Fixed(np.zeros(3)),
        contact=spec.contact,
        body_frame=cps.frame,
        points=cps.points,
        frame=spec.frame,
        kp=spec.stiffness,
        kd=spec.damping,
    )
    if spec.position is not None:
        c0 = task.current(ctx.robot)
        task.set_reference(vector_reference(spec.position, current=c0, t0=0.0))
    else:
        task.set_reference(Fixed(task.current(ctx.robot)))
    return task


def _retarget(task: CopTask, refs: Mapping[str, Any], ctx: BuildContext, t: float) -> None:
    c_now = task.reference.sample(t).value
    task.set_reference(vector_reference(refs["position"], current=np.asarray(c_now), t0=t))


KIND = register_task_kind(
    TaskKind(
        name="cop",
        spec=CopSpec,
        build=_build,
        check=_check,
        targets={"position": "position"},
        retarget=_retarget,
    )
)
