"""The ``walk`` task kind: a behaviour (:mod:`lqpscen.tasks.behaviour`) that drives the
CoM by ZMP preview control, two swing-foot tasks and the feet's contacts.

Language (``kind = "walk"``)::

    [tasks.walk]
    kind = "walk"
    generator = { steps = 6, stride = 0.1 }   # or footsteps = [{ foot, position, yaw, time }]
    step_duration = 0.8                       # s: double support, then the swing
    double_support = 0.2
    start = 0.5                               # s after activation
    stiffness = 50                            # the CoM task's Kp (1/s²)
    swing = { height = 0.03, level = 0, weight = 1.0, stiffness = 200 }
    feet = { left = { frame = "l_sole", contact = "left_foot" }, right = { ... } }  # frames:
                                              # the robot profile's when omitted

A :class:`WalkBehaviour` turns a :class:`WalkSpec` into what the program evaluates
every control step:

- **the plan** (:class:`lqpscen.walk.FootstepPlan`), built when the task becomes
  active at ``t_a`` from the sole frames' poses measured then: the first step begins
  at ``t_a + start``; each step is ``double_support`` with both feet down, then a
  swing of ``step_duration − double_support``; after the last touch-down a final
  double support brings the ZMP back between the feet and a settle phase lets the
  CoM stop. Each foot's ZMP point is the centre of its contact points, measured in its
  sole frame (the iCub's ``l_sole``/``r_sole`` frames sit 2.65 cm behind the centre of
  its sole box and 0.5 cm inside it).

- **the CoM task** (:attr:`WalkBehaviour.task`, the walk's own slot). The cart-table model of
  Kajita et al. (2003), ``p = c − (z_c/g) c̈`` per horizontal axis, driven by the
  preview controller (:class:`lqpscen.walk.PreviewTracker`, one period ``dt`` per
  control step, open loop from the CoM measured at activation). At control time
  ``t_k`` its step gives the model CoM ``c_k``, velocity ``ċ_k`` and the mean
  acceleration over the period ``c̈_k``, the first element of the optimal sequence
  re-solved at every step; the task's reference is ``(c_k, z_ref)``,
  ``(ċ_k, ż_ref)``, ``(c̈_k, z̈_ref)`` (m, m/s, m/s²), so eq. 11 reads
  ``c̈_des = c̈_k + Kp (c_k − c) + Kd (ċ_k − ċ)``. ``z_c`` is ``com_height`` or the
  CoM height at activation; the height reference moves there from the measured one
  along a minimum-jerk trajectory over ``start`` seconds.

- **the swing feet**: one :class:`lqpscen.tasks.FramePoseTask` per sole frame
  (slots ``<walk>/left_foot``, ``<walk>/right_foot``, level and weight from
  ``swing``), whose reference is ``plan.foot_reference(foot, t)`` (pose, twist and
  acceleration; smooth lift, travel and touch-down with the swing height). A foot's
  task is active, with weight ``swing.weight``, only while its contact is off (the
  contact holds the foot otherwise; the task would only duplicate it).

- **contact switches and force weights** (:meth:`WalkBehaviour.contact_commands`): a
  foot's contact is on while the plan says it supports (``plan.support_feet``) and
  off from lift-off to touch-down. Its force weight ``W`` multiplies the force
  regularisation ``αf ‖f‖²`` of that contact. The minimum of
  ``Σ_f W_f ‖f_f‖²`` under a fixed total load splits it as ``f_f ∝ 1/W_f``, so
  ``W_f = 1/(2 s_f)`` (``s_f`` the plan's load share, ``Σ s_f = 1``) makes the
  forces shift between the feet with the ZMP reference; with ``swing.force_split =
  "share"``, ``W_f = (1 − s_f)/s_f`` for the lighter foot gives each foot exactly its
  share, at the plan's rate (:func:`force_weight`; the moment balance the QP enforces
  decides the exact split). It is clipped to
  ``[1, W_max]``
  (``W_max`` = :data:`lqpscen.tasks.behaviour.RELEASE_FORCE_WEIGHT`): 1 while the
  foot carries half the load or more, growing as its share vanishes before
  lift-off and falling from ``W_max`` after touch-down. On top, a log ramp over
  ``swing.contact_ramp`` seconds takes ``W`` to ``W_max`` just before lift-off and
  from ``W_max`` just after touch-down, so the force is (close to) zero when the
  contact switches and the torques stay continuous.

- **touch-down, decided by the measured contact** (:meth:`WalkBehaviour.update`). The
  contact of eq. 5 (``J v̇ + J̇ v = 0`` on the sole's points) holds a foot where it is:
  switched on while the sole is still in the air, it keeps the foot hovering there
  (and keeps its velocity, rising or not) while the QP counts on its force. So a foot
  lands only when the simulator says it carries load:

  - *the approach*: from ``t_a = t_td − T_a`` (``t_td`` the planned touch-down,
    ``T_a`` = :data:`APPROACH_TIME`) the swing reference's height gets the offset
    ``o(u) = −v_a ∫₀^u σ(s/T_a) ds``, ``u = t − t_a``, ``σ(x) = 3x² − 2x³`` clipped to
    [0, 1] (``v_a`` = ``swing.approach_speed``, m/s, default :data:`DESCENT_SPEED`):
    its velocity ``−v_a σ(u/T_a)`` and acceleration ``−v_a σ'(u/T_a)/T_a`` start at 0,
    so the reference stays smooth
    (position, velocity and acceleration continuous), and it arrives at the landing
    height at ``t_td`` ``v_a T_a / 2`` below it, moving down at ``v_a``: the swing
    ends in contact rather than at rest just above the ground. It keeps descending at
    ``v_a`` until the foot lands. With ``approach_speed = 0`` the swing ends at rest on
    the ground as planned, and a foot not landed at ``t_td`` gets the same offset from
    ``t_a = t_td`` at ``v_a`` = :data:`DESCENT_SPEED` (a position-controlled robot, whose
    stiff joint servos would press a reference below the ground into it).
    ``swing.touch_down = "planned"`` keeps the geometric test alone (below), no approach
    below the ground, a late foot descending as with ``approach_speed = 0``.
  - *landed*: with its sole frame within :data:`TOUCH_DOWN_TOLERANCE` of the landing
    height, the foot's measured normal force ``f_z`` (``Observation.contact_fz`` of its
    contact, N) is at least ``ρ m g`` (``ρ`` = :data:`TOUCH_DOWN_LOAD`, ``m`` the
    robot's mass), or at least ``ρ_flat m g`` (:data:`FLAT_TOUCH_LOAD`) with every
    contact point of the sole within ``swing.flat_tolerance`` (default
    :data:`FLAT_TOLERANCE`) of the ground (the points' heights at the start, relative to
    the sole frame, moved to the landing pose), at any
    time from :data:`EARLY_TOUCH_WINDOW` before ``t_td`` on: a foot that arrives early
    lands early, one that arrives late keeps its contact off (its swing task on,
    descending) until it touches.
    Without a measurement of that contact (no simulator: the observation carries no
    force for it) the geometric test alone decides, from ``t_td`` on.
  - from the measured touch-down ``t_l`` the contact is on with its force weight at
    ``W_max``; the touch-down ramp runs from ``max(t_l, t_td)`` (an early foot stays at
    ``W_max`` until its planned touch-down, so the swing task does not lift it off the
    ground again and the load moves onto it as planned), and the plan's load share takes
    over where it asks for more force.
  - *open-loop position servos* (``actuation.feedback = "open_loop"``): the controller's
    own state lands the foot still descending, and nothing in it stops the foot; eq. 5
    alone keeps that velocity, so the contacts must be damped (``J v̇ + J̇ v = −K J v``,
    lqpscen/constraints/contacts.py), which the walk's check asks for.


Units: m, s, rad, N; weights are dimensionless.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field, model_validator

from lqpscen.errors import CompileError, unknown_name
from lqpscen.spec.kinds import Checks, TaskKind, register_task_kind
from lqpscen.spec.limits import MAX_FOOTSTEPS, MAX_LEVEL, MAX_PREVIEW_HORIZON
from lqpscen.spec.models import SpecModel, TaskSpec, Vec2
from lqpscen.tasks.behaviour import (
    RELEASE_FORCE_WEIGHT,
    Behaviour,
    BehaviourStep,
    BehaviourTask,
    ContactCommand,
    Observation,
)
from lqpscen.tasks.com import ComTask
from lqpscen.tasks.frame_pose import FramePoseTask
from lqpscen.tasks.references import RefSample, Trajectory
from lqpscen.walk.footsteps import Footstep, FootstepPlan, Phase
from lqpscen.walk.pose import FEET, Foot, FootPose
from lqpscen.walk.preview import (
    GRAVITY,
    CartTableState,
    PreviewController,
    PreviewStep,
    PreviewTracker,
)
from lqpscen.walk.profiles import EVEN_BLEND

if TYPE_CHECKING:
    from lqpscen.model import Robot
    from lqpscen.spec.source import Key
    from lqpscen.tasks.base import Task
    from lqpscen.tasks.context import BuildContext

FloatArray = NDArray[np.float64]

# --------------------------------------------------------------------------- language


class FootstepSpec(SpecModel):
    """Where and when one foot lands."""

    foot: Literal["left", "right"] = Field(description="which foot")
    position: Vec2 = Field(description="sole centre [x, y] on the ground (m)")
    yaw: float = Field(default=0.0, description="sole heading (rad)")
    time: float | None = Field(
        default=None,
        ge=0,
        description="touch-down time since the first step started (s); omitted: one "
        "step_duration after the previous touch-down",
    )


class StepGenerator(SpecModel):
    """Straight-line footsteps: ``steps`` footsteps alternating from ``first``, each
    ``stride`` ahead of the previous one; the last brings the feet side by side."""

    steps: int = Field(
        ge=1, le=MAX_FOOTSTEPS, description="number of footsteps, the closing one included (-)"
    )
    stride: float = Field(description="forward distance between consecutive footsteps (m)")
    step_width: float | None = Field(
        default=None,
        gt=0,
        description="lateral distance between the feet (m); omitted: initial width",
    )
    first: Literal["left", "right"] = Field(default="left", description="foot that steps first")


class PreviewSettings(SpecModel):
    """ZMP preview control (Kajita et al. 2003, cart-table model): minimises
    ``Σ qe·(p_ref − p)² + r·u²`` over the horizon, u the CoM jerk."""

    horizon: float = Field(
        default=1.6, gt=0, le=MAX_PREVIEW_HORIZON, description="preview horizon (s)"
    )
    qe: float = Field(default=1.0, gt=0, description="ZMP tracking weight Qe (1/m²)")
    r: float = Field(default=1e-6, gt=0, description="jerk weight R (s⁶/m²)")


class FootSpec(SpecModel):
    """A foot: its sole frame and the contact that carries it."""

    frame: str | None = Field(
        default=None,
        description="sole frame; omitted: the robot profile's (icub: l_sole / r_sole, "
        "talos: left_sole_link / right_sole_link, g1: the ankle roll links)",
    )
    contact: str = Field(description="name of the contact of this foot")


class Feet(SpecModel):
    """Both feet."""

    left: FootSpec = Field(
        default_factory=lambda: FootSpec(contact="left_foot"),
        description="left foot (default: the profile's left sole frame, contact left_foot)",
    )
    right: FootSpec = Field(
        default_factory=lambda: FootSpec(contact="right_foot"),
        description="right foot (default: the profile's right sole frame, contact right_foot)",
    )


def profile_foot_frame(model: str | None, side: Foot) -> str | None:
    """The sole frame of foot ``side`` in robot profile ``model``'s (None: a plain URDF,
    or a profile without feet)."""
    if model is None:
        return None
    from lqpscen.model.profiles import robot_profile

    foot = robot_profile(model).feet.get(side)
    return None if foot is None else foot.frame


def _no_foot_frame(side: str, model: str | None) -> str:
    why = (
        f"robot model '{model}' names no walk feet"
        if model is not None
        else "a robot given by robot.urdf has no profile to take it from"
    )
    return f"the {side} foot's sole frame is not given and {why}: set feet.{side}.frame"


class SwingSettings(SpecModel):
    """Swing-foot frame tasks the walk creates (smooth lift, travel, touch-down)."""

    height: float = Field(default=0.03, gt=0, description="swing apex height above the ground (m)")
    level: int = Field(
        default=0, ge=0, le=MAX_LEVEL, description="priority level of the swing-foot tasks"
    )
    weight: float = Field(default=1.0, ge=0, description="weight of the swing-foot tasks (-)")
    stiffness: float = Field(default=200.0, ge=0, description="Kp of the swing-foot tasks (1/s²)")
    contact_ramp: float = Field(
        default=0.05,
        ge=0,
        description="force-weight ramp before lift-off and after touch-down (s)",
    )
    force_split: Literal["inverse_share", "share"] = Field(
        default="inverse_share",
        description="how the force weights split the load in double support: "
        "'inverse_share', W = 1/(2 s) on the lighter foot (share s < 1/2), which takes "
        "s/(s + 1/2) of the load; 'share', W = (1 - s)/s, which takes its share s (an "
        "even transfer, meant with contact_ramp = 0)",
    )
    touch_down: Literal["measured", "planned"] = Field(
        default="measured",
        description="when a landing foot's contact comes on: 'measured', once the "
        "simulator measures it loaded, from 0.1 s before its planned touch-down; "
        "'planned', at its planned touch-down once its sole is within 2 mm of the ground "
        "(no approach below it)",
    )
    flat_tolerance: float = Field(
        default=0.0001,  # FLAT_TOLERANCE
        gt=0,
        description="a landing foot measured touching with at least 0.2 % of the robot's "
        "weight has landed once every contact point of its sole is within this height of "
        "where it rested at the start (m)",
    )
    approach_speed: float = Field(
        default=0.02,
        ge=0,
        description="downward speed of the swing reference at the planned touch-down (m/s): "
        "it reaches the ground moving down and keeps descending until the foot touches "
        "(measured); 0: it ends at rest on the ground, and a foot not touching by then "
        "descends at 0.02 m/s",
    )


class TransferSettings(SpecModel):
    """How the load moves between the feet in each double support: the profile of the
    plan's ZMP reference and of the feet's load shares (lqpscen/walk/profiles.py)."""

    profile: Literal["min_jerk", "even"] = Field(
        default="min_jerk",
        description="'min_jerk': 10u³ − 15u⁴ + 6u⁵, peak rate 15/8 of the mean; 'even': a "
        "constant rate 1/(1 − blend) of the mean over the middle, smoothstep-blended "
        "ends (zero rate and acceleration at the switches as with min_jerk)",
    )
    blend: float = Field(
        default=EVEN_BLEND,
        gt=0,
        le=0.5,
        description="fraction of the double support over which 'even' reaches and leaves "
        "its rate, at each end (-)",
    )


class WalkSpec(TaskSpec):
    """ZMP preview control driving the CoM along a footstep plan, with swing-foot
    tasks and contact switches that follow the plan.

    Timing: the first step begins ``start`` seconds after the task's activation; step k
    (1-based) is ``double_support`` seconds with both feet down, then the swing, and
    touches down at ``k·step_duration`` after the first step began (explicit footsteps
    may give their own touch-down ``time``). The ZMP reference moves to the stance foot
    during each double support (Kajita et al. 2003)."""

    kind: Literal["walk"] = Field(default="walk", description="task kind")
    footsteps: list[FootstepSpec] | None = Field(
        default=None, min_length=1, max_length=MAX_FOOTSTEPS, description="explicit plan"
    )
    generator: StepGenerator | None = Field(default=None, description="generated plan")
    start: float = Field(
        default=0.0,
        ge=0,
        description="delay from activation to the first step (s); the ZMP reference stays "
        "between the feet until then while the preview already sees the plan",
    )
    step_duration: float = Field(
        default=0.8, gt=0, description="duration of one step: double support, then swing (s)"
    )
    double_support: float = Field(
        default=0.2, ge=0, description="double-support part of a step (s)"
    )
    com_height: float | None = Field(
        default=None,
        gt=0,
        description="cart-table CoM height (m); omitted: the CoM height at activation",
    )
    preview: PreviewSettings = Field(
        default_factory=PreviewSettings, description="ZMP preview controller"
    )
    swing: SwingSettings = Field(default_factory=SwingSettings, description="swing-foot tasks")
    transfer: TransferSettings = Field(
        default_factory=TransferSettings,
        description="the load transfer between the feet in double support",
    )
    feet: Feet = Field(default_factory=Feet, description="sole frames and contacts")

    @model_validator(mode="after")
    def _one_plan(self) -> WalkSpec:
        if (self.footsteps is None) == (self.generator is None):
            raise ValueError("a walk task needs exactly one of 'footsteps' or 'generator'")
        if self.double_support >= self.step_duration:
            raise ValueError(
                f"double_support ({self.double_support} s) must be shorter than "
                f"step_duration ({self.step_duration} s)"
            )
        return self


# --------------------------------------------------------------------------- runtime

#: Centre of the iCub sole box in its sole frame (m, x forward, y outward): the sole
#: frames sit behind and inside the box (measured on iCubGazeboV2_5's collision boxes).
#: The runtime measures it from the feet's contact points; this is the default of
#: :func:`build_plan` for tools that rebuild an iCub plan from a trace.
SOLE_BOX_CENTRE = (0.0265, 0.005)

#: A foot lands only with its sole frame within this height of its landing pose (m).
TOUCH_DOWN_TOLERANCE = 0.002

#: ... and carrying, measured, at least this fraction of the robot's weight (-) ...
TOUCH_DOWN_LOAD = 0.02

#: ... or, with every contact point of the sole within :data:`FLAT_TOLERANCE` of the
#: ground, at least this fraction (-): a flat foot that touches (a swing task presses a
#: resting foot with a few newtons only).
FLAT_TOUCH_LOAD = 0.002

#: Height (m) above the ground within which every contact point of a flat, touching sole
#: lies.
FLAT_TOLERANCE = 0.0001

#: Speed (m/s) at which a landing foot's reference approaches the ground and keeps
#: descending until the foot lands (``v_a`` in the module docstring).
DESCENT_SPEED = 0.02

#: Duration of the approach's speed ramp before the planned touch-down (s, ``T_a``).
APPROACH_TIME = 0.04

#: From this long before its planned touch-down (s) a swinging foot the simulator
#: measures loaded has landed (early).
EARLY_TOUCH_WINDOW = 0.1

#: Final double support and settle time of generated plans (s): the ZMP returns between
#: the feet, then stays there while the CoM comes to rest.
FINAL_DOUBLE_SUPPORT = 0.6
SETTLE_TIME = 0.8


def force_weight(
    share: float, w_max: float = RELEASE_FORCE_WEIGHT, split: str = "inverse_share"
) -> float:
    """Force weight of a contact carrying the load share ``share`` ∈ [0, 1].

    Forces split as ``1/W`` between the feet; from half the load on the weight is 1
    (the nominal regularisation), below it (share ``s < ½``, the other foot at weight 1)
    clipped to ``[1, w_max]``:

    - ``split = "inverse_share"``: ``W = 1/(2 s)``; the lighter foot takes
      ``s / (s + ½)`` of the load: ½ at ``s = ½``, 0 at ``s = 0``, monotonic and
      continuous in between, but moving up to four times as fast near ``s = 0`` as at
      ``s = ½`` (``d/ds = ½/(s + ½)²``);
    - ``split = "share"``: ``W = (1 − s)/s``; it takes ``1/(1 + W) = s``, so its force
      follows the share at the plan's own rate (docs/simulation.md, "Continuity of the
      bundled scenarios")."""
    if split == "share":
        if share <= 1.0 / (1.0 + w_max):
            return w_max
        return min(w_max, max(1.0, (1.0 - share) / share))
    if share <= 0.5 / w_max:
        return w_max
    return min(w_max, max(1.0, 0.5 / share))


