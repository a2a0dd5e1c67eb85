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
  forces shift between the feet with the ZMP reference (:func:`force_weight`;
  the moment balance the QP enforces decides the exact split). It is clipped to
  ``[1, W_max]``
  (``W_max`` = :data:`lqpscen.tasks.behaviour.RELEASE_FORCE_WEIGHT`): 1 while the
  foot carries half the load or more, growing as its share vanishes before
  lift-off and falling from ``W_max`` after touch-down. On top, a log ramp over
  ``swing.contact_ramp`` seconds takes ``W`` to ``W_max`` just before lift-off and
  from ``W_max`` just after touch-down, so the force is (close to) zero when the
  contact switches and the torques stay continuous.

  A foot that has not reached the ground at its planned touch-down (its sole still
  more than :data:`TOUCH_DOWN_TOLERANCE` above its landing height, measured) keeps
  its contact off and its reference continues down at :data:`DESCENT_SPEED` until it
  does; the contact is switched on then, with the force weight at ``W_max``. A foot
  that the ground already pushes (the simulator's normal force on it above
  :data:`EARLY_TOUCH_FORCE`) within :data:`EARLY_TOUCH_WINDOW` of its planned
  touch-down has landed early: its contact comes on then, at ``W_max`` until the
  planned touch-down, so the swing task does not lift it off the ground again.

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
from lqpscen.walk.preview import CartTableState, PreviewController, PreviewStep, PreviewTracker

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

#: A foot counts as landed once its sole frame is within this height of its landing
#: pose (m).
TOUCH_DOWN_TOLERANCE = 0.002

#: Speed (m/s) at which a late foot's reference keeps descending after its planned
#: touch-down, until it lands.
DESCENT_SPEED = 0.05

#: A swinging foot on which the simulator measures more than this normal force (N)
#: within :data:`EARLY_TOUCH_WINDOW` seconds of its planned touch-down has landed early.
EARLY_TOUCH_FORCE = 5.0
EARLY_TOUCH_WINDOW = 0.1

#: Final double support and settle time of generated plans (s): the ZMP returns between
#: the feet, then stays there while the CoM comes to rest.
FINAL_DOUBLE_SUPPORT = 0.6
SETTLE_TIME = 0.8


def force_weight(share: float, w_max: float = RELEASE_FORCE_WEIGHT) -> float:
    """Force weight of a contact carrying the load share ``share`` ∈ [0, 1].

    ``W = 1/(2 s)`` clipped to ``[1, w_max]``. Forces split as ``1/W`` between the feet,
    so the lighter foot (share ``s < ½``, the other one has weight 1) takes
    ``s / (s + ½)`` of the load: ½ at ``s = ½``, 0 at ``s = 0``, monotonic and
    continuous in between; from half the load on the weight is 1 (the nominal
    regularisation)."""
    if share <= 0.5 / w_max:
        return w_max
    return min(w_max, max(1.0, 0.5 / share))


