"""References of tasks: value, velocity and acceleration at time t.

A reference is sampled once per control step by its task (``sample(t)``) and
gives ``RefSample(value, velocity, acceleration)``:

- vector references (joint angles in rad, positions in m): three (n,) arrays,
  ``velocity = d value/dt`` and ``acceleration = d² value/dt²``;
- rotation references (frame orientations): ``value`` is a rotation matrix
  (3, 3) (world ← frame), ``velocity`` the angular velocity ω (rad/s) and
  ``acceleration`` the angular acceleration ω̇ (rad/s²), both in world axes,
  so that ``Ṙ = [ω]× R``.

Time scalings (``profile``) map τ = (t − t0)/T ∈ [0, 1] to s ∈ [0, 1]:
``linear`` s = τ; ``min_jerk`` s = 10τ³ − 15τ⁴ + 6τ⁵ (Flash & Hogan 1985:
zero velocity and acceleration at both ends). Before t0 a trajectory holds its
start, after t0 + T its target.

A ``min_jerk`` trajectory may also start *moving*: from the state (x0, v0, a0) of the
reference it replaces (an event's retarget, docs/architecture.md), so that the
reference — and with it the task error and eq. 11's desired acceleration — stays
continuous to second order at the restart. It is then the quintic that minimises the
jerk ∫ x⃛² dt between those start conditions and rest at the target (the Euler-Lagrange
equation x⁽⁶⁾ = 0, Flash & Hogan 1985), in normalised time τ = (t − t0)/T:

    x(τ) = x0 + s(τ) (x1 − x0) + T v0 H1(τ) + T² a0 H2(τ),
    H1(τ) = τ − 6τ³ + 8τ⁴ − 3τ⁵,          (H1, H1', H1'') = (0, 1, 0) at 0, 0 at 1;
    H2(τ) = (τ² − 3τ³ + 3τ⁴ − τ⁵)/2,      (H2, H2', H2'') = (0, 0, 1) at 0, 0 at 1;

with ẋ = dx/dτ / T and ẍ = d²x/dτ² / T². With v0 = a0 = 0 it is the plain min-jerk
move. A ``linear`` move keeps x0 only (its velocity steps at both ends anyway).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lqpscen.errors import CompileError

if TYPE_CHECKING:
    pass

PROFILES = ("min_jerk", "linear")
WAYPOINT_PROFILES = ("spline", "min_jerk", "linear")


class RefSample(NamedTuple):
    """A reference at one instant: value, its first and second time derivatives."""

    value: NDArray[np.float64]
    velocity: NDArray[np.float64]
    acceleration: NDArray[np.float64]


@runtime_checkable
class Reference(Protocol):
    """Anything with ``sample(t) -> RefSample``; ``shape`` is the value's shape
    ((n,) for vectors, (3, 3) for rotations) or None when only known by sampling."""

    @property
    def shape(self) -> tuple[int, ...] | None: ...

    def sample(self, t: float) -> RefSample: ...


def time_scaling(profile: str, tau: float, duration: float) -> tuple[float, float, float]:
    """(s, ds/dt, d²s/dt²) of ``profile`` at normalised time τ (clipped to [0, 1])."""
    if duration <= 0.0:
        return (1.0 if tau >= 0.0 else 0.0), 0.0, 0.0
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    if profile == "min_jerk":
        t2, t3 = tau * tau, tau * tau * tau
        s = t3 * (10.0 - 15.0 * tau + 6.0 * t2)
        ds = 30.0 * t2 * (1.0 - tau) ** 2 / duration
        dds = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2) / duration**2
        return s, ds, dds
    if profile == "linear":
        return tau, 1.0 / duration, 0.0
    raise CompileError(f"unknown trajectory profile '{profile}' (choices: {', '.join(PROFILES)})")


def start_terms(tau: float) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """The quintic Hermite functions that carry a start velocity and acceleration
    (module docstring): ``((H1, H1', H1''), (H2, H2', H2''))`` at τ ∈ [0, 1] (derivatives
    in τ; τ is clipped to that interval)."""
    tau = min(max(tau, 0.0), 1.0)
    t2, t3, t4 = tau * tau, tau**3, tau**4
    h1 = (
        tau - 6.0 * t3 + 8.0 * t4 - 3.0 * tau**5,
        1.0 - 18.0 * t2 + 32.0 * t3 - 15.0 * t4,
        -36.0 * tau + 96.0 * t2 - 60.0 * t3,
    )
    h2 = (
        0.5 * (t2 - 3.0 * t3 + 3.0 * t4 - tau**5),
        0.5 * (2.0 * tau - 9.0 * t2 + 12.0 * t3 - 5.0 * t4),
        0.5 * (2.0 - 18.0 * tau + 36.0 * t2 - 20.0 * t3),
    )
    return h1, h2


def _check_profile(profile: str, choices: Sequence[str]) -> None:
    if profile not in choices:
        raise CompileError(
            f"unknown trajectory profile '{profile}' (choices: {', '.join(choices)})"
        )


def _vector(x: ArrayLike, what: str) -> NDArray[np.float64]:
    a = np.array(x, dtype=float)
    if a.ndim != 1 or not np.all(np.isfinite(a)):
        raise CompileError(f"{what} must be a finite vector, got {a.tolist()}")
    a.setflags(write=False)
    return a


def _rotation(R: ArrayLike, what: str) -> NDArray[np.float64]:
    a = np.array(R, dtype=float)
    if a.shape != (3, 3) or not np.all(np.isfinite(a)):
        raise CompileError(f"{what} must be a finite 3x3 rotation matrix, got shape {a.shape}")
    if np.abs(a.T @ a - np.eye(3)).max() > 1e-6 or np.linalg.det(a) < 0:
        raise CompileError(f"{what} is not a rotation matrix (RᵀR ≠ I or det < 0)")
    a.setflags(write=False)
    return a


def _frozen(sample: RefSample) -> RefSample:
    """``sample`` with its arrays made read-only (a sample shared by several steps)."""
    for a in sample:
        a.setflags(write=False)
    return sample


class _Move:
    """The timing shared by :class:`Trajectory` and :class:`RotationTrajectory`: a move
    starting at ``t0`` (s) and lasting ``duration`` (s, >= 0; 0 steps at t0) with the
    profile's time scaling s(t)."""

    t0: float
    duration: float
    profile: str

    def _set_timing(self, t0: float, duration: float, profile: str) -> None:
        if duration < 0 or not np.isfinite(duration):
            raise CompileError(f"trajectory duration must be >= 0 s, got {duration}")
        self.t0, self.duration, self.profile = float(t0), float(duration), profile

    def _scaling(self, t: float) -> tuple[float, float, float]:
        """(s, ṡ (1/s), s̈ (1/s²)) at time t."""
        tau = (t - self.t0) / self.duration if self.duration > 0 else t - self.t0
        return time_scaling(self.profile, tau, self.duration)


