"""Scenario + robot → :class:`Program`: the tasks of each level with their
weight and stiffness schedules, the contacts, the events, the initial state.

The program is the runtime form of a scenario. At every control step the loop
(:mod:`lqpscen.control`) calls, in this order:

1. ``robot.update(state)`` and :meth:`Program.observe` with what the simulator
   measured (object poses, contact normal forces);
2. :meth:`Program.fire_events` — each event whose trigger holds fires once and
   applies its actions at that time (ramps start from the current values, so
   weights stay continuous);
3. :meth:`Program.levels` — the active tasks evaluated at ``t``, grouped by
   level (all in one group in weighted mode), each with its weight at ``t``;
   then :meth:`Program.sync_contacts` gives each contact's activation and force
   weight at ``t`` and :meth:`Program.closure_states` each grasp's, as the
   controller's per-step input.

Weights, stiffnesses and force weights at ``t`` are a pure function of ``t``
and of the events fired so far (:mod:`lqpscen.compile.schedule`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from lqpscen.compile.references import rotation_reference, rpy_matrix, vector_reference
from lqpscen.compile.schedule import ScalarSchedule
from lqpscen.constraints.closure import ClosureSpec, ClosureState
from lqpscen.constraints.contacts import ContactSpec, ContactState
from lqpscen.errors import CompileError, unknown_name
from lqpscen.model import LimitOverride, Robot, State
from lqpscen.model.objects import ObjectBody
from lqpscen.qp.controller import ControllerSettings
from lqpscen.solve import SolverSettings
from lqpscen.spec import models as sm
from lqpscen.tasks import (
    ComTask,
    FrameOrientationTask,
    FramePoseTask,
    FramePositionTask,
    JointTask,
    PostureTask,
    Task,
    TaskTerm,
)
from lqpscen.tasks.frame_pose import PoseReference
from lqpscen.tasks.references import Fixed

if TYPE_CHECKING:
    from lqpscen.sim.world import Box, Cylinder, Sphere

FloatArray = NDArray[np.float64]


class WalkRuntime(Protocol):
    """What the program needs from a walk task's runtime (:mod:`lqpscen.compile.walk`).

    Built as ``WalkRuntime(name, spec: sm.WalkTask, program)`` while the program is
    compiled (``program.robot`` updated at the initial state, ``program.contacts``
    built); ``com_task`` is the task of the walk's own slot (its reference follows
    the preview controller), ``frames`` the frames it controls (for the trace)."""

    name: str
    com_task: Task
    frames: tuple[str, ...]

    def extra_slots(self) -> list[TaskSlot]:
        """Further tasks the walk adds (swing feet), named ``<walk>/<part>``."""
        ...

    def start(self, t: float) -> None:
        """The walk task becomes active at ``t``: its plan's times count from here."""
        ...

    def update(self, t: float) -> None:
        """Advance to control time ``t`` (once per step; robot updated, world observed)."""
        ...

    def contact_overrides(self, t: float) -> dict[str, tuple[bool, float]]:
        """Feet contacts the plan drives at ``t``: name → (active, force weight)."""
        ...


#: Depth (m) by which ``on_ground`` starts the lowest contact points inside the ground,
#: so that every standing contact touches from the first step whatever the rounding.
INITIAL_PENETRATION = 1e-4

#: Force weight a contact is ramped to before it is deactivated (and from which an
#: activated one starts): αf·W on its forces makes the QP move the load elsewhere.
RELEASE_FORCE_WEIGHT = 1e4


# --------------------------------------------------------------------------- robot


def object_shape(o: sm.WorldObject) -> Box | Sphere | Cylinder:
    """A world object's shape (spec) as the simulator's shape value (m)."""
    from lqpscen.sim.world import Box, Cylinder, Sphere

    if o.shape.box is not None:
        return Box(size=o.shape.box)  # type: ignore[arg-type]
    if o.shape.sphere is not None:
        return Sphere(radius=o.shape.sphere)
    if o.shape.cylinder is not None:
        return Cylinder(radius=o.shape.cylinder.radius, length=o.shape.cylinder.length)
    # the language requires exactly one shape, so a validated spec never gets here
    raise CompileError(f"object '{o.name}' has no shape")  # pragma: no cover