def log_ramp(u: float, w_max: float = RELEASE_FORCE_WEIGHT) -> float:
    """``w_max^u`` for ``u`` clipped to [0, 1]: 1 at 0, ``w_max`` at 1, geometric between
    (a force weight changes over decades, so it is ramped in its logarithm)."""
    return float(w_max ** min(1.0, max(0.0, u)))


def approach_offset(
    u: float, speed: float = DESCENT_SPEED, duration: float = APPROACH_TIME
) -> tuple[float, float, float]:
    """Height offset (m), its rate (m/s) and acceleration (m/s²) of a landing foot's
    reference ``u`` seconds into its approach (module docstring): ``−v ∫₀^u σ(s/T) ds``,
    ``σ(x) = 3x² − 2x³`` on [0, 1], 1 beyond; ``v = speed``, ``T = duration``."""
    if u <= 0.0:
        return 0.0, 0.0, 0.0
    if duration <= 0.0 or u >= duration:
        return -speed * (u - 0.5 * duration), -speed, 0.0
    x = u / duration
    return (
        -speed * duration * (x**3 - 0.5 * x**4),
        -speed * x * x * (3.0 - 2.0 * x),
        -speed * 6.0 * x * (1.0 - x) / duration,
    )


def build_plan(
    spec: WalkSpec,
    left: FootPose,
    right: FootPose,
    t: float,
    dt: float,
    sole_centre: tuple[float, float] = SOLE_BOX_CENTRE,
) -> FootstepPlan:
    """The footstep plan of ``spec`` activated at ``t`` (s) with the soles at ``left`` and
    ``right``: the first step begins at ``t + spec.start`` (module docstring);
    ``dt`` is the control period (the shortest initial double support);
    ``sole_centre`` the centre of a sole's contact points in its sole frame (m, x
    forward, y outward), where each foot's ZMP point is."""
    timing: dict[str, Any] = {
        "start_time": t + spec.start,
        "single_support": spec.step_duration - spec.double_support,
        "double_support": spec.double_support,
        "initial_double_support": max(spec.double_support, dt),
        "final_double_support": FINAL_DOUBLE_SUPPORT,
        "settle_time": SETTLE_TIME,
        "swing_height": spec.swing.height,
        "zmp_transition": spec.transfer.profile,
        "zmp_blend": spec.transfer.blend,
        "zmp_offset": (sole_centre[0], -sole_centre[1]),
    }
    if spec.generator is not None:
        g = spec.generator
        return FootstepPlan.generate(
            left,
            right,
            n_steps=g.steps,
            step_length=g.stride,
            step_width=g.step_width,
            first_foot=g.first,
            **timing,
        )
    if not spec.footsteps:  # the spec's validator makes this unreachable
        raise CompileError("walk task: no footsteps and no generator")
    steps = []
    t_prev = 0.0
    for i, fs in enumerate(spec.footsteps):
        # a footstep's own touch-down time (since the first step began) sets its swing:
        # the gap since the previous touch-down minus the double support before it
        single = None
        if fs.time is not None:
            single = fs.time - t_prev - spec.double_support
            if single <= 0.0:
                raise CompileError(
                    f"walk task: footstep {i} lands at {fs.time} s, leaving no time to "
                    f"swing after the {spec.double_support} s double support"
                )
            t_prev = fs.time
        else:
            t_prev += spec.step_duration
        steps.append(Footstep(fs.foot, fs.position, fs.yaw, single_support=single))
    return FootstepPlan(left, right, steps, **timing)


