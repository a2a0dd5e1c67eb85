"""Footstep plans and their timeline: who supports, who swings, where the ZMP goes.

A plan starts from the two initial foot poses and a list of footsteps (given, or
made by :meth:`FootstepPlan.generate`). Its timeline is a sequence of phases,
each a half-open interval ``[t_begin, t_end)``:

    hold      (-inf, start_time)     both feet down, ZMP at the centre of the feet
    initial   double support         ZMP shifts from the centre to the first stance foot
    single_i  single support         step i's foot swings, the other foot carries all
    double_i  double support         ZMP shifts to the foot that just landed
    final     double support         after the last step, ZMP back to the centre
    settle    double support         ZMP held at the centre, the CoM comes to rest
    hold      [end_time, inf)        standing

Load shares. Each foot on the ground carries a share ``w_f`` of the vertical
load, ``sum_f w_f = 1``, interpolated within a phase with the plan's profile
(linear, minimum-jerk, or even with smooth ends: :mod:`lqpscen.walk.profiles`) from
its value at the phase start to its value at the phase end. The ZMP reference is
the share-weighted mean of the feet's ZMP points, ``p_ref(t) = sum_f w_f(t) p_f``,
so it sits at the stance foot in single support and moves smoothly between feet in
double support; the shares are also what the controller should use to ramp the
contact force weights, so forces shift with the ZMP. A foot's ZMP point is its sole
frame origin plus ``zmp_offset`` (x forward, y towards the inside of the gait, m).

Units: m, rad, s. Every instant in the timeline is exact (no sampling); sample
with :meth:`FootstepPlan.zmp_reference`.
"""

from __future__ import annotations

import bisect
import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from lqpscen.errors import CompileError
from lqpscen.walk.pose import (
    FEET,
    FloatArray,
    Foot,
    FootPose,
    as_vector,
    check_foot,
    other_foot,
)
from lqpscen.walk.profiles import (
    EVEN_BLEND,
    Profile,
    check_blend,
    check_profile,
    progress,
    progress_scalar,
)
from lqpscen.walk.support import Footprint, convex_hull
from lqpscen.walk.swing import SwingSample, SwingTrajectory

PhaseKind = Literal["double", "single"]
PhaseLabel = Literal["hold", "initial", "single", "double", "final", "settle"]
SwitchKind = Literal["lift_off", "touch_down"]


def _check_duration(value: float, what: str, *, allow_zero: bool = False) -> float:
    ok = math.isfinite(value) and (value >= 0.0 if allow_zero else value > 0.0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise CompileError(f"{what}: must be a finite duration {bound} s, got {value}")
    return float(value)


def _tick(t: float) -> float:
    """Round a phase boundary to 1e-12 s, so sums of durations land on the instants one
    writes (0.6 + 0.2 * 11 is 2.8, not 2.8000000000000003) and a control clock at
    ``k * dt`` sees each switch at the step one expects."""
    return round(t, 12)


@dataclass(frozen=True, eq=False)
class Footstep:
    """One footstep: ``foot`` lands at ``position`` with ``yaw`` (world frame).

    ``position`` is (x, y) or (x, y, z) in m; without z the foot lands at the
    height it lifted off from (flat ground). ``single_support`` (s) is this
    step's swing time, ``double_support`` (s) the double support after its
    touch-down, ``swing_height`` (m) its apex; ``None`` takes the plan's value.
    """

    foot: Foot
    position: ArrayLike
    yaw: float = 0.0
    single_support: float | None = None
    double_support: float | None = None
    swing_height: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "foot", check_foot(self.foot, "footstep foot"))
        object.__setattr__(self, "position", as_vector(self.position, (2, 3), "footstep position"))
        if not math.isfinite(self.yaw):
            raise CompileError(f"footstep yaw: must be finite, got {self.yaw}")

    def landing_pose(self, lift_off: FootPose) -> FootPose:
        """The pose the foot lands in, taking z from ``lift_off`` if none was given."""
        xyz = np.asarray(self.position, dtype=float)
        if xyz.size == 2:
            xyz = np.array([xyz[0], xyz[1], lift_off.position[2]])
        return FootPose(xyz, float(self.yaw))