def held_objects(scenario: sm.Scenario) -> list[ObjectBody]:
    """The free objects some event grasps, as bodies of the controller's model.

    Only those join the model: an object nobody holds never acts on the robot, so
    leaving it out keeps every other scenario's model (and trace) exactly as it was.
    Inertia: the uniform-density inertia of the shape, the same as the simulator's."""
    names = {g.point.split(".", 1)[0] for ev in scenario.events for g in (ev.grasp or [])} | {
        name for ev in scenario.events for name in (ev.release or [])
    }
    out: list[ObjectBody] = []
    for o in scenario.world.objects:
        if o.name not in names or o.fixed or o.mass is None:
            continue
        shape = object_shape(o)
        out.append(
            ObjectBody(
                o.name,
                float(o.mass),
                shape.inertia(float(o.mass)),
                points={k: np.asarray(v, dtype=float) for k, v in o.points.items()},
                position=np.asarray(o.pose.position, dtype=float),
                rotation=rpy_matrix(o.pose.rpy),
            )
        )
    return out


def load_robot(scenario: sm.Scenario, base_dir: Path | None = None) -> Robot:
    """The scenario's robot in Pinocchio, with its limit overrides applied and the
    objects it may hold appended (:func:`held_objects`)."""
    spec = scenario.robot
    objects = held_objects(scenario)
    overrides = {
        joint: LimitOverride(
            q_min=None if lim.position is None else lim.position[0],
            q_max=None if lim.position is None else lim.position[1],
            v_max=lim.velocity,
            tau_max=lim.torque,
        )
        for joint, lim in spec.limits.items()
    }
    floating = spec.base == "floating"
    if spec.urdf is not None:
        path = Path(spec.urdf)
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        return Robot.from_urdf(
            path, floating_base=floating, limit_overrides=overrides, objects=objects
        )
    return Robot.icub(floating_base=floating, limit_overrides=overrides, objects=objects)


def quat_xyzw(R: FloatArray) -> FloatArray:
    """The unit quaternion (x, y, z, w) of a rotation matrix."""
    q = pin.Quaternion(R)
    q.normalize()
    return np.array([q.x, q.y, q.z, q.w])


def initial_state(scenario: sm.Scenario, robot: Robot) -> State:
    """The state at t = 0: the posture, and the base as ``robot.initial_base`` says.

    ``on_ground``: the posture is stood on the bodies of the initially active
    contacts (soles made flat), turned by ``rpy`` about the world z axis through
    the origin (only the yaw is used), moved to ``position``'s x, y, and lowered
    until the lowest active contact point is :data:`INITIAL_PENETRATION` below the
    ground height.
    """
    spec = scenario.robot
    base = spec.initial_base
    posture = dict(spec.initial_posture)
    if not robot.floating_base:
        return robot.state_from_posture(posture)
    R_cmd = rpy_matrix(base.rpy)
    if not base.on_ground:
        return robot.state_from_posture(posture, base.position, quat_xyzw(R_cmd))
    ground = scenario.simulation.ground.height
    active = [c for c in scenario.contacts.values() if c.active]
    if not active:
        raise CompileError(
            "robot.initial_base.on_ground needs at least one initially active contact "
            "(the bodies the robot stands on)"
        )
    # the soles are made flat from the contacts whose points come from the collision
    # geometry; contacts that list their own points only take part in the lowering
    feet = tuple(dict.fromkeys(c.body for c in active if c.points is None))
    if feet:
        state = robot.standing_state(posture, feet=feet, ground_height=ground)
    else:
        state = robot.state_from_posture(posture)
    yaw = float(base.rpy[2])
    Rz = rpy_matrix([0.0, 0.0, yaw])
    q = state.q.copy()
    R0 = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
    q[3:7] = quat_xyzw(Rz @ R0)
    q[:3] = Rz @ q[:3]
    q[0] += base.position[0]
    q[1] += base.position[1]
    turned = State(q, state.v.copy())
    # re-lower: the turn about z keeps heights, but be exact about the lowest point
    robot.update(turned)
    point_sets = [
        (c.body, np.asarray(c.points, dtype=float))
        if c.points is not None
        else (robot.contact_points(c.body).frame, robot.contact_points(c.body).points)
        for c in active
    ]
    lowest = min(
        float(np.min(robot.points_kinematics(frame, pts).positions[:, 2]))
        for frame, pts in point_sets
    )
    # a hair into the ground: points exactly at z = 0 would make whether a foot touches
    # at the first step a matter of the last bit (and runs on two machines part there)
    q[2] += ground - lowest - INITIAL_PENETRATION
    return State(q, np.zeros(robot.nv_robot))


