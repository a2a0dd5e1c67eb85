"""The ``gaze`` task kind: an axis of a frame (a camera) pointing at a point.

Language (``kind = "gaze"``)::

    [tasks.look]
    kind = "gaze"
    frame = "head"                       # the camera frame F
    axis = [1.0, 0.0, 0.0]               # its optical axis, in F (normalised)
    point = { target = "ball" }          # m: a frame, object, object point, or [x, y, z]
    stiffness = 40

With the axis in the world ``s = R_F a`` and the unit direction from the frame's
origin to the point ``e = r / ρ`` (``r = t − p_F``, ``ρ = ‖r‖``), the task drives
the mismatch ``g = s − e`` (3 rows, world axes, rank 2: dimensionless, ``‖g‖ ≈ θ``
the angle between them) to zero. Its rates, with ``P = (I − e eᵀ) / ρ``::

    ṡ = ω × s,  ė = P ṙ,  ṙ = ṫ − ṗ_F
    J = −[s]× J_ang + P J_lin
    J̇v = α × s + ω × (ω × s) − Ṗ ṙ + P a_F,   Ṗ = −(ė eᵀ + e ėᵀ)/ρ − (I − e eᵀ) ρ̇/ρ²,
    ρ̇ = eᵀ ṙ

(``a_F``, ``α`` the frame origin's classical and angular accelerations at v̇ = 0).
Eq. 11 with a zero reference: ``err_p = −g``, ``err_d = −ġ = −(J v − P ṫ)``, and the
point's acceleration ``ẗ`` (a trajectory's feed-forward; zero for an attached point)
enters as ``acc_ref = P ẗ``. The point may move: an attached target follows an
object every step. Events may retarget ``point`` (``set_target``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import Field

from lqpscen.errors import CompileError
from lqpscen.spec.kinds import Checks, TaskKind, register_task_kind
from lqpscen.spec.models import PositionRef, TaskSpec, Vec3
from lqpscen.tasks.base import FullTerm, Task
from lqpscen.tasks.references import Reference
from lqpscen.tasks.targets import vector_reference

if TYPE_CHECKING:
    from lqpscen.model.robot import Robot
    from lqpscen.spec.source import Key
    from lqpscen.tasks.context import BuildContext


class GazeSpec(TaskSpec):
    """An axis of a frame pointing at a point: ``g = R_F a − (t − p_F)/‖t − p_F‖`` → 0
    (dimensionless, ≈ the angle in rad)."""

    kind: Literal["gaze"] = Field(default="gaze", description="task kind")
    frame: str = Field(description="camera frame F whose axis points")
    axis: Vec3 = Field(
        default_factory=lambda: [1.0, 0.0, 0.0], description="the pointing axis in F (-)"
    )
    point: PositionRef = Field(  # type: ignore[valid-type]
        description="the point looked at (m, world): a frame, object or object point "
        "(followed every step) or a value"
    )


def _skew(r: NDArray[np.float64]) -> NDArray[np.float64]:
    import pinocchio as pin  # lazily: validation imports the kinds, not Pinocchio

    return np.asarray(pin.skew(r), dtype=np.float64)


class GazeTask(Task):
    """Frame ``frame``'s ``axis`` towards the reference point (see the module
    docstring). ``current`` is the mismatch ``g`` (3,) towards the point last sampled
    (at build: the reference at t = 0)."""

    full_dim = 3
    axis_names = ("x", "y", "z")
    expected_shape = (3,)

    def __init__(
        self,
        name: str,
        robot: Robot,
        reference: Reference,
        *,
        frame: str,
        axis: ArrayLike = (1.0, 0.0, 0.0),
        kp: float,
        kd: float | None = None,
    ) -> None:
        robot.frame_id(frame)
        a = np.asarray(axis, dtype=float).reshape(3)
        a = a / max(float(np.abs(a).max()), 1e-300)  # scaled first: no overflow in the norm
        norm = float(np.linalg.norm(a))
        if not norm > 1e-9 or float(np.abs(np.asarray(axis, dtype=float)).max()) < 1e-9:
            raise CompileError(f"task '{name}': the gaze axis must be a non-zero vector")
        self.frame = frame
        self.axis = a / norm
        super().__init__(name, reference, kp=kp, kd=kd)
        self._point = np.asarray(self.reference.sample(0.0).value, dtype=float).copy()

    @property
    def frames(self) -> tuple[str, ...]:
        return (self.frame,)

    def _direction(
        self, robot: Robot, point: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], float, Any]:
        fk = robot.frame_kinematics(self.frame)
        s = fk.pose.rotation @ self.axis
        r = point - fk.pose.translation
        rho = float(np.linalg.norm(r))
        if not rho > 1e-6:
            raise CompileError(
                f"task '{self.name}': the point looked at is at the origin of '{self.frame}'"
            )
        return s, r, rho, fk

    def current(self, robot: Robot) -> NDArray[np.float64]:
        """The mismatch ``g = s − e`` (3,) towards the last sampled point."""
        s, r, rho, _ = self._direction(robot, self._point)
        return np.asarray(s - r / rho, dtype=np.float64)

    def _full(self, robot: Robot, t: float) -> FullTerm:
        ref = self._sample(t)
        self._point = np.asarray(ref.value, dtype=float).copy()
        s, r, rho, fk = self._direction(robot, self._point)
        e = r / rho
        eye_minus = np.eye(3) - np.outer(e, e)
        P = eye_minus / rho
        w = fk.velocity[3:]
        r_dot = ref.velocity - fk.velocity[:3]
        e_dot = P @ r_dot
        rho_dot = float(e @ r_dot)
        P_dot = -(np.outer(e_dot, e) + np.outer(e, e_dot)) / rho - eye_minus * (rho_dot / rho**2)
        J = -_skew(s) @ fk.jacobian[3:] + P @ fk.jacobian[:3]
        alpha, a_origin = fk.drift[3:], fk.drift[:3]
        W = _skew(w)
        ws = W @ s  # ω × s (np.cross costs several µs on 3-vectors)
        drift = _skew(alpha) @ s + W @ ws - P_dot @ r_dot + P @ a_origin
        g = s - e
        g_dot = ws - e_dot
        return FullTerm(J, drift, -g, -g_dot, P @ ref.acceleration)


def _check(spec: GazeSpec, key: Key, checks: Checks) -> None:
    checks.frame((*key, "frame"), spec.frame)
    if not float(np.max(np.abs(spec.axis))) > 1e-9:
        checks.err((*key, "axis"), "the gaze axis must be a non-zero vector")


def _build(name: str, spec: GazeSpec, ctx: BuildContext) -> GazeTask:
    p0 = ctx.robot.frame_pose(spec.frame).translation.copy()
    ref = vector_reference(spec.point, current=p0, t0=0.0, resolve=ctx.point)
    return GazeTask(
        name,
        ctx.robot,
        ref,
        frame=spec.frame,
        axis=spec.axis,
        kp=spec.stiffness,
        kd=spec.damping,
    )


def _retarget(task: GazeTask, refs: Mapping[str, Any], ctx: BuildContext, t: float) -> None:
    task.set_reference(
        vector_reference(refs["point"], current=task._point.copy(), t0=t, resolve=ctx.point)
    )


KIND = register_task_kind(
    TaskKind(
        name="gaze",
        spec=GazeSpec,
        build=_build,
        check=_check,
        targets={"point": "position"},
        retarget=_retarget,
    )
)