# ---------------------------------------------------------------------- vector references
class Fixed:
    """A constant vector reference: value ``value``, zero velocity and acceleration."""

    def __init__(self, value: ArrayLike) -> None:
        v = _vector(value, "fixed reference")
        z = np.zeros_like(v)
        z.setflags(write=False)
        self._sample = RefSample(v, z, z)

    @property
    def shape(self) -> tuple[int, ...]:
        return self._sample.value.shape

    def sample(self, t: float) -> RefSample:
        return self._sample


class Trajectory(_Move):
    """From ``start`` to ``target`` (vectors) between t0 and t0 + duration (s).

    ``x(t) = x0 + s(t) (x1 − x0)``, ``ẋ = ṡ (x1 − x0)``, ``ẍ = s̈ (x1 − x0)``
    with the profile's time scaling s (module docstring). A ``min_jerk`` move of a
    positive duration may start moving, with ``start_velocity`` v0 (unit/s) and
    ``start_acceleration`` a0 (unit/s²): the quintic of the module docstring, equal to
    (x0, v0, a0) at t0 and at rest at the target at t0 + duration.
    """

    def __init__(
        self,
        start: ArrayLike,
        target: ArrayLike,
        t0: float,
        duration: float,
        profile: str = "min_jerk",
        *,
        start_velocity: ArrayLike | None = None,
        start_acceleration: ArrayLike | None = None,
    ) -> None:
        _check_profile(profile, PROFILES)
        self.start = _vector(start, "trajectory start")
        self.target = _vector(target, "trajectory target")
        if self.start.shape != self.target.shape:
            raise CompileError(
                f"trajectory start and target differ in size: {self.start.size} vs {self.target.size}"
            )
        self._set_timing(t0, duration, profile)
        self._delta = self.target - self.start
        #: T v0 and T² a0 (units of the value), or None: a move that starts at rest
        self._moving: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        if profile == "min_jerk" and self.duration > 0.0:
            v0 = self._start_rate(start_velocity, "start velocity")
            a0 = self._start_rate(start_acceleration, "start acceleration")
            if np.any(v0 != 0.0) or np.any(a0 != 0.0):
                self._moving = (self.duration * v0, self.duration**2 * a0)
        #: the samples held before t0 (s = 0) and after the end (s = 1), computed once
        self._held: dict[tuple[float, float, float], RefSample] = {}

    def _start_rate(self, rate: ArrayLike | None, what: str) -> NDArray[np.float64]:
        if rate is None:
            return np.zeros_like(self.start)
        r = _vector(rate, f"trajectory {what}")
        if r.shape != self.start.shape:
            raise CompileError(f"trajectory {what} has size {r.size}, the start {self.start.size}")
        return r

    @property
    def shape(self) -> tuple[int, ...]:
        return self.start.shape

    def _at(self, s: float, ds: float, dds: float) -> RefSample:
        return RefSample(self.start + s * self._delta, ds * self._delta, dds * self._delta)

    def sample(self, t: float) -> RefSample:
        scaling = self._scaling(t)
        if self._moving is not None and 0.0 <= t - self.t0 < self.duration:
            tv, ta = self._moving
            T = self.duration
            (h1, d1, dd1), (h2, d2, dd2) = start_terms((t - self.t0) / T)
            x, v, a = self._at(*scaling)
            return RefSample(
                x + h1 * tv + h2 * ta,
                v + (d1 * tv + d2 * ta) / T,
                a + (dd1 * tv + dd2 * ta) / T**2,
            )
        if scaling[1] == 0.0 and scaling[2] == 0.0:
            # at rest at one end (before t0 or after t0 + duration): the same sample at
            # every step, computed the first time (read-only: it is shared)
            held = self._held.get(scaling)
            if held is None:
                held = self._held[scaling] = _frozen(self._at(*scaling))
            return held
        return self._at(*scaling)