@dataclass(frozen=True, eq=False)
class Phase:
    """One interval ``[t_begin, t_end)`` of the timeline.

    ``poses`` holds the pose of both feet during the phase (for the swing foot,
    its lift-off pose); ``share_begin`` / ``share_end`` the load shares at the
    ends; ``swing`` the swing trajectory in single support. ``step_index`` is
    the index of the step being made (single) or just made (double, final),
    else ``None``.
    """

    kind: PhaseKind
    label: PhaseLabel
    t_begin: float
    t_end: float
    poses: Mapping[Foot, FootPose]
    share_begin: Mapping[Foot, float]
    share_end: Mapping[Foot, float]
    swing_foot: Foot | None = None
    swing: SwingTrajectory | None = None
    step_index: int | None = None

    @functools.cached_property
    def support_feet(self) -> tuple[Foot, ...]:
        """Feet in contact with the ground during the phase."""
        return tuple(f for f in FEET if f != self.swing_foot)

    @property
    def duration(self) -> float:
        """Length of the phase (s); ``inf`` for the two hold phases."""
        return self.t_end - self.t_begin


@dataclass(frozen=True)
class ContactSwitch:
    """A foot leaves the ground (``lift_off``) or lands (``touch_down``) at ``time`` (s)."""

    time: float
    foot: Foot
    kind: SwitchKind
    step_index: int


@dataclass(frozen=True, eq=False)
class SwingPhase:
    """What swings at an instant: ``foot`` from ``start`` to ``end``, ``phase`` in [0, 1]."""

    foot: Foot
    start: FootPose
    end: FootPose
    t_begin: float
    t_end: float
    phase: float
    trajectory: SwingTrajectory
    step_index: int