# --------------------------------------------------------------------------- world


@dataclass
class WorldState:
    """What the simulator measured this step that tasks and conditions read.

    ``objects``: name → (position (3,), rotation (3, 3), linear velocity (3,),
    angular velocity (3,)), world axes; ``contact_fz``: contact name → total
    normal force the simulator applies on that contact's body (N).
    """

    objects: dict[str, tuple[FloatArray, FloatArray, FloatArray, FloatArray]] = field(
        default_factory=dict
    )
    contact_fz: dict[str, float] = field(default_factory=dict)


# --------------------------------------------------------------------------- tasks


@dataclass
class TaskSlot:
    """One task of the program: its runtime object, level, schedules and state."""

    name: str
    kind: str
    task: Task
    level: int
    weight: ScalarSchedule
    stiffness: ScalarSchedule
    active: bool
    nominal_weight: float
    frames: tuple[str, ...] = ()
    deactivate_at: float | None = None

    def is_active(self, t: float) -> bool:
        if self.deactivate_at is not None and t >= self.deactivate_at:
            self.active = False
            self.deactivate_at = None
        return self.active


@dataclass
class ContactSlot:
    """A contact's runtime state: its controller spec, activation and force weight."""

    name: str
    spec: ContactSpec
    body: str
    active: bool
    weight: ScalarSchedule
    deactivate_at: float | None = None


@dataclass
class ClosureSlot:
    """A grasp of the scenario: the loop closure (eq. 8) between ``hand`` (a robot
    frame) and ``point`` (``object.point``, a frame of the object in the model).

    ``spec.frame_a`` is the hand, ``spec.frame_b`` the object point's frame, ``dofs``
    3 (ball) or 6 (weld). ``active`` whether the hand holds the point now, and
    ``offset_a`` the handle's position in the hand frame *at the instant of the
    grasp* (the hand is within the trigger's distance of the handle, not exactly on
    it: the closure keeps the points where they are, like the simulator's ball joint
    or weld, rather than snapping them together); both go to the controller as a
    :class:`ClosureState` at every step."""

    name: str
    spec: ClosureSpec
    hand: str
    object: str
    point: str
    active: bool = False
    offset_a: FloatArray | None = None


@dataclass(frozen=True)
class SimAction:
    """What the simulator must do for a fired event (the program cannot reach it; the
    loop executes these): ``kind`` 'grasp' — attach ``object`` to the robot link that
    carries frame ``frame``, with ball joints at ``points`` (world, m) or a weld when
    ``points`` is None — or 'release' — detach ``object``."""

    kind: str
    object: str
    frame: str = ""
    points: tuple[tuple[float, float, float], ...] | None = None


@dataclass(frozen=True)
class FiredEvent:
    """An event that fired: when, its label, a text per action applied, and what the
    simulator must do for it (grasps and releases, in order)."""

    time: float
    name: str
    actions: tuple[str, ...]
    sim_actions: tuple[SimAction, ...] = ()


@dataclass
class _EventSlot:
    index: int
    label: str
    spec: sm.Event
    fired: bool = False