class _FootReference:
    """Pose reference of one sole frame (a 4×4 value, twist and acceleration (6,)).

    Samples the plan's ``foot_reference``; before the plan exists the foot's pose
    at construction, at rest; while it lands (module docstring, the approach) the plan's
    height plus :func:`approach_offset` until the runtime sees it land. The sample is
    built from the swing's values as floats (the same numbers as
    ``plan.foot_reference``, in three arrays instead of a dozen small ones)."""

    def __init__(self, runtime: WalkBehaviour, foot: Foot, initial: FloatArray) -> None:
        self.runtime = runtime
        self.foot = foot
        self.initial = initial
        self._zero = np.zeros(6)
        self._zero.setflags(write=False)
        self._yaw = math.nan
        self._cos_sin = (1.0, 0.0)

    @property
    def shape(self) -> tuple[int, ...]:
        return (4, 4)

    def sample(self, t: float) -> RefSample:
        runtime = self.runtime
        if runtime.plan is None:
            return RefSample(self.initial, self._zero, self._zero)
        phase = runtime.phase_at(t)
        if phase.swing is not None and phase.swing_foot == self.foot:
            (x, y, z), v, a, yaw, yaw_rate, yaw_acc = phase.swing.values(t)
        else:  # at rest where the phase has it
            pose = phase.poses[self.foot]
            x, y, z = pose.position.tolist()
            v = a = (0.0, 0.0, 0.0)
            yaw, yaw_rate, yaw_acc = pose.yaw, 0.0, 0.0
        if yaw != self._yaw:  # rotation_z(yaw)'s entries, once per yaw
            self._yaw, self._cos_sin = yaw, (math.cos(yaw), math.sin(yaw))
        c, s = self._cos_sin
        vz, az = v[2], a[2]
        since = runtime.approach_since(self.foot, t)
        if since is not None:
            dz, dvz, daz = approach_offset(t - since, runtime.approach_speed, APPROACH_TIME)
            z, vz, az = z + dz, vz + dvz, az + daz
        T = np.array(((c, -s, 0.0, x), (s, c, 0.0, y), (0.0, 0.0, 1.0, z), (0.0, 0.0, 0.0, 1.0)))
        return RefSample(
            T,
            np.array((v[0], v[1], vz, 0.0, 0.0, yaw_rate)),
            np.array((a[0], a[1], az, 0.0, 0.0, yaw_acc)),
        )