def log_ramp(u: float, w_max: float = RELEASE_FORCE_WEIGHT) -> float:
    """``w_max^u`` for ``u`` clipped to [0, 1]: 1 at 0, ``w_max`` at 1, geometric between
    (a force weight changes over decades, so it is ramped in its logarithm)."""
    return float(w_max ** min(1.0, max(0.0, u)))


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
    at construction, at rest; after a late touch-down, the landing pose lowered by
    ``DESCENT_SPEED (t − t_td)`` until the runtime sees the foot land. The sample is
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
        late = runtime.late_since(self.foot)
        if late is not None:
            z -= DESCENT_SPEED * max(0.0, t - late)
        T = np.array(((c, -s, 0.0, x), (s, c, 0.0, y), (0.0, 0.0, 1.0, z), (0.0, 0.0, 0.0, 1.0)))
        if late is not None:
            return RefSample(T, np.array((0.0, 0.0, -DESCENT_SPEED, 0.0, 0.0, 0.0)), self._zero)
        return RefSample(T, np.array((*v, 0.0, 0.0, yaw_rate)), np.array((*a, 0.0, 0.0, yaw_acc)))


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
        #: feet whose planned touch-down passed before they reached the ground: since when
        self._late: dict[Foot, float] = {}
        #: feet that landed late: when their contact came on (their ramp starts there)
        self._landed: dict[Foot, float] = {}
        #: feet that touched the ground before their planned touch-down: that touch-down
        self._early: dict[Foot, float] = {}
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
        self.update(t)
        self._watch_early_touches(t, observation)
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
        self._late.clear()
        self._landed.clear()
        self._early.clear()
        self.active = True

    def update(self, t: float) -> None:
        """Advance the preview to control time ``t`` and watch the feet land."""
        tracker = self.tracker
        if tracker is None:
            return
        half = 0.5 * self.dt
        while tracker.time < t - half:  # a skipped step (should not happen): catch up
            self._out = tracker.step()
        if abs(tracker.time - t) < half:
            self._out = tracker.step()
        self._watch_landings(t)

    def _watch_landings(self, t: float) -> None:
        """A foot whose planned touch-down has come is on the ground, or late until it is."""
        for foot in FEET:
            early = self._early.get(foot)
            if early is not None and early <= t + 1e-9:
                self._early.pop(foot)  # its planned touch-down: on the ground already
            td = self._planned_touch_down(foot, t)
            if td is None:
                continue
            if foot in self._late:
                if self._on_ground(foot, td):
                    self._late.pop(foot)
                    self._landed[foot] = t
                continue
            if self._landed.get(foot, -math.inf) >= td:
                continue  # this touch-down is handled
            if self._on_ground(foot, td):
                self._landed[foot] = td
            else:
                self._late[foot] = td

    def _watch_early_touches(self, t: float, observation: Observation) -> None:
        """A swinging foot that the ground already pushes (more than
        :data:`EARLY_TOUCH_FORCE`) in the last :data:`EARLY_TOUCH_WINDOW` seconds before
        its planned touch-down has landed: its contact comes on now, so that the swing
        task does not lift it off again and the contact does not come on at the planned
        time with the foot back in the air (docs/simulation.md). Its force weight stays
        ``W_max`` until that planned touch-down, so the load moves onto it as planned."""
        plan = self.plan
        if plan is None or not self.active:
            return
        for foot in FEET:
            if foot in self._early or foot in self._late or foot in plan.support_feet(t):
                continue
            times = self._touch_downs[foot]
            i = bisect.bisect_right(times, t + 1e-9)
            if i == len(times) or times[i] - t > EARLY_TOUCH_WINDOW:
                continue
            if observation.contact_fz.get(self.contact[foot], 0.0) > EARLY_TOUCH_FORCE:
                self._early[foot] = times[i]

    def _planned_touch_down(self, foot: Foot, t: float) -> float | None:
        """The plan's last touch-down of ``foot`` at or before ``t`` (s), if any."""
        times = self._touch_downs[foot]
        i = bisect.bisect_right(times, t + 1e-9)
        return times[i - 1] if i else None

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

    def late_since(self, foot: Foot) -> float | None:
        """Planned touch-down time of ``foot`` if it has not landed yet, else ``None``."""
        return self._late.get(foot)

    def swinging(self, foot: Foot, t: float) -> bool:
        """True while ``foot``'s contact is off (in the air by the plan, or late) and the
        walk task is active (once deactivated, its plan no longer drives the feet)."""
        if self.plan is None or not self.active:
            return False
        if foot in self._late:
            return True
        return foot not in self._early and foot not in self.phase_at(t).support_feet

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
            w = force_weight(plan.share_in(phase, foot, t))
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
        """When ``foot``'s contact last came on (planned touch-down, or a late landing)."""
        td = self._planned_touch_down(foot, t)
        landed = self._landed.get(foot)
        if landed is not None and td is not None and landed >= td:
            return landed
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
        checks.contact((*key, "feet", side, "contact"), foot.contact)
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


def _levels(spec: WalkSpec) -> Iterable[tuple[Key, int]]:
    yield ("swing", "level"), spec.swing.level


def _build(name: str, spec: WalkSpec, ctx: BuildContext) -> WalkBehaviour:
    return WalkBehaviour(name, spec, ctx)


KIND = register_task_kind(
    TaskKind(name="walk", spec=WalkSpec, build=_build, check=_check, levels=_levels)
)

__all__ = [
    "DESCENT_SPEED",
    "KIND",
    "SOLE_BOX_CENTRE",
    "FootstepSpec",
    "WalkBehaviour",
    "WalkSpec",
    "build_plan",
    "force_weight",
    "log_ramp",
]