class Waypoints:
    """Smooth vector reference through ``values[i]`` at ``times[i]`` (s, increasing).

    Profiles: ``spline`` — a clamped cubic spline (C², zero velocity at the
    first and last waypoint, passes the inner ones without stopping);
    ``min_jerk`` — a minimum-jerk segment between consecutive waypoints (C²,
    at rest at every waypoint); ``linear`` — straight segments (C⁰ only: the
    velocity steps at inner waypoints). The first value is held before the
    first time, the last after the last time.
    """

    def __init__(
        self,
        times: Sequence[float],
        values: Sequence[ArrayLike],
        profile: str = "spline",
    ) -> None:
        _check_profile(profile, WAYPOINT_PROFILES)
        self.times = np.array(times, dtype=float)
        vals = [_vector(v, f"waypoint {i}") for i, v in enumerate(values)]
        if len(vals) != len(self.times) or len(vals) < 2:
            raise CompileError(
                f"waypoints need at least 2 times and as many values, got {len(self.times)} "
                f"times and {len(vals)} values"
            )
        if len({v.shape for v in vals}) != 1:
            raise CompileError("waypoint values differ in size")
        if not np.all(np.diff(self.times) > 0):
            raise CompileError(f"waypoint times must increase strictly, got {self.times.tolist()}")
        self.values = np.array(vals)
        self.profile = profile
        self._spline = None
        if profile == "spline":
            # imported here: scipy.interpolate costs ~0.3 s, more than the rest of validate
            from scipy.interpolate import CubicSpline

            self._spline = CubicSpline(self.times, self.values, bc_type="clamped", axis=0)
        self._zero = np.zeros(self.values.shape[1])
        # held before the first and after the last waypoint (read-only: shared by the steps)
        self._first = _frozen(RefSample(self.values[0].copy(), self._zero, self._zero))
        self._last = _frozen(RefSample(self.values[-1].copy(), self._zero, self._zero))

    @property
    def shape(self) -> tuple[int, ...]:
        return (self.values.shape[1],)

    def sample(self, t: float) -> RefSample:
        if t <= self.times[0]:
            return self._first
        if t >= self.times[-1]:
            return self._last
        if self._spline is not None:
            sp = self._spline
            return RefSample(sp(t), sp(t, 1), sp(t, 2))
        i = int(np.searchsorted(self.times, t, side="right")) - 1
        t0, T = self.times[i], self.times[i + 1] - self.times[i]
        s, ds, dds = time_scaling(self.profile, (t - t0) / T, T)
        delta = self.values[i + 1] - self.values[i]
        return RefSample(self.values[i] + s * delta, ds * delta, dds * delta)