class FootstepPlan:
    """A footstep plan and its timeline (see the module docstring).

    ``left``/``right``: the initial sole poses. ``steps``: at least one
    footstep, in order. Timing (s): the walk starts at ``start_time`` with an
    ``initial_double_support`` that shifts the ZMP onto the first stance foot;
    each step swings for ``single_support`` then has ``double_support``; after
    the last touch-down a ``final_double_support`` brings the ZMP back to the
    centre of the feet and ``settle_time`` holds it there so the CoM can stop.
    ``swing_height`` (m) and ``lift_fraction`` shape the swing trajectories
    (:class:`~lqpscen.walk.swing.SwingTrajectory`); ``zmp_transition`` is the
    profile of the load shift in double support (``"linear"``, ``"min_jerk"`` or
    ``"even"``, whose blend fraction is ``zmp_blend``); ``zmp_offset`` (m) moves each
    foot's ZMP point from the sole frame origin, x forward and y towards the inside of
    the gait.
    """

    def __init__(
        self,
        left: FootPose,
        right: FootPose,
        steps: Sequence[Footstep],
        *,
        start_time: float = 0.0,
        single_support: float = 0.6,
        double_support: float = 0.2,
        initial_double_support: float = 0.6,
        final_double_support: float = 0.6,
        settle_time: float = 1.0,
        swing_height: float = 0.03,
        lift_fraction: float = 0.1,
        zmp_transition: str = "min_jerk",
        zmp_blend: float = EVEN_BLEND,
        zmp_offset: ArrayLike = (0.0, 0.0),
    ) -> None:
        if not steps:
            raise CompileError("footstep plan: needs at least one footstep, got none")
        if not math.isfinite(start_time):
            raise CompileError(f"footstep plan start_time: must be finite, got {start_time}")
        self.initial_poses: dict[Foot, FootPose] = {"left": left, "right": right}
        self.start_time = float(start_time)
        self.single_support = _check_duration(single_support, "single_support")
        self.double_support = _check_duration(double_support, "double_support")
        self.initial_double_support = _check_duration(
            initial_double_support, "initial_double_support"
        )
        self.final_double_support = _check_duration(final_double_support, "final_double_support")
        self.settle_time = _check_duration(settle_time, "settle_time", allow_zero=True)
        if not (math.isfinite(swing_height) and swing_height >= 0.0):
            raise CompileError(f"swing_height: must be >= 0 m, got {swing_height}")
        self.swing_height = float(swing_height)
        self.lift_fraction = float(lift_fraction)
        self.zmp_transition: Profile = check_profile(zmp_transition, "zmp_transition")
        self.zmp_blend = check_blend(zmp_blend, "zmp_blend")
        self.zmp_offset = as_vector(zmp_offset, (2,), "zmp_offset")
        self.steps: tuple[Footstep, ...] = tuple(steps)
        for i, step in enumerate(self.steps):
            for name in ("single_support", "double_support"):
                value = getattr(step, name)
                if value is not None:
                    _check_duration(value, f"footstep {i} {name}")
            if step.swing_height is not None and not step.swing_height >= 0.0:
                raise CompileError(f"footstep {i} swing_height: must be >= 0 m")
        self.phases: tuple[Phase, ...] = self._build_phases()
        self._begins = [p.t_begin for p in self.phases]

    # -- construction ---------------------------------------------------------------

    @classmethod
    def generate(
        cls,
        left: FootPose,
        right: FootPose,
        *,
        n_steps: int,
        step_length: float,
        step_width: float | None = None,
        final_width: float | None = None,
        first_foot: str = "left",
        **timing: float | str | ArrayLike,
    ) -> FootstepPlan:
        """A straight walk of ``n_steps`` footsteps along the feet's mean heading.

        Footprints are laid in the frame centred between the initial feet, x along
        the heading. Step ``k`` (1-based, feet alternating from ``first_foot``)
        lands at forward position ``min(k, n_steps - 1) * step_length``: the
        first step is a half stride, steps in between full strides, and the last
        step brings the trailing foot alongside, so the robot advances
        ``(n_steps - 1) * step_length`` in all. Laterally, feet land at
        ``+-step_width / 2`` (walking width, default: the standing width), except
        the last two steps, which land at ``+-final_width / 2`` (default: the
        standing width) so the robot stops on its standing stance. A walking
        width narrower than the standing width makes the CoM sway less.
        ``timing`` is passed to the constructor (``start_time``,
        ``single_support``, ...).
        """
        if not isinstance(n_steps, int) or n_steps < 1:
            raise CompileError(
                f"footstep generator n_steps: must be an integer >= 1, got {n_steps}"
            )
        if not math.isfinite(step_length):
            raise CompileError(f"footstep generator step_length: must be finite, got {step_length}")
        heading = math.atan2(
            math.sin(left.yaw) + math.sin(right.yaw), math.cos(left.yaw) + math.cos(right.yaw)
        )
        forward = np.array([math.cos(heading), math.sin(heading)])
        lateral = np.array([-forward[1], forward[0]])
        centre = 0.5 * (left.position[:2] + right.position[:2])
        standing = float((left.position[:2] - right.position[:2]) @ lateral)
        if standing <= 0.0:
            raise CompileError(
                "footstep generator: the left foot must stand to the left of the right foot "
                f"(standing width {standing:.4f} m along the heading {heading:.3f} rad)"
            )
        widths = {"step_width": step_width, "final_width": final_width}
        for name, value in widths.items():
            if value is not None and not (math.isfinite(value) and value > 0.0):
                raise CompileError(f"footstep generator {name}: must be > 0 m, got {value}")
        walking = standing if step_width is None else float(step_width)
        closing = standing if final_width is None else float(final_width)
        foot = check_foot(first_foot, "footstep generator first_foot")
        steps: list[Footstep] = []
        for k in range(1, n_steps + 1):
            width = closing if k > n_steps - 2 else walking
            side = 1.0 if foot == "left" else -1.0
            xy = (
                centre
                + forward * (min(k, n_steps - 1) * step_length)
                + lateral * (side * width / 2)
            )
            steps.append(Footstep(foot, xy, heading))
            foot = other_foot(foot)
        return cls(left, right, steps, **timing)  # type: ignore[arg-type]

    def _zmp_point(self, foot: Foot, pose: FootPose) -> FloatArray:
        inward = -1.0 if foot == "left" else 1.0
        return pose.to_world_xy([self.zmp_offset[0], inward * self.zmp_offset[1]])

    def _build_phases(self) -> tuple[Phase, ...]:
        centre: dict[Foot, float] = {"left": 0.5, "right": 0.5}

        def on(foot: Foot) -> dict[Foot, float]:
            return {foot: 1.0, other_foot(foot): 0.0}

        poses = dict(self.initial_poses)
        t = self.start_time
        phases = [Phase("double", "hold", -math.inf, t, dict(poses), centre, centre)]
        first_stance = other_foot(self.steps[0].foot)
        t_next = _tick(t + self.initial_double_support)
        phases.append(Phase("double", "initial", t, t_next, dict(poses), centre, on(first_stance)))
        t = t_next
        last = len(self.steps) - 1
        for i, step in enumerate(self.steps):
            swing_foot = step.foot
            stance = other_foot(swing_foot)
            single = step.single_support or self.single_support
            start = poses[swing_foot]
            end = step.landing_pose(start)
            height = self.swing_height if step.swing_height is None else step.swing_height
            t_next = _tick(t + single)
            swing = SwingTrajectory(start, end, t, t_next, height, self.lift_fraction)
            phases.append(
                Phase(
                    "single", "single", t, t_next, dict(poses), on(stance), on(stance),
                    swing_foot=swing_foot, swing=swing, step_index=i,
                )
            )  # fmt: skip
            t = t_next
            poses[swing_foot] = end
            if i < last:
                double = step.double_support or self.double_support
                next_stance = other_foot(self.steps[i + 1].foot)
                t_next = _tick(t + double)
                phases.append(
                    Phase(
                        "double", "double", t, t_next, dict(poses), on(stance),
                        on(next_stance), step_index=i,
                    )
                )  # fmt: skip
                t = t_next
            else:
                double = self.final_double_support
                t_next = _tick(t + double)
                phases.append(
                    Phase(
                        "double", "final", t, t_next, dict(poses), on(stance), centre,
                        step_index=i,
                    )
                )  # fmt: skip
                t = t_next
        if self.settle_time > 0.0:
            t_next = _tick(t + self.settle_time)
            phases.append(Phase("double", "settle", t, t_next, dict(poses), centre, centre))
            t = t_next
        phases.append(Phase("double", "hold", t, math.inf, dict(poses), centre, centre))
        return tuple(phases)

    # -- timeline -----------------------------------------------------------------

    @property
    def end_time(self) -> float:
        """When the settle phase ends and the robot stands (s)."""
        return self.phases[-1].t_begin

    @property
    def final_poses(self) -> Mapping[Foot, FootPose]:
        """Both feet's poses after the last step."""
        return self.phases[-1].poses

    @property
    def final_centre(self) -> FloatArray:
        """Where the ZMP (and the CoM, at rest) ends: mid-way between the feet's ZMP points."""
        return self.zmp_reference([self.end_time])[0]

    @property
    def initial_centre(self) -> FloatArray:
        """Where the ZMP is before the walk starts (m)."""
        return self.zmp_reference([self.start_time])[0]

    def phase_index(self, t: float) -> int:
        """Index in :attr:`phases` of the phase containing ``t``."""
        return bisect.bisect_right(self._begins, t) - 1

    def phase_at(self, t: float) -> Phase:
        """The phase containing ``t`` (s)."""
        return self.phases[self.phase_index(t)]

    def support_feet(self, t: float) -> tuple[Foot, ...]:
        """Feet in contact with the ground at ``t``: one in single support, else both."""
        return self.phase_at(t).support_feet

    def swing_at(self, t: float) -> SwingPhase | None:
        """The swinging foot at ``t`` with its endpoints and phase, or ``None``."""
        phase = self.phase_at(t)
        if phase.swing is None or phase.swing_foot is None or phase.step_index is None:
            return None
        traj = phase.swing
        return SwingPhase(
            foot=phase.swing_foot,
            start=traj.start,
            end=traj.end,
            t_begin=traj.t_begin,
            t_end=traj.t_end,
            phase=min(max((t - traj.t_begin) / traj.duration, 0.0), 1.0),
            trajectory=traj,
            step_index=phase.step_index,
        )

    def foot_reference(self, foot: str, t: float) -> SwingSample:
        """Reference of ``foot``'s sole frame at ``t``: its swing trajectory, or at rest."""
        name = check_foot(foot)
        phase = self.phase_at(t)
        if phase.swing is not None and phase.swing_foot == name:
            return phase.swing.sample(t)
        return SwingSample.at_rest(phase.poses[name])

    def load_share(self, foot: str, t: float) -> float:
        """Share of the vertical load ``foot`` should carry at ``t``, in [0, 1].

        Shares of the two feet sum to 1; the swing foot's is 0. Use it to ramp the
        contact force weights over double support.
        """
        return self.share_in(self.phase_at(t), check_foot(foot), t)

    def share_in(self, phase: Phase, foot: Foot, t: float) -> float:
        """:meth:`load_share` of ``foot`` at ``t`` within ``phase`` (the phase containing
        ``t``, already looked up: the walk asks once per control step)."""
        a, b = phase.share_begin[foot], phase.share_end[foot]
        if a == b:
            return a
        s = progress_scalar(
            self.zmp_transition, (t - phase.t_begin) / phase.duration, self.zmp_blend
        )
        return a + (b - a) * s

    def contact_switches(self) -> tuple[ContactSwitch, ...]:
        """Every lift-off and touch-down, in time order."""
        out: list[ContactSwitch] = []
        for phase in self.phases:
            if phase.swing_foot is not None and phase.step_index is not None:
                out.append(
                    ContactSwitch(phase.t_begin, phase.swing_foot, "lift_off", phase.step_index)
                )
                out.append(
                    ContactSwitch(phase.t_end, phase.swing_foot, "touch_down", phase.step_index)
                )
        return tuple(out)

    def zmp_points(self, t: float) -> dict[Foot, FloatArray]:
        """World (x, y) of the ZMP point of each foot in contact at ``t`` (m)."""
        phase = self.phase_at(t)
        return {f: self._zmp_point(f, phase.poses[f]) for f in phase.support_feet}

    def zmp_reference(self, times: ArrayLike) -> FloatArray:
        """ZMP reference ``(len(times), 2)`` (m) at each instant of ``times`` (s).

        Any instant is valid: before the walk and after it the reference holds
        the centre of the feet, so a preview window may reach past the plan.
        """
        ts = np.asarray(times, dtype=float).reshape(-1)
        out = np.empty((ts.size, 2))
        index = np.searchsorted(np.asarray(self._begins), ts, side="right") - 1
        for i in np.unique(index):
            phase = self.phases[int(i)]
            mask = index == i
            if all(phase.share_begin[f] == phase.share_end[f] for f in FEET):
                s = np.zeros(int(mask.sum()))
            else:
                tau = (ts[mask] - phase.t_begin) / phase.duration
                s = progress(self.zmp_transition, tau, self.zmp_blend)[0]
            acc = np.zeros((int(mask.sum()), 2))
            for f in FEET:
                a, b = phase.share_begin[f], phase.share_end[f]
                if a == 0.0 and b == 0.0:
                    continue
                acc += np.outer(a + (b - a) * s, self._zmp_point(f, phase.poses[f]))
            out[mask] = acc
        return out

    def support_polygon(
        self, t: float, footprint: Footprint | Mapping[Foot, Footprint]
    ) -> FloatArray:
        """Convex hull ``(m, 2)`` (counter-clockwise, m) of the feet in contact at ``t``."""
        phase = self.phase_at(t)
        corners = []
        for f in phase.support_feet:
            fp = footprint if isinstance(footprint, Footprint) else footprint[f]
            corners.append(fp.corners(phase.poses[f]))
        return convex_hull(np.vstack(corners))


def zmp_reference(plan: FootstepPlan, t0: float, dt: float, n: int) -> FloatArray:
    """The plan's ZMP reference (n, 2) in m at ``t0 + k dt``, k = 0 ... n-1 (s).

    Any span is valid, including a preview horizon past the plan's end (the
    final centre is held there).
    """
    if not (math.isfinite(dt) and dt > 0.0):
        raise CompileError(f"zmp_reference dt: must be > 0 s, got {dt}")
    if n < 0:
        raise CompileError(f"zmp_reference n: must be >= 0 samples, got {n}")
    return plan.zmp_reference(t0 + dt * np.arange(n))