class WalkBehaviour(Behaviour):
    """ZMP preview control, swing-foot tasks and contact switches of one walk task
    (module docstring for the maths). Built by the ``walk`` kind's builder."""

    def __init__(self, name: str, spec: WalkSpec, ctx: BuildContext) -> None:
        self.name = name
        self.spec = spec
        self.robot: Robot = ctx.robot
        self.dt = ctx.dt
        feet = {"left": spec.feet.left, "right": spec.feet.right}
        self.sole: dict[Foot, str] = {}
        self.contact: dict[Foot, str] = {}
        for foot in FEET:
            fs = feet[foot]
            profile = self.robot.profile
            frame = fs.frame or profile_foot_frame(profile.name if profile else None, foot)
            if frame is None:
                raise CompileError(f"task '{name}': " + _no_foot_frame(foot, None))
            self.robot.frame_id(frame)
            if fs.contact not in ctx.contacts:
                raise CompileError(
                    f"task '{name}': {foot} foot "
                    + unknown_name("contact", fs.contact, ctx.contacts)
                )
            self.sole[foot] = frame
            self.contact[foot] = fs.contact
        self.frames = (self.sole["left"], self.sole["right"])
        self._contact_points = {c: ctx.contacts[c] for c in self.contact.values()}
        self.sole_centre = self._sole_centre(ctx)
        self.active = False
        self.plan: FootstepPlan | None = None
        #: the plan's phase at the last time asked (:meth:`phase_at`): index, phase
        self._phase_t = math.nan
        self._phase: tuple[int, Phase] | None = None
        self.tracker: PreviewTracker | None = None
        self.com_height = 0.0
        #: when the walk task last became active (s); the plan's times are absolute
        self.t_start = 0.0
        self._out: PreviewStep | None = None
        self._hold = self.robot.com().copy()
        self._z = Trajectory(self._hold[2:3], self._hold[2:3], 0.0, 0.0)
        #: each foot's last landing: (its planned touch-down, when it landed) (s)
        self._landed: dict[Foot, tuple[float, float]] = {}
        #: the approach (module docstring): its speed v_a (m/s), and how long before the
        #: planned touch-down it begins (s)
        self.measured = spec.swing.touch_down == "measured"
        self.approach_speed = spec.swing.approach_speed or DESCENT_SPEED
        self.approach_lead = (
            APPROACH_TIME if self.measured and spec.swing.approach_speed > 0 else 0.0
        )
        #: the measured normal force (N) from which a landing foot counts as landed
        weight = self.robot.total_mass * GRAVITY
        self.touch_down_force = TOUCH_DOWN_LOAD * weight
        #: ... or this one (N) while the sole is flat on the ground, every contact point
        #: within this height (m) of its resting height
        self.flat_touch_force = FLAT_TOUCH_LOAD * weight
        self.flat_tolerance = spec.swing.flat_tolerance
        #: each foot's contact points' heights below its sole frame at the start (m)
        self._point_drop = {f: self._points_height(f) for f in FEET}
        self._com_task: Task = ComTask(
            name,
            self.robot,
            _ComReference(self),
            kp=spec.stiffness,
            kd=spec.damping,
        )
        self._touch_downs: dict[Foot, list[float]] = {"left": [], "right": []}
        self._feet: list[BehaviourTask] = []
        swing = spec.swing
        for foot in FEET:
            pose = self.robot.frame_pose(self.sole[foot])
            T0 = np.eye(4)
            T0[:3, :3] = pose.rotation
            T0[:3, 3] = pose.translation
            task = FramePoseTask(
                f"{name}/{foot}_foot",
                self.robot,
                _FootReference(self, foot, T0),
                frame=self.sole[foot],
                kp=swing.stiffness,
            )
            self._feet.append(BehaviourTask(task.name, "frame", task, swing.level, swing.weight))

    def _points_height(self, foot: Foot) -> FloatArray:
        """Heights (m) of ``foot``'s contact points relative to its sole frame, now."""
        points = self._contact_points[self.contact[foot]]
        z = self.robot.points_kinematics(points.frame, points.points).positions[:, 2]
        return np.asarray(z - self.robot.frame_pose(self.sole[foot]).translation[2])

    def _sole_centre(self, ctx: BuildContext) -> tuple[float, float]:
        """Centre of the feet's contact points in their sole frames (m, x forward, y
        outward; both feet averaged), measured at the initial state."""
        xs, ys = [], []
        for foot in FEET:
            cps = ctx.contacts[self.contact[foot]]
            points = self.robot.points_kinematics(cps.frame, cps.points).positions
            pose = self.robot.frame_pose(self.sole[foot])
            local = (points - pose.translation) @ pose.rotation
            centre = local.mean(axis=0)
            xs.append(float(centre[0]))
            ys.append(float(centre[1]) * (1.0 if foot == "left" else -1.0))
        return (sum(xs) / 2.0, sum(ys) / 2.0)

    # ------------------------------------------------------------------ protocol
    @property
    def task(self) -> Task:
        """The CoM task: its reference follows the preview controller."""
        return self._com_task

    def tasks(self) -> Sequence[BehaviourTask]:
        """The two swing-foot tasks; each is active only while its foot's contact is off."""
        return tuple(self._feet)

    def stop(self, t: float) -> None:
        """Once the walk is inactive its plan no longer drives the feet."""
        self.active = False

    def step(self, t: float, observation: Observation) -> BehaviourStep:
        """Advance the preview to ``t``; the swing tasks' weights and the feet's contacts."""
        self.update(t, observation)
        # a foot's task only acts while its contact is off: it is not evaluated otherwise
        # (a frame pose task costs about 0.2 ms a step)
        weights = {
            ft.name: (ft.weight if self.swinging(foot, t) else None)
            for foot, ft in zip(FEET, self._feet, strict=True)
        }
        return BehaviourStep(weights, self.contact_commands(t))

    def start(self, t: float) -> None:
        """Build the plan and the preview from the state measured now (robot updated)."""
        spec, robot = self.spec, self.robot
        poses: dict[Foot, FootPose] = {}
        for foot in FEET:
            pose = robot.frame_pose(self.sole[foot])
            R = pose.rotation
            poses[foot] = FootPose(pose.translation.copy(), math.atan2(R[1, 0], R[0, 0]))
        plan = build_plan(spec, poses["left"], poses["right"], t, self.dt, self.sole_centre)
        com = robot.com()
        vel = robot.com_velocity()
        self.com_height = float(com[2]) if spec.com_height is None else float(spec.com_height)
        # the CoM height moves from where it is to z_c (min-jerk) before the first step
        self._z = Trajectory(com[2:3], [self.com_height], t, max(spec.start, self.dt))
        preview = PreviewController(
            self.dt,
            self.com_height,
            horizon=spec.preview.horizon,
            q_e=spec.preview.qe,
            r=spec.preview.r,
        )
        x = np.zeros((3, 2))
        x[0] = com[:2]
        x[1] = vel[:2]
        previous = x.copy()
        previous[0] -= vel[:2] * self.dt  # moving at the measured velocity one period ago
        state = CartTableState(x, previous, np.zeros(2))
        self.plan = plan
        self._phase_t, self._phase = math.nan, None
        self._touch_downs = {
            f: [
                sw.time
                for sw in plan.contact_switches()
                if sw.kind == "touch_down" and sw.foot == f
            ]
            for f in FEET
        }
        self.tracker = PreviewTracker(preview, plan, t, state=state)
        self.t_start = t
        self._out = None
        self._landed.clear()
        self.active = True

    def update(self, t: float, observation: Observation | None = None) -> None:
        """Advance the preview to control time ``t`` and watch the feet land (the
        simulator's measured contact forces in ``observation``, module docstring)."""
        tracker = self.tracker
        if tracker is None:
            return
        half = 0.5 * self.dt
        while tracker.time < t - half:  # a skipped step (should not happen): catch up
            self._out = tracker.step()
        if abs(tracker.time - t) < half:
            self._out = tracker.step()
        self._watch_landings(t, observation)

    def _watch_landings(self, t: float, observation: Observation | None) -> None:
        """A foot whose approach has begun lands once it touches (module docstring)."""
        for foot in FEET:
            td = self._current_touch_down(foot, t)
            if td is None or self._landed_for(foot, td):
                continue
            if self._touches(foot, td, t, observation):
                self._landed[foot] = (td, t)

    def _touches(self, foot: Foot, td: float, t: float, observation: Observation | None) -> bool:
        """Whether ``foot``, landing at ``td`` by the plan, is on the ground at ``t``: its
        sole within :data:`TOUCH_DOWN_TOLERANCE` of the landing height and, measured,
        carrying at least :attr:`touch_down_force`; unmeasured, from ``td`` on."""
        fz = None if observation is None else observation.contact_fz.get(self.contact[foot])
        if fz is None or not self.measured:
            return t >= td - 1e-9 and self._on_ground(foot, td)
        if fz < self.flat_touch_force or not self._on_ground(foot, td):
            return False
        return fz >= self.touch_down_force or self._flat(foot, td)

    def _flat(self, foot: Foot, td: float) -> bool:
        """Every contact point of ``foot`` within ``swing.flat_tolerance`` (default
        :data:`FLAT_TOLERANCE`) of the ground."""
        plan = self.plan
        if plan is None:
            return True
        landing = plan.phase_at(td).poses[foot].position[2]
        points = self._contact_points[self.contact[foot]]
        z = self.robot.points_kinematics(points.frame, points.points).positions[:, 2]
        return bool(np.all(z <= landing + self._point_drop[foot] + self.flat_tolerance))

    def _planned_touch_down(self, foot: Foot, t: float) -> float | None:
        """The plan's last touch-down of ``foot`` at or before ``t`` (s), if any."""
        times = self._touch_downs[foot]
        i = bisect.bisect_right(times, t + 1e-9)
        return times[i - 1] if i else None

    def _current_touch_down(self, foot: Foot, t: float) -> float | None:
        """The plan's last touch-down of ``foot`` whose landing window
        (:data:`EARLY_TOUCH_WINDOW` before it; the approach begins within it) has begun
        at ``t`` (s), if any."""
        return self._planned_touch_down(foot, t + EARLY_TOUCH_WINDOW)

    def _landed_for(self, foot: Foot, td: float) -> bool:
        landed = self._landed.get(foot)
        return landed is not None and landed[0] >= td - 1e-9

    def _on_ground(self, foot: Foot, td: float) -> bool:
        plan = self.plan
        if plan is None:
            return True
        landing = plan.phase_at(td).poses[foot].position[2]
        z = float(self.robot.frame_pose(self.sole[foot]).translation[2])
        return z <= landing + TOUCH_DOWN_TOLERANCE

    def _lookup(self, t: float) -> tuple[int, Phase]:
        """Index and phase of the plan at ``t`` (the plan must exist), looked up once per
        time: the contacts, the swing tasks and their references ask it every step."""
        cached = self._phase
        if cached is not None and t == self._phase_t:
            return cached
        plan = self.plan
        if plan is None:
            raise CompileError(f"walk '{self.name}': no plan before the walk starts")
        i = plan.phase_index(t)
        self._phase_t, self._phase = t, (i, plan.phases[i])
        return self._phase

    def phase_index(self, t: float) -> int:
        """Index in the plan's phases of the phase at ``t`` (the plan must exist)."""
        return self._lookup(t)[0]

    def phase_at(self, t: float) -> Phase:
        """The plan's phase at ``t`` (the plan must exist)."""
        return self._lookup(t)[1]

    def approach_since(self, foot: Foot, t: float) -> float | None:
        """When ``foot``'s approach to its current touch-down began (s), while it has not
        landed yet; ``None`` otherwise."""
        td = self._current_touch_down(foot, t)
        if td is None or self._landed_for(foot, td):
            return None
        return td - self.approach_lead

    def landed_at(self, foot: Foot) -> float | None:
        """When ``foot`` last landed (s, measured), ``None`` before its first landing."""
        landed = self._landed.get(foot)
        return None if landed is None else landed[1]

    def swinging(self, foot: Foot, t: float) -> bool:
        """True while ``foot``'s contact is off (in the air by the plan, or landing and not
        yet touching) and the walk task is active (once deactivated, its plan no longer
        drives the feet)."""
        plan = self.plan
        if plan is None or not self.active:
            return False
        td = self._current_touch_down(foot, t)
        if td is not None:
            if not self._landed_for(foot, td):
                return True
            if t < td:
                return False  # landed early
        return foot not in self.phase_at(t).support_feet

    def contact_commands(self, t: float) -> dict[str, ContactCommand]:
        """Each foot's contact: on unless the foot swings; force weight from its load share
        and the lift-off/touch-down ramps (module docstring). A foot carries load while
        its contact is on at the nominal weight (1), not while it takes or sheds it."""
        plan = self.plan
        if plan is None:
            return {}
        out: dict[str, ContactCommand] = {}
        ramp = self.spec.swing.contact_ramp
        phase_i = self.phase_index(t)
        phase = plan.phases[phase_i]
        for foot in FEET:
            name = self.contact[foot]
            if self.swinging(foot, t):
                out[name] = ContactCommand(False, RELEASE_FORCE_WEIGHT, False)
                continue
            w = force_weight(plan.share_in(phase, foot, t), split=self.spec.swing.force_split)
            if ramp > 0.0:
                nxt = plan.phases[phase_i + 1] if phase_i + 1 < len(plan.phases) else None
                if nxt is not None and nxt.swing_foot == foot:  # lifts off at nxt.t_begin
                    w = max(w, log_ramp(1.0 - (nxt.t_begin - t) / ramp))
                landed = self._last_touch_down(foot, t)
                if landed is not None:
                    w = max(w, log_ramp(1.0 - (t - landed) / ramp))
            out[name] = ContactCommand(True, w, w <= 1.0)
        return out

    def _last_touch_down(self, foot: Foot, t: float) -> float | None:
        """When ``foot``'s touch-down ramp starts: its measured landing, or the plan's
        touch-down of an early landing or of a foot that never had to land (s)."""
        td = self._planned_touch_down(foot, t)
        landed = self._landed.get(foot)
        if landed is not None and (td is None or landed[0] >= td - 1e-9):
            return max(landed)
        return td

    # ------------------------------------------------------------------ references
    def com_reference(self, t: float) -> RefSample:
        """The CoM task's reference at ``t``: the preview model's state and acceleration."""
        out = self._out
        if out is None:
            zero = np.zeros(3)
            return RefSample(self._hold, zero, zero)
        z = self._z.sample(t)
        value = np.array([out.com[0], out.com[1], z.value[0]])
        velocity = np.array([out.com_velocity[0], out.com_velocity[1], z.velocity[0]])
        acceleration = np.array(
            [out.com_acceleration[0], out.com_acceleration[1], z.acceleration[0]]
        )
        return RefSample(value, velocity, acceleration)


