"""The ``gaze`` task kind: an axis of a frame (a camera) pointing at a point.

Language (``kind = "gaze"``)::

    [tasks.look]
    kind = "gaze"
    frame = "head"                       # the camera frame F
    axis = [1.0, 0.0, 0.0]               # its optical axis, in F (normalised)
    point = { target = "ball" }          # m: a frame, object, object point, or [x, y, z]
    stiffness = 40

With the axis in the world ``s = R_F a`` and the unit direction from the frame's
origin to the point ``e = r / ρ`` (``r = t − p_F``, ``ρ = ‖r‖``), pointing has two
degrees of freedom: the direction ``e`` seen from the camera. The task's quantity is
that direction in the camera's image plane, two rows (dimensionless)::

    x_i = (u_i · e) / c,   c = √((1 + s · e) / 2),   i = 1, 2

with ``u_i = R_F b_i`` and ``(b_1, b_2, a)`` a fixed orthonormal basis of F.
``‖x‖ = sin θ / cos(θ/2) = 2 sin(θ/2)`` for the angle θ between ``s`` and ``e``
(≈ θ in rad; it grows monotonically up to θ = π, where ``c = 0`` and the direction
is undefined: looking straight away from the point is an error). ``x → 0`` is eq. 11
with a zero reference.

Why two rows and not the 3-vector ``g = s − e``: ``g`` is always orthogonal to
``s + e`` (``|s| = |e| = 1``), so only two of its three rows are free; eq. 11 in all
three asks ``g`` to shrink along a straight line, off the sphere ``|g + e| = 1`` on
which it moves when only the frame turns, and the QP can follow that only by
translating the frame — with the whole body, at the task's priority (the robot in
``scenarios/look.toml`` squatted and rocked on its feet to do it).

The rates, for ``w`` one of ``u_1, u_2, s`` and ``M_w = w · e``, with ``P = (I − e eᵀ)/ρ``
(``ė = P ṙ``, ``ṙ = ṫ − ṗ_F``)::

    Ṁ_w = (w × e) · ω + w · ė            J_w = (w × e)ᵀ J_ang − wᵀ P J_lin
    M̈_w = J_w v̇ + (w × e) · α + (ω × (ω × w)) · e + 2 (ω × w) · ė
          + w · (Ṗ ṙ − P a_F) + w · P ẗ,
    Ṗ = −(ė eᵀ + e ėᵀ)/ρ − (I − e eᵀ) ρ̇/ρ²,   ρ̇ = eᵀ ṙ

(``a_F``, ``α`` the frame origin's classical and angular accelerations at v̇ = 0), and
with ``N = M_{u_i}``, ``D = M_s``: ``ċ = Ḋ/(4c)``, ``c̈ = D̈/(4c) − Ḋ²/(16 c³)``,
``ẋ = (Ṅ − x ċ)/c``, ``ẍ = (N̈ − x c̈ − 2 ẋ ċ)/c``. Eq. 11: ``err_p = −x``,
``err_d = −ẋ`` (with the point's velocity ``ṫ``), and the point's acceleration ``ẗ``
(a trajectory's feed-forward; zero for an attached point) enters through ``acc_ref``.
The point may move: an attached target follows an object every step. Events may
retarget ``point`` (``set_target``).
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
    """An axis of a frame pointing at a point: the direction to the point in the
    camera's image plane, ``x = (u_1 · e, u_2 · e)/√((1 + s · e)/2)`` → 0 (two rows,
    dimensionless, ``‖x‖ = 2 sin(θ/2)`` ≈ the angle θ in rad)."""

    kind: Literal["gaze"] = Field(default="gaze", description="task kind")
    frame: str = Field(description="camera frame F whose axis points")
    axis: Vec3 = Field(
        default_factory=lambda: [1.0, 0.0, 0.0], description="the pointing axis in F (-)"
    )
    point: PositionRef = Field(  # type: ignore[valid-type]
        description="the point looked at (m, world): a frame, object or object point "
        "(followed every step) or a value"
    )


class GazeTask(Task):
    """Frame ``frame``'s ``axis`` towards the reference point (see the module
    docstring). ``current`` is the image-plane direction ``x`` (2,) towards the point
    last sampled (at build: the reference at t = 0)."""

    full_dim = 2
    axis_names = ("u1", "u2")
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
        # (b_1, b_2, a) orthonormal in F: b_1 from the F axis least aligned with a
        k = np.zeros(3)
        k[int(np.argmin(np.abs(self.axis)))] = 1.0
        b1 = np.cross(self.axis, k)
        b1 /= np.linalg.norm(b1)
        self.basis = np.column_stack((b1, np.cross(self.axis, b1), self.axis))
        super().__init__(name, reference, kp=kp, kd=kd)
        self._point = np.asarray(self.reference.sample(0.0).value, dtype=float).copy()

    @property
    def frames(self) -> tuple[str, ...]:
        return (self.frame,)

    def _direction(
        self, robot: Robot, point: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], float, Any]:
        """``W = R_F (b_1, b_2, a)`` (columns u_1, u_2, s), ``r``, ``ρ`` and the frame's
        kinematics."""
        fk = robot.frame_kinematics(self.frame)
        W = fk.pose.rotation @ self.basis
        r = point - fk.pose.translation
        rho = float(np.linalg.norm(r))
        if not rho > 1e-6:
            raise CompileError(
                f"task '{self.name}': the point looked at is at the origin of '{self.frame}'"
            )
        return W, r, rho, fk

    def _half_cos(self, m_s: float) -> float:
        """``c = √((1 + s · e)/2)``; zero when the axis points straight away."""
        c2 = 0.5 * (1.0 + m_s)
        if not c2 > 1e-12:
            raise CompileError(
                f"task '{self.name}': the axis of '{self.frame}' points straight away "
                "from the point looked at (the direction to turn is undefined)"
            )
        return float(np.sqrt(c2))

    def current(self, robot: Robot) -> NDArray[np.float64]:
        """The image-plane direction ``x`` (2,) towards the last sampled point."""
        W, r, rho, _ = self._direction(robot, self._point)
        m = W.T @ (r / rho)
        return np.asarray(m[:2] / self._half_cos(float(m[2])), dtype=np.float64)

    def _full(self, robot: Robot, t: float) -> FullTerm:
        ref = self._sample(t)
        self._point = np.asarray(ref.value, dtype=float).copy()
        W, r, rho, fk = self._direction(robot, self._point)
        e = r / rho
        eye_minus = np.eye(3) - np.outer(e, e)
        P = eye_minus / rho
        w = fk.velocity[3:]
        r_dot = ref.velocity - fk.velocity[:3]
        e_dot = P @ r_dot
        rho_dot = float(e @ r_dot)
        P_dot = -(np.outer(e_dot, e) + np.outer(e, e_dot)) / rho - eye_minus * (rho_dot / rho**2)
        alpha, a_origin = fk.drift[3:], fk.drift[:3]
        # M_w = w · e for the columns w = u_1, u_2, s of W (module docstring)
        wxe = np.cross(W.T, e)  # rows w × e
        m = W.T @ e
        m_dot = wxe @ w + W.T @ e_dot
        J_m = wxe @ fk.jacobian[3:] - (W.T @ P) @ fk.jacobian[:3]
        omega_x_w = np.cross(w, W.T)  # rows ω × w
        drift_m = (
            wxe @ alpha
            + np.cross(w, omega_x_w) @ e
            + 2.0 * (omega_x_w @ e_dot)
            + W.T @ (P_dot @ r_dot - P @ a_origin)
        )
        acc_m = W.T @ (P @ ref.acceleration)
        c = self._half_cos(float(m[2]))
        x = m[:2] / c
        c_dot = m_dot[2] / (4.0 * c)
        x_dot = (m_dot[:2] - x * c_dot) / c
        J_c = J_m[2] / (4.0 * c)
        drift_c = drift_m[2] / (4.0 * c) - m_dot[2] ** 2 / (16.0 * c**3)
        J = (J_m[:2] - np.outer(x, J_c)) / c
        drift = (drift_m[:2] - x * drift_c - 2.0 * x_dot * c_dot) / c
        acc_ref = (acc_m[:2] - x * acc_m[2] / (4.0 * c)) / c
        return FullTerm(J, drift, -x, -x_dot, acc_ref)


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
