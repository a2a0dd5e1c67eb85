"""Swing-foot trajectories: lift, travel and touch down between two foot poses.

The reference of a frame task on the swinging sole, from the lift-off pose at
``t_begin`` to the touch-down pose at ``t_end`` (duration ``T``). With
``tau = (t - t_begin) / T`` and the lift fraction ``a`` (``0 <= a < 1/2``):

- horizontal position and yaw follow a minimum-jerk blend over the middle part
  of the swing, ``sigma = (tau - a) / (1 - 2a)`` clamped to [0, 1]:
  ``xy = xy0 + (xy1 - xy0) s(sigma)``, ``yaw = yaw0 + wrap(yaw1 - yaw0) s(sigma)``,
  so the foot rises vertically for ``tau < a`` and comes down vertically for
  ``tau > 1 - a``;
- height: ``z = z0 + (z1 - z0) s(sigma) + h b(tau)`` with the bump
  ``b(tau) = 64 tau^3 (1 - tau)^3`` (``b(1/2) = 1``): on flat ground the apex is
  exactly the swing height ``h`` above the ground at mid-swing.

Position, velocity and acceleration are zero-velocity, zero-acceleration at both
ends (both profiles have double roots of their derivatives there), so a frame
task tracking this reference starts and ends at rest. Units: m, m/s, m/s^2,
rad, rad/s, rad/s^2; times in s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from lqpscen.errors import CompileError
from lqpscen.maths.rotations import rotation_z
from lqpscen.walk.pose import FloatArray, FootPose, wrap_angle
from lqpscen.walk.profiles import bump_scalar, min_jerk_scalar


@dataclass(frozen=True, eq=False)
class SwingSample:
    """A foot reference at one instant (world frame).

    ``position`` (3,) m, ``velocity`` (3,) m/s, ``acceleration`` (3,) m/s^2;
    ``yaw`` rad, ``yaw_rate`` rad/s, ``yaw_acceleration`` rad/s^2 about world z.
    """

    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    yaw: float
    yaw_rate: float
    yaw_acceleration: float

    @property
    def rotation(self) -> FloatArray:
        """3x3 world rotation of the sole frame."""
        return rotation_z(self.yaw)

    @property
    def angular_velocity(self) -> FloatArray:
        """(3,) world angular velocity (rad/s): a rotation about z only."""
        return np.array([0.0, 0.0, self.yaw_rate])

    @property
    def angular_acceleration(self) -> FloatArray:
        """(3,) world angular acceleration (rad/s^2)."""
        return np.array([0.0, 0.0, self.yaw_acceleration])

    @staticmethod
    def at_rest(pose: FootPose) -> SwingSample:
        """The reference of a foot standing still at ``pose``."""
        return SwingSample(pose.position.copy(), np.zeros(3), np.zeros(3), pose.yaw, 0.0, 0.0)


class SwingTrajectory:
    """Swing of one foot from ``start`` (at ``t_begin``) to ``end`` (at ``t_end``).

    See the module docstring for the maths. ``height`` is the apex above the
    ground on flat ground (m); ``lift_fraction`` is the fraction of the swing
    time spent rising (and, symmetrically, coming down) vertically before the
    horizontal travel starts. Outside ``[t_begin, t_end]`` the foot is at rest at
    the nearer end.
    """

    def __init__(
        self,
        start: FootPose,
        end: FootPose,
        t_begin: float,
        t_end: float,
        height: float,
        lift_fraction: float = 0.1,
    ) -> None:
        if not (math.isfinite(t_begin) and math.isfinite(t_end) and t_end > t_begin):
            raise CompileError(
                f"swing trajectory: t_end ({t_end}) must be finite and after t_begin ({t_begin})"
            )
        if not (math.isfinite(height) and height >= 0.0):
            raise CompileError(f"swing height: must be >= 0 m, got {height}")
        if not (0.0 <= lift_fraction < 0.5):
            raise CompileError(f"swing lift_fraction: must be in [0, 0.5), got {lift_fraction}")
        self.start = start
        self.end = end
        self.t_begin = float(t_begin)
        self.t_end = float(t_end)
        self.height = float(height)
        self.lift_fraction = float(lift_fraction)
        self._delta = end.position - start.position
        self._delta_yaw = wrap_angle(end.yaw - start.yaw)
        x0, y0, z0 = start.position.tolist()
        dx, dy, dz = self._delta.tolist()
        self._start_xyz: tuple[float, float, float] = (x0, y0, z0)
        self._delta_xyz: tuple[float, float, float] = (dx, dy, dz)

    @property
    def duration(self) -> float:
        """Swing time ``T`` (s)."""
        return self.t_end - self.t_begin

    @property
    def apex_time(self) -> float:
        """Instant of the apex of the bump (s), mid-swing."""
        return 0.5 * (self.t_begin + self.t_end)

    def sample(self, t: float) -> SwingSample:
        """Position, velocity, acceleration and yaw of the swing foot at ``t`` (s)."""
        v = self.values(t)
        return SwingSample(
            np.array(v.position), np.array(v.velocity), np.array(v.acceleration),
            v.yaw, v.yaw_rate, v.yaw_acceleration,
        )  # fmt: skip

    def values(self, t: float) -> SwingValues:
        """:meth:`sample` as Python floats (the walk builds its pose reference from them
        every control step; the same arithmetic, element by element)."""
        duration = self.duration
        tau = (t - self.t_begin) / duration
        travel = 1.0 - 2.0 * self.lift_fraction
        sigma = (tau - self.lift_fraction) / travel
        s, ds, d2s = min_jerk_scalar(sigma)
        b, db, d2b = bump_scalar(tau)
        t_travel = travel * duration
        vel_scale, acc_scale = 1.0 / t_travel, 1.0 / t_travel**2

        (x0, y0, z0), (dx, dy, dz) = self._start_xyz, self._delta_xyz
        dv, da = ds * vel_scale, d2s * acc_scale
        return SwingValues(
            (x0 + dx * s, y0 + dy * s, z0 + dz * s + self.height * b),
            (dx * dv, dy * dv, dz * dv + self.height * db / duration),
            (dx * da, dy * da, dz * da + self.height * d2b / duration**2),
            self.start.yaw + self._delta_yaw * s,
            self._delta_yaw * ds * vel_scale,
            self._delta_yaw * d2s * acc_scale,
        )


class SwingValues(NamedTuple):
    """A foot reference at one instant as floats (world frame): ``position`` (m),
    ``velocity`` (m/s), ``acceleration`` (m/s^2) as (x, y, z); ``yaw`` (rad),
    ``yaw_rate`` (rad/s), ``yaw_acceleration`` (rad/s^2) about world z."""

    position: tuple[float, float, float]
    velocity: tuple[float, float, float]
    acceleration: tuple[float, float, float]
    yaw: float
    yaw_rate: float
    yaw_acceleration: float