class _ComReference:
    """The walk's CoM reference (3,), sampled from the runtime's last preview step."""

    def __init__(self, runtime: WalkBehaviour) -> None:
        self.runtime = runtime

    @property
    def shape(self) -> tuple[int, ...]:
        return (3,)

    def sample(self, t: float) -> RefSample:
        return self.runtime.com_reference(t)


# --------------------------------------------------------------------------- the kind


def _check(spec: WalkSpec, key: Key, checks: Checks) -> None:
    model = checks.scenario.robot.builtin
    for side in FEET:
        foot = getattr(spec.feet, side)
        frame = foot.frame or profile_foot_frame(model, side)
        if frame is None:
            checks.err((*key, "feet", side, "frame"), _no_foot_frame(side, model))
        else:
            checks.frame((*key, "feet", side, "frame"), frame)
        if checks.contact((*key, "feet", side, "contact"), foot.contact):
            _check_open_loop_landing(spec, key, foot.contact, checks)
    transfer = spec.transfer
    if "blend" in transfer.model_fields_set and transfer.profile != "even":
        # only the even profile has a blend: one given with another would do nothing
        checks.err(
            (*key, "transfer", "blend"),
            f"the '{transfer.profile}' profile has no blend fraction; valid with "
            "profile = 'even', or leave blend out",
            at_key=True,
        )
    if spec.footsteps is not None:
        last = 0.0
        for i, st in enumerate(spec.footsteps):
            if st.time is not None:
                if st.time <= last:
                    checks.err(
                        (*key, "footsteps", i, "time"),
                        f"footstep times must increase ({st.time:g} s ≤ {last:g} s)",
                    )
                last = st.time
            else:
                last += spec.step_duration
        n_end = last
    else:
        steps = spec.generator.steps if spec.generator is not None else 0
        n_end = steps * spec.step_duration
    start = checks.activation_time(str(key[-1]))
    if start is not None:
        checks.time(key, start + spec.start + n_end, "the last step ends")