class Program:
    """The compiled scenario; see the module docstring for the per-step protocol."""

    def __init__(self, scenario: sm.Scenario, robot: Robot, base_dir: Path | None = None):
        self.scenario = scenario
        self.robot = robot
        self.world = WorldState()
        ctrl = scenario.controller
        self.mode = ctrl.mode
        self.settings = ControllerSettings(
            mode=ctrl.mode,
            dt=ctrl.dt,
            horizon=ctrl.joint_limits.horizon,
            joint_limits=ctrl.joint_limits.enabled,
            velocity_limits=ctrl.velocity_limits.enabled,
            torque_regularisation=ctrl.regularisation.torque,
            force_regularisation=ctrl.regularisation.force,
            solver=SolverSettings.from_mapping(
                {
                    "backend": ctrl.solver.backend,
                    "eps_abs": ctrl.solver.eps_abs,
                    "eps_rel": ctrl.solver.eps_rel,
                    "max_iter": ctrl.solver.max_iter,
                    "screening": ctrl.solver.warm_start,
                }
            ),
        )
        sim_dt = scenario.simulation.dt
        ratio = ctrl.dt / sim_dt
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise CompileError(
                f"controller.dt ({ctrl.dt} s) must be a whole multiple of simulation.dt "
                f"({sim_dt} s)"
            )
        self.substeps = int(round(ratio))
        self.initial_state = initial_state(scenario, robot)
        robot.update(self.initial_state)
        self.contacts: dict[str, ContactSlot] = {}
        for name, c in scenario.contacts.items():
            if c.points is not None:
                frame, points = c.body, np.asarray(c.points, dtype=float)
                robot.frame_id(frame)
            else:
                cps = robot.contact_points(c.body)
                frame, points = cps.frame, cps.points
            spec = ContactSpec(
                name=name,
                frame=frame,
                points=points,
                friction=c.friction,
                facets=c.facets,
                active=c.active,
                normal=np.asarray(c.normal, dtype=float),
            )
            self.contacts[name] = ContactSlot(name, spec, c.body, c.active, ScalarSchedule(1.0))
        self.tasks: dict[str, TaskSlot] = {}
        #: walk tasks' runtimes (preview control, swing feet, contact switches), by task name
        self.walks: dict[str, WalkRuntime] = {}
        for name, t in scenario.tasks.items():
            self.tasks[name] = self._build_task(name, t)
        for walk in self.walks.values():
            for slot in walk.extra_slots():
                self.tasks[slot.name] = slot
            if self.tasks[walk.name].active:
                walk.start(0.0)
        self._events = [
            _EventSlot(i, e.name or f"event{i}", e) for i, e in enumerate(scenario.events)
        ]
        #: the grasps of the events, one loop closure each (inactive until grasped)
        self.closures: dict[str, ClosureSlot] = {}
        for e in scenario.events:
            for g in e.grasp or []:
                cname = closure_name(g.hand, g.point)
                if cname in self.closures:
                    continue
                obj = g.point.split(".", 1)[0]
                if obj not in robot.objects:
                    raise CompileError(
                        f"grasp of '{g.point}': object '{obj}' is not a free object of the "
                        f"controller's model (free objects held: {', '.join(robot.objects) or 'none'})"
                    )
                robot.frame_id(g.hand)
                self.closures[cname] = ClosureSlot(
                    cname,
                    ClosureSpec(
                        cname,
                        frame_a=g.hand,
                        frame_b=g.point,
                        dofs=6 if g.joint == "weld" else 3,
                        active=False,
                    ),
                    g.hand,
                    obj,
                    g.point,
                )
        self._pending: list[SimAction] = []

    # ------------------------------------------------------------------ building
    def _build_task(self, name: str, spec: Any) -> TaskSlot:
        robot = self.robot
        kp, kd = spec.stiffness, spec.damping
        frames: tuple[str, ...] = ()
        task: Task
        if isinstance(spec, sm.PostureTask | sm.JointTask):
            joints = (
                [spec.joint]
                if isinstance(spec, sm.JointTask)
                else list(spec.joints or robot.joint_names)
            )
            q0 = robot.joint_positions(self.initial_state)[robot.joint_indices(joints)].copy()
            ref = self._joint_reference(spec.position, joints, q0, 0.0)
            if isinstance(spec, sm.JointTask):
                task = JointTask(name, robot, ref, joint=spec.joint, kp=kp, kd=kd)
            else:
                task = PostureTask(name, robot, ref, joints=joints, kp=kp, kd=kd)
        elif isinstance(spec, sm.FrameTask):
            frames = (spec.frame,)
            task = self._frame_task(name, spec, kp, kd)
        elif isinstance(spec, sm.ComTask):
            c0 = robot.com().copy()
            ref = (
                Fixed(c0)
                if spec.position is None
                else vector_reference(spec.position, current=c0, t0=0.0, resolve=self.point)
            )
            task = ComTask(name, robot, ref, kp=kp, kd=kd, mask=[a in spec.axes for a in "xyz"])
        elif isinstance(spec, sm.WalkTask):
            from lqpscen.compile.walk import WalkRuntime as _Walk

            walk = _Walk(name, spec, self)
            self.walks[name] = walk
            task = walk.com_task
            frames = walk.frames
        else:  # pragma: no cover - the language's union is closed
            raise CompileError(f"task '{name}': unsupported kind {getattr(spec, 'kind', '?')}")
        return TaskSlot(
            name=name,
            kind=spec.kind,
            task=task,
            level=spec.level,
            weight=ScalarSchedule(spec.weight),
            stiffness=ScalarSchedule(spec.stiffness),
            active=spec.active,
            nominal_weight=spec.weight,
            frames=frames,
        )

    def _joint_reference(
        self, ref: Any, joints: Sequence[str], current: FloatArray, t0: float
    ) -> Any:
        if ref is None:
            return Fixed(current)
        index = {j: i for i, j in enumerate(joints)}

        def convert(value: Any) -> FloatArray:
            if isinstance(value, Mapping):
                out = current.copy()
                for joint, angle in value.items():
                    if joint not in index:
                        raise CompileError(unknown_name("joint of this task", joint, joints))
                    out[index[joint]] = float(angle)
                return out
            return np.atleast_1d(np.asarray(value, dtype=float))

        return vector_reference(ref, current=current, t0=t0, convert=convert)

    def _frame_task(self, name: str, spec: sm.FrameTask, kp: float, kd: float | None) -> Task:
        robot = self.robot
        pose = robot.frame_pose(spec.frame)
        p0, R0 = pose.translation.copy(), pose.rotation.copy()
        pmask = [a in spec.position_axes for a in "xyz"]
        omask = [a in spec.orientation_axes for a in "xyz"]
        if spec.position is not None and spec.orientation is not None:
            ref = PoseReference(
                vector_reference(spec.position, current=p0, t0=0.0, resolve=self.point),
                rotation_reference(spec.orientation, current=R0, t0=0.0, resolve=self.rotation),
            )
            return FramePoseTask(
                name, robot, ref, frame=spec.frame, kp=kp, kd=kd, mask=pmask + omask
            )
        if spec.position is not None:
            pref = vector_reference(spec.position, current=p0, t0=0.0, resolve=self.point)
            return FramePositionTask(name, robot, pref, frame=spec.frame, kp=kp, kd=kd, mask=pmask)
        oref = rotation_reference(spec.orientation, current=R0, t0=0.0, resolve=self.rotation)
        return FrameOrientationTask(name, robot, oref, frame=spec.frame, kp=kp, kd=kd, mask=omask)

    # ------------------------------------------------------------------ points
    def point(self, name: str) -> tuple[FloatArray, FloatArray]:
        """Position and velocity (world, m, m/s) of a robot frame, an object or an
        object point ('box.left_handle'), as measured this step."""
        obj, _, pt = name.partition(".")
        spec = self.scenario.world.object(obj)
        if spec is None:
            pose = self.robot.frame_pose(name)
            return pose.translation.copy(), self.robot.frame_velocity(name)[:3].copy()
        p, R, v, w = self._object(obj)
        if not pt:
            return p, v
        if pt not in spec.points:
            raise CompileError(unknown_name(f"point of object '{obj}'", pt, spec.points))
        r = R @ np.asarray(spec.points[pt], dtype=float)
        return p + r, v + np.cross(w, r)

    def rotation(self, name: str) -> tuple[FloatArray, FloatArray]:
        """Rotation and angular velocity (world) of a robot frame or an object."""
        if self.scenario.world.object(name) is not None:
            _, R, _, w = self._object(name)
            return R, w
        pose = self.robot.frame_pose(name)
        return pose.rotation.copy(), self.robot.frame_velocity(name)[3:].copy()

    def _object(self, name: str) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        if name in self.world.objects:
            return self.world.objects[name]
        spec = self.scenario.world.object(name)
        if spec is None:
            raise CompileError(
                unknown_name("object", name, [o.name for o in self.scenario.world.objects])
            )
        zero = np.zeros(3)
        return np.asarray(spec.pose.position, dtype=float), rpy_matrix(spec.pose.rpy), zero, zero

    # ------------------------------------------------------------------ per step
    def observe(self, world: WorldState) -> None:
        """This step's measurements of the world. Call it *before* ``robot.update`` of
        the simulator's (robot-only) state: the held objects' poses and velocities
        measured here complete the state of the controller's model."""
        self.world = world
        for name in self.robot.objects:
            if name in world.objects:
                p, R, v, w = world.objects[name]
                self.robot.set_object_state(name, p, R, v, w)

    @property
    def closure_specs(self) -> list[ClosureSpec]:
        """The loop closures the controller must know (the grasps of the events)."""
        return [c.spec for c in self.closures.values()]

    def fire_events(self, t: float) -> list[FiredEvent]:
        """Fire, once each, the events whose trigger holds at ``t``; apply their actions."""
        fired: list[FiredEvent] = []
        for ev in self._events:
            if ev.fired:
                continue
            spec = ev.spec
            due = (spec.at is not None and t >= spec.at - 1e-9) or (
                spec.when is not None and self._holds(spec.when, t)
            )
            if due:
                ev.fired = True
                self._pending = []
                done = tuple(self._apply(spec, t))
                fired.append(FiredEvent(t, ev.label, done, tuple(self._pending)))
        return fired

    def _holds(self, cond: Any, t: float) -> bool:
        if isinstance(cond, sm.AllCondition):
            return all(self._holds(c, t) for c in cond.all)
        if isinstance(cond, sm.AnyCondition):
            return any(self._holds(c, t) for c in cond.any)
        if isinstance(cond, sm.AfterCondition):
            return t >= cond.after
        if isinstance(cond, sm.DistanceCondition):
            a, b = (self.point(n)[0] for n in cond.distance)
            d = float(np.linalg.norm(a - b))
            return d < cond.below if cond.below is not None else d > float(cond.above or 0.0)
        if isinstance(cond, sm.TaskErrorCondition):
            slot = self.tasks[cond.task_error]
            term = slot.task.evaluate(self.robot, t)
            return float(np.linalg.norm(term.error)) < cond.below
        if isinstance(cond, sm.ContactForceCondition):
            fz = self.world.contact_fz.get(cond.contact_force, 0.0)
            return fz > cond.above if cond.above is not None else fz < float(cond.below or 0.0)
        raise CompileError(f"unsupported condition {type(cond).__name__}")  # pragma: no cover

    def _apply(self, ev: sm.Event, t: float) -> list[str]:
        done: list[str] = []
        for obj in ev.release or []:
            done.append(self._release(obj))
        for g in ev.grasp or []:
            done.append(self._grasp(self.closures[closure_name(g.hand, g.point)]))
        for item in ev.deactivate or []:
            name, over, easing = _switch(item)
            done.append(self._switch(name, False, t, over, easing))
        for item in ev.activate or []:
            name, over, easing = _switch(item)
            done.append(self._switch(name, True, t, over, easing))
        for name, level in (ev.set_level or {}).items():
            self.tasks[name].level = level
            done.append(f"level {name} = {level}")
        for name, ramp in (ev.set_weight or {}).items():
            slot = self.tasks[name]
            slot.weight.ramp_to(t, ramp.to, ramp.over, ramp.ease)
            slot.nominal_weight = ramp.to
            done.append(f"weight {name} → {ramp.to:g} over {ramp.over:g} s ({ramp.ease})")
        for name, ramp in (ev.set_stiffness or {}).items():
            self.tasks[name].stiffness.ramp_to(t, ramp.to, ramp.over, ramp.ease)
            done.append(f"stiffness {name} → {ramp.to:g} over {ramp.over:g} s ({ramp.ease})")
        for name, change in (ev.set_target or {}).items():
            self._retarget(self.tasks[name], change, t)
            done.append(f"target {name}")
        return done

    def _grasp(self, slot: ClosureSlot) -> str:
        """Activate the closure, keeping hand and handle where they are now (robot
        updated at this step's state, objects included)."""
        spec = slot.spec
        hand = self.robot.frame_pose(slot.hand)
        p_point = self.robot.frame_pose(slot.point).translation
        slot.offset_a = hand.rotation.T @ (p_point - hand.translation)
        slot.active = True
        points = None if spec.dofs == 6 else (tuple(float(c) for c in p_point),)
        self._pending.append(SimAction("grasp", slot.object, slot.hand, points))  # type: ignore[arg-type]
        gap = float(np.linalg.norm(p_point - hand.translation))
        kind = "weld" if spec.dofs == 6 else "ball joint"
        return f"grasp {slot.point} with {slot.hand} ({kind}, {gap * 1e3:.1f} mm apart)"

    def _release(self, obj: str) -> str:
        held = [c for c in self.closures.values() if c.object == obj and c.active]
        for c in held:
            c.active = False
        if not held:  # nothing to let go of: the simulator holds nothing either
            return f"release {obj} (not held)"
        self._pending.append(SimAction("release", obj))
        return f"release {obj} ({', '.join(c.hand for c in held)})"

    def _switch(self, name: str, on: bool, t: float, over: float, easing: str) -> str:
        if name in self.tasks:
            slot = self.tasks[name]
            if on:
                if not slot.active:
                    slot.weight.ramp_to(t, 0.0, 0.0)
                    if name in self.walks:
                        self.walks[name].start(t)
                slot.active, slot.deactivate_at = True, None
                slot.weight.ramp_to(t, slot.nominal_weight, over, easing)
            else:
                slot.weight.ramp_to(t, 0.0, over, easing)
                slot.deactivate_at = t + over
            return f"{'activate' if on else 'deactivate'} task {name} over {over:g} s"
        c = self.contacts[name]
        # a force weight spans 1 → RELEASE_FORCE_WEIGHT (four decades): slide it geometrically,
        # whatever the easing, so the load leaves (or reaches) the contact evenly over `over`
        log = "log"
        if on:
            c.active, c.deactivate_at = True, None
            c.weight.ramp_to(t, RELEASE_FORCE_WEIGHT if over > 0 else 1.0, 0.0)
            c.weight.ramp_to(t, 1.0, over, log)
        else:
            c.weight.ramp_to(t, RELEASE_FORCE_WEIGHT, over, log)
            c.deactivate_at = t + over
            if over == 0.0:
                c.active, c.deactivate_at = False, None
        return f"{'activate' if on else 'deactivate'} contact {name} over {over:g} s"

    def _retarget(self, slot: TaskSlot, change: Any, t: float) -> None:
        task, robot = slot.task, self.robot
        if isinstance(task, PostureTask):  # JointTask is one
            joints = list(task.joints)
            current = task.current(robot)
            union = sm.JointRef if isinstance(task, JointTask) else sm.PostureRef
            ref = _parse_ref(change.position, union, slot.name)
            task.set_reference(self._joint_reference(ref, joints, current, t))
            return
        if isinstance(task, ComTask):
            ref = _parse_ref(change.position, sm.PositionRef, slot.name)
            task.set_reference(
                vector_reference(ref, current=task.current(robot), t0=t, resolve=self.point)
            )
            return
        frame = slot.frames[0]
        pose = robot.frame_pose(frame)
        pos = ori = None
        if change.position is not None:
            ref = _parse_ref(change.position, sm.PositionRef, slot.name)
            pos = vector_reference(ref, current=pose.translation.copy(), t0=t, resolve=self.point)
        if change.orientation is not None:
            ref = _parse_ref(change.orientation, sm.OrientationRef, slot.name)
            ori = rotation_reference(ref, current=pose.rotation.copy(), t0=t, resolve=self.rotation)
        if isinstance(task, FramePoseTask):
            old = task.reference
            if not isinstance(old, PoseReference):  # pragma: no cover
                raise CompileError(f"task '{slot.name}': pose task without a pose reference")
            task.set_reference(PoseReference(pos or old.position, ori or old.orientation))
        elif isinstance(task, FramePositionTask) and pos is not None:
            task.set_reference(pos)
        elif isinstance(task, FrameOrientationTask) and ori is not None:
            task.set_reference(ori)
        else:
            raise CompileError(
                f"task '{slot.name}': set_target gives "
                f"{'position' if pos is not None else 'orientation'}, which this task does not "
                "control"
            )

    def levels(self, t: float) -> tuple[list[list[tuple[TaskTerm, float]]], dict[str, TaskTerm]]:
        """The active tasks at ``t``, evaluated, grouped by level (one group in weighted
        mode); also every active task's term by name (for the trace)."""
        by_level: dict[int, list[tuple[TaskTerm, float]]] = {}
        terms: dict[str, TaskTerm] = {}
        for name, walk in self.walks.items():
            if self.tasks[name].is_active(t):
                walk.update(t)
        for slot in self.tasks.values():
            if not slot.is_active(t):
                continue
            slot.task.kp = slot.stiffness.value(t)
            term = slot.task.evaluate(self.robot, t)
            terms[slot.name] = term
            w = slot.weight.value(t)
            if w <= 0.0:
                continue
            level = 0 if self.mode == "weighted" else slot.level
            by_level.setdefault(level, []).append((term, w))
        if self.mode == "weighted":
            return [by_level.get(0, [])], terms
        # empty levels (all their tasks inactive) are dropped: they constrain nothing
        return [by_level[k] for k in sorted(by_level)], terms

    def sync_contacts(self, t: float) -> dict[str, ContactState]:
        """Every contact's activation and force weight at ``t``, for the controller."""
        states: dict[str, ContactState] = {}
        overrides: dict[str, tuple[bool, float]] = {}
        for name, walk in self.walks.items():
            if self.tasks[name].active:
                overrides.update(walk.contact_overrides(t))
        for c in self.contacts.values():
            if c.deactivate_at is not None and t >= c.deactivate_at:
                c.active, c.deactivate_at = False, None
            if c.name in overrides:  # the walk's plan decides its feet's contacts
                c.active, w = overrides[c.name]
                # kept in the slot too: the loop's contact-lost check reads it, and a foot
                # taking or shedding its load (weight > 1) is not expected to carry force
                c.weight = ScalarSchedule(w)
                states[c.name] = ContactState(c.active, w)
                continue
            states[c.name] = ContactState(c.active, c.weight.value(t))
        return states

    def closure_states(self) -> dict[str, ClosureState]:
        """Every grasp's closure state now, for the controller."""
        return {c.name: ClosureState(c.active, c.offset_a) for c in self.closures.values()}

    @property
    def duration(self) -> float:
        return self.scenario.scenario.duration


def closure_name(hand: str, point: str) -> str:
    """The name of the closure of a grasp (trace columns ``closure/<name>/x|y|z``)."""
    return f"{hand}-{point}"


def _switch(item: Any) -> tuple[str, float, str]:
    if isinstance(item, str):
        return item, 0.0, "smoothstep"
    return item.name, item.over, item.ease


def _parse_ref(value: Any, union: Any, task: str) -> Any:
    """Validate a raw target change against the reference union of the task's kind."""
    from pydantic import TypeAdapter, ValidationError

    if not isinstance(value, Mapping):
        value = {"target": value}
    try:
        return TypeAdapter(union).validate_python(dict(value))
    except ValidationError as exc:  # semantic validation should have caught it
        raise CompileError(f"task '{task}': bad set_target reference: {exc}") from None


__all__ = [
    "ClosureSlot",
    "ContactSlot",
    "FiredEvent",
    "Program",
    "SimAction",
    "TaskSlot",
    "WorldState",
    "closure_name",
    "held_objects",
    "initial_state",
    "load_robot",
]