class Attached:
    """A reference computed each step by ``fn(t) -> RefSample`` (e.g. a point on
    another frame or on a world object). ``shape`` may be given for checks."""

    def __init__(
        self, fn: Callable[[float], RefSample], shape: tuple[int, ...] | None = None
    ) -> None:
        self.fn = fn
        self._shape = shape

    @property
    def shape(self) -> tuple[int, ...] | None:
        return self._shape

    def sample(self, t: float) -> RefSample:
        return self.fn(t)


# ---------------------------------------------------------------------- rotation references
class FixedRotation:
    """A constant orientation ``R`` (3, 3); zero angular velocity and acceleration."""

    def __init__(self, rotation: ArrayLike) -> None:
        R = _rotation(rotation, "fixed orientation reference")
        z = np.zeros(3)
        z.setflags(write=False)
        self._sample = RefSample(R, z, z)

    @property
    def shape(self) -> tuple[int, ...]:
        return (3, 3)

    def sample(self, t: float) -> RefSample:
        return self._sample


class RotationTrajectory(_Move):
    """SLERP from ``start`` to ``target`` (rotation matrices) with a time scaling.

    ``R(t) = R0 exp(s(t) u)`` with ``u = log(R0ᵀ R1)`` (rad, the shortest
    rotation). Since ``exp(s u) u = u``, the world angular velocity is
    ``ω = ṡ R0 u`` and the angular acceleration ``ω̇ = s̈ R0 u``.
    """

    def __init__(
        self,
        start: ArrayLike,
        target: ArrayLike,
        t0: float,
        duration: float,
        profile: str = "min_jerk",
    ) -> None:
        _check_profile(profile, PROFILES)
        self.start = _rotation(start, "orientation trajectory start")
        self.target = _rotation(target, "orientation trajectory target")
        self._set_timing(t0, duration, profile)
        import pinocchio as pin  # lazily: validation imports the kinds, not Pinocchio

        self._u = pin.log3(self.start.T @ self.target)
        self._axis_world = self.start @ self._u

    @property
    def shape(self) -> tuple[int, ...]:
        return (3, 3)

    def sample(self, t: float) -> RefSample:
        s, ds, dds = self._scaling(t)
        import pinocchio as pin  # lazily: validation imports the kinds, not Pinocchio

        R = self.start @ pin.exp3(s * self._u)
        return RefSample(R, ds * self._axis_world, dds * self._axis_world)


class RotationWaypoints:
    """Orientations ``rotations[i]`` at ``times[i]``: a SLERP segment between
    consecutive ones with the profile's time scaling (``min_jerk``: C², at
    rest at every waypoint; ``linear``: constant ω per segment, C⁰)."""

    def __init__(
        self,
        times: Sequence[float],
        rotations: Sequence[ArrayLike],
        profile: str = "min_jerk",
    ) -> None:
        _check_profile(profile, PROFILES)
        self.times = np.array(times, dtype=float)
        if len(rotations) != len(self.times) or len(rotations) < 2:
            raise CompileError("orientation waypoints need at least 2 times and as many rotations")
        if not np.all(np.diff(self.times) > 0):
            raise CompileError(f"waypoint times must increase strictly, got {self.times.tolist()}")
        self._segments = [
            RotationTrajectory(r0, r1, t0, t1 - t0, profile)
            for r0, r1, t0, t1 in zip(
                rotations[:-1], rotations[1:], self.times[:-1], self.times[1:], strict=True
            )
        ]

    @property
    def shape(self) -> tuple[int, ...]:
        return (3, 3)

    def sample(self, t: float) -> RefSample:
        i = int(
            np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self._segments) - 1)
        )
        return self._segments[i].sample(t)


class StackedReference:
    """Two (3,) references as one (6,) reference: ``[a; b]``."""

    def __init__(self, a: Reference, b: Reference) -> None:
        self.a, self.b = a, b
        self._last: tuple[RefSample, RefSample, RefSample] | None = None

    @property
    def shape(self) -> tuple[int, ...]:
        return (6,)

    def sample(self, t: float) -> RefSample:
        a, b = self.a.sample(t), self.b.sample(t)
        last = self._last
        if last is not None and last[0] is a and last[1] is b:
            # both parts gave the very samples of the last call (held ones: fixed
            # references, trajectories at rest), so the stack is the same too
            return last[2]
        out = _frozen(
            RefSample(
                np.concatenate((a.value, b.value)),
                np.concatenate((a.velocity, b.velocity)),
                np.concatenate((a.acceleration, b.acceleration)),
            )
        )
        self._last = (a, b, out)
        return out