def _check_open_loop_landing(spec: WalkSpec, key: Key, contact: str, checks: Checks) -> None:
    """A measured touch-down on open-loop position servos needs the foot's contact damped.

    The controller then reads its own integrated state, in which nothing stops a foot
    that lands while its reference still descends (the approach, module docstring): eq. 5
    alone (``J v̇ + J̇ v = 0``) keeps that velocity, so the model's stance foot sinks
    through its ground at the approach speed and the servos lift the real robot with it
    (docs/simulation.md, "walk_position: servos on the walk"). The contact's damping ``K``
    (``J v̇ + J̇ v = −K J v``) brings it to rest."""
    scenario = checks.scenario
    actuation = scenario.actuation
    if spec.swing.touch_down != "measured" or actuation.mode != "position":
        return
    if actuation.feedback != "open_loop" or scenario.contacts[contact].damping > 0.0:
        return
    checks.err(
        ("contacts", contact),
        f"walk '{key[-1]}' lands this foot at its measured touch-down on open-loop "
        "position servos (actuation.feedback = 'open_loop'), where an undamped contact "
        "keeps the landing foot's descent in the controller's own state: set damping "
        "(1/s, e.g. 50) or the walk's swing.touch_down = 'planned'",
        at_key=True,
    )


def _levels(spec: WalkSpec) -> Iterable[tuple[Key, int]]:
    yield ("swing", "level"), spec.swing.level


def _build(name: str, spec: WalkSpec, ctx: BuildContext) -> WalkBehaviour:
    return WalkBehaviour(name, spec, ctx)


KIND = register_task_kind(
    TaskKind(name="walk", spec=WalkSpec, build=_build, check=_check, levels=_levels)
)

__all__ = [
    "APPROACH_TIME",
    "DESCENT_SPEED",
    "EARLY_TOUCH_WINDOW",
    "KIND",
    "SOLE_BOX_CENTRE",
    "TOUCH_DOWN_LOAD",
    "TOUCH_DOWN_TOLERANCE",
    "FootstepSpec",
    "WalkBehaviour",
    "WalkSpec",
    "approach_offset",
    "build_plan",
    "force_weight",
    "log_ramp",
]
