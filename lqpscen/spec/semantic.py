"""Semantic checks of a structurally valid scenario against its robot and itself.

Checked: the robot loads; joints, frames and bodies exist; contact bodies have
collision geometry when their points are taken from it; initial postures lie
within the position limits; the simulation step is not below the smallest one and
the run fits the step budget (:class:`~lqpscen.spec.limits.Limits`); the control
period is a whole multiple of the simulation step; levels are contiguous from 0 (and all 0 in weighted mode);
references name existing frames, objects and object points, and their values
fit the task; events refer to existing tasks, contacts, objects and points;
times lie within the duration; 'log' easings have positive ends; two timed
events do not change the same thing over overlapping intervals.

Every finding is a located :class:`~lqpscen.errors.Diagnostic` (the key paths of
the model are the document's key paths).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from pydantic import TypeAdapter, ValidationError

from lqpscen.errors import Diagnostic, SpecError, did_you_mean, unknown_listed, unknown_name
from lqpscen.spec import models as m
from lqpscen.spec.kinds import constraint_kind, task_kind, task_kinds
from lqpscen.spec.limits import MAX_STEPS_ENV, MIN_SIMULATION_DT_ENV, Limits
from lqpscen.spec.loader import _message, _raw_path, dotted
from lqpscen.spec.pushes import NamedPush, scenario_pushes
from lqpscen.spec.realism_checks import check_realism
from lqpscen.spec.robot_names import RobotNames
from lqpscen.spec.source import Document, Key

_REF_ADAPTERS: dict[str, TypeAdapter[Any]] = {}

#: The reserved target name meaning "the value the task has when it becomes active".
INITIAL = "initial"


def reference_adapter(value_kind: str) -> TypeAdapter[Any]:
    """A validator of the references of one value kind (``position``, ``orientation``,
    ``joint``, ``posture``), cached."""
    if value_kind not in _REF_ADAPTERS:
        _REF_ADAPTERS[value_kind] = TypeAdapter(m.REFERENCE_UNIONS[value_kind])
    return _REF_ADAPTERS[value_kind]


def resolve_urdf(scenario: m.Scenario, builtin_urdf: str) -> str:
    """The URDF path of the scenario's robot: ``builtin_urdf`` for a built-in model, else
    its ``urdf`` relative to the scenario file."""
    if scenario.robot.urdf is None:
        return builtin_urdf
    p = Path(scenario.robot.urdf).expanduser()
    if not p.is_absolute() and scenario.source is not None:
        p = Path(scenario.source.path).parent / p
    return str(p)


class _Checker:
    def __init__(
        self, scenario: m.Scenario, robot: RobotNames | None, limits: Limits | None = None
    ) -> None:
        self.s = scenario
        self.robot = robot
        self.limits = limits if limits is not None else Limits.from_environment()
        doc = scenario._document
        self.doc: Document | None = doc if isinstance(doc, Document) else None
        self.path = scenario.source.path if scenario.source is not None else "<scenario>"
        self.found: list[Diagnostic] = []
        self.objects = {o.name: o for o in scenario.world.objects}
        self.duration = scenario.scenario.duration

    # ------------------------------------------------------------------ helpers

    def err(self, key: Key, message: str, at_key: bool = False) -> None:
        """A diagnostic at ``key`` whose message starts with the dotted key."""
        self.emit(key, f"{dotted(key)}: {message}", at_key)

    def emit(self, key: Key, message: str, at_key: bool = False) -> None:
        """A diagnostic at ``key`` with ``message`` as it is."""
        line, col = (0, 0)
        if self.doc is not None:
            pos = self.doc.positions
            line, col = pos.key(key) if at_key else pos.value(key)
        self.found.append(Diagnostic(self.path, line, col, message, dotted(key)))

    @property
    def scenario(self) -> m.Scenario:
        return self.s

    def contact(self, key: Key, name: str) -> bool:
        if name not in self.s.contacts:
            self.err(key, unknown_name("contact", name, self.s.contacts))
            return False
        return True

    def joint(self, key: Key, name: str) -> bool:
        if self.robot is not None and name not in self.robot.joints:
            self.err(key, unknown_listed("joint", name, self.robot.joints))
            return False
        return True

    def frame(self, key: Key, name: str) -> bool:
        if self.robot is not None and name not in self.robot.frames:
            self.err(key, unknown_listed("frame", name, self.robot.frames))
            return False
        return True

    def point(self, key: Key, name: str, *, object_point_only: bool = False) -> bool:
        """A robot frame, an object, 'object.point', or 'initial' (the value at activation)."""
        if name == INITIAL and not object_point_only:
            return True
        if "." in name:
            obj_name, pt = name.split(".", 1)
            obj = self.objects.get(obj_name)
            if obj is None:
                self.err(key, unknown_name("object", obj_name, self.objects))
                return False
            if pt not in obj.points:
                valid = ", ".join(obj.points) or "none defined"
                self.err(
                    key,
                    f"unknown point '{pt}' of object '{obj_name}'"
                    f"{did_you_mean(pt, obj.points)}; valid: {valid}",
                )
                return False
            return True
        if object_point_only:
            self.err(key, f"expected an object point 'object.point', got '{name}'")
            return False
        if name in self.objects:
            return True
        frames = self.robot.frames if self.robot is not None else frozenset()
        if self.robot is not None and name not in frames:
            choices = [*frames, *self.objects]
            self.err(key, f"unknown frame or object '{name}'{did_you_mean(name, choices)}")
            return False
        return True

    def time(self, key: Key, t: float, what: str = "fires") -> None:
        if t > self.duration + 1e-12:
            self.err(key, f"{what} at {t:g} s, after the end of the scenario ({self.duration:g} s)")

    # ------------------------------------------------------------------ sections

    def run(self) -> list[Diagnostic]:
        self.check_robot()
        self.check_timing()
        self.check_world()
        self.check_contacts()
        self.check_tasks()
        self.check_constraints()
        self.check_events()
        check_realism(self)  # model error, sensing, actuation
        return self.found

    def check_ignored_base_keys(self) -> None:
        """Keys of ``robot.initial_base`` that the configuration would silently ignore."""
        r = self.s.robot
        base = r.initial_base
        key: Key = ("robot", "initial_base")
        if r.base == "fixed":
            if "on_ground" in base.model_fields_set:
                self.err(
                    (*key, "on_ground"),
                    "a fixed base is welded where position and rpy put it; on_ground applies "
                    "to a floating base: remove it",
                    at_key=True,
                )
            return
        if not base.on_ground:
            return
        if base.position[2] != 0.0:
            self.err(
                (*key, "position"),
                f"with on_ground = true the height is computed (the active contacts touch the "
                f"ground), so z = {base.position[2]:g} m would be ignored: set it to 0 or "
                "on_ground = false",
            )
        if base.rpy[0] != 0.0 or base.rpy[1] != 0.0:
            self.err(
                (*key, "rpy"),
                f"with on_ground = true the robot stands on its contacts and only the yaw is "
                f"used, so roll {base.rpy[0]:g} and pitch {base.rpy[1]:g} rad would be "
                "ignored: set them to 0 or on_ground = false",
            )

    def check_robot(self) -> None:
        self.check_ignored_base_keys()
        r = self.s.robot
        if self.robot is None:
            return
        limits = dict(self.robot.limits)
        for j, lim in r.limits.items():
            if self.joint(("robot", "limits", j), j) and lim.position is not None:
                limits[j] = (lim.position[0], lim.position[1])
        posture = r.initial_posture
        if isinstance(posture, str):
            key: Key = ("robot", "initial_posture")
            srdf = getattr(self.robot.robot, "srdf", None)
            if srdf is None:
                self.err(
                    key,
                    f"'{posture}' would be a state of the robot's SRDF, but it has none (only "
                    "robot profiles with an SRDF do); give joint positions (rad by joint)",
                )
                return
            if posture not in srdf.states:
                valid = ", ".join(srdf.states) or "none"
                self.err(key, f"{unknown_name('SRDF state', posture, srdf.states)}; valid: {valid}")
                return
            for j, q in srdf.posture(posture, self.robot.joints).items():
                self._posture_in_limits(key, j, q, limits, f" (SRDF state '{posture}')")
            return
        for j, q in posture.items():
            if self.joint(("robot", "initial_posture", j), j):
                self._posture_in_limits(("robot", "initial_posture", j), j, q, limits)

    def _posture_in_limits(
        self, key: Key, j: str, q: float, limits: dict[str, tuple[float, float]], what: str = ""
    ) -> None:
        if j in limits:
            lo, hi = limits[j]
            if not lo <= q <= hi:
                self.err(
                    key,
                    f"{q:g} rad is outside the position limits [{lo:.4g}, {hi:.4g}] of '{j}'{what}",
                )

    def check_timing(self) -> None:
        c, sim = self.s.controller.dt, self.s.simulation.dt
        lim = self.limits
        if sim < lim.min_simulation_dt:
            self.err(
                ("simulation", "dt"),
                f"simulation step {sim!r} s is below the smallest allowed, "
                f"{lim.min_simulation_dt:g} s (set {MIN_SIMULATION_DT_ENV} to lower it)",
            )
        # Every number here is finite (the models), but a ratio of two may not be.
        steps = self.duration / sim
        if not math.isfinite(steps) or steps > lim.max_steps:
            shown = f"{steps:.3g}" if math.isfinite(steps) else "too many"
            self.err(
                ("scenario", "duration"),
                f"{self.duration!r} s at simulation.dt = {sim!r} s is {shown} simulation "
                f"steps, more than the budget of {lim.max_steps} (set {MAX_STEPS_ENV} "
                "to raise it)",
            )
        ratio = c / sim
        if not math.isfinite(ratio):
            pass  # the simulation step is out of range, reported above
        elif ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            self.err(
                ("controller", "dt"),
                f"control period {c:g} s must be a whole multiple of the simulation step {sim:g} s",
            )
        if c > self.duration:
            self.err(("controller", "dt"), f"control period {c:g} s exceeds the duration")

    def check_world(self) -> None:
        seen: dict[str, int] = {}
        frames = self.robot.frames if self.robot is not None else frozenset()
        for i, obj in enumerate(self.s.world.objects):
            key: Key = ("world", "objects", i, "name")
            if obj.name in seen:
                self.err(
                    key, f"duplicate object name '{obj.name}' (also objects[{seen[obj.name]}])"
                )
            seen.setdefault(obj.name, i)
            if obj.name in frames:
                self.err(key, f"object name '{obj.name}' is also a robot frame; rename the object")
            if obj.fixed and obj.mass is not None:
                self.err(("world", "objects", i, "mass"), "a fixed object has no mass; remove it")

    def check_contacts(self) -> None:
        for name, c in self.s.contacts.items():
            key: Key = ("contacts", name)
            if name in self.s.tasks:
                self.err(key, f"name '{name}' is used by a task and a contact", at_key=True)
            if self.robot is not None:
                if c.body not in self.robot.bodies:
                    self.err((*key, "body"), unknown_listed("body", c.body, self.robot.bodies))
                elif c.points is None and c.sole is None:
                    problem = self.robot.contact_problem(c.body)
                    if problem is not None:
                        self.err(
                            (*key, "body"), f"{problem}; or give the contact's 'points' or 'sole'"
                        )
            if math.sqrt(sum(x * x for x in c.normal)) < 1e-9:
                self.err((*key, "normal"), "the contact normal must not be zero")

    def _levels(self) -> Iterable[tuple[Key, int]]:
        for name, t in self.s.tasks.items():
            for sub, level in task_kind(t.kind).task_levels(t):
                yield ("tasks", name, *sub), level

    def check_tasks(self) -> None:
        levels = list(self._levels())
        key: Key
        if self.s.controller.mode == "weighted":
            for key, lv in levels:
                if lv != 0:
                    self.err(
                        key, f"level {lv} needs controller.mode = 'hierarchical' (weighted: 0)"
                    )
        else:
            used = sorted({lv for _, lv in levels})  # each at most MAX_LEVEL (the models)
            missing = [k for k in range(max(used, default=-1) + 1) if k not in used]
            if missing:
                first = next(k for k, lv in levels if lv > missing[0])
                self.err(
                    first,
                    f"levels must be contiguous from 0: no task at level "
                    f"{', '.join(map(str, missing))} (levels used: {', '.join(map(str, used))})",
                )
        for name, t in self.s.tasks.items():
            key = ("tasks", name)
            kind = task_kind(t.kind)
            if kind.check is not None:
                kind.check(t, key, self)
            for field, value_kind in kind.targets.items():
                self.check_ref(
                    (*key, field), getattr(t, field), value_kind, getattr(t, "joints", None)
                )

    def check_constraints(self) -> None:
        for name, c in self.s.constraints.items():
            kind = constraint_kind(c.kind)
            if kind.check is not None:
                kind.check(c, ("constraints", name), self)

    def check_ref(
        self, key: Key, ref: Any, kind: str, posture_joints: list[str] | None = None
    ) -> None:
        if ref is None:
            return
        target = getattr(ref, "target", None)
        if isinstance(target, str):
            if kind == "orientation" and "." in target:
                self.err((*key, "target"), "an orientation can follow a frame, not an object point")
            else:
                self.point((*key, "target"), target)
        if isinstance(
            ref,
            m.TrajectoryPosition | m.TrajectoryOrientation | m.TrajectoryJoint | m.TrajectoryScalar,
        ):
            self.time((*key, "duration"), ref.duration, "the trajectory ends")
        if isinstance(ref, m.TrajectoryPosture):
            self.time((*key, "duration"), ref.duration, "the trajectory ends")
        values: list[tuple[Key, Any]] = []
        if hasattr(ref, "waypoints"):
            last = -1.0
            for i, wp in enumerate(ref.waypoints):
                wkey: Key = (*key, "waypoints", i)
                if wp.time <= last:
                    self.err(
                        (*wkey, "time"),
                        f"waypoint times must increase ({wp.time:g} s ≤ {last:g} s)",
                    )
                last = wp.time
                self.time((*wkey, "time"), wp.time, "the waypoint is")
                values.append(((*wkey, "value"), wp.value))
            self._check_values(values, kind)
        if kind == "posture" and isinstance(target, dict):
            for j in target:
                if (
                    self.joint((*key, "target", j), j)
                    and posture_joints
                    and j not in posture_joints
                ):
                    self.err((*key, "target", j), f"joint '{j}' is not among the task's joints")

    def _check_values(self, values: list[tuple[Key, Any]], kind: str) -> None:
        adapter = reference_adapter(kind)
        for vkey, value in values:
            try:
                adapter.validate_python({"target": value})
            except ValidationError:
                what = {
                    "position": "[x, y, z] (m)",
                    "orientation": "[roll, pitch, yaw] (rad)",
                    "joint": "a number (rad)",
                    "scalar": "a number",
                    "posture": "a table of joint positions (rad)",
                }[kind]
                self.err(vkey, f"expected {what}")
                continue
            if kind == "posture" and isinstance(value, dict):
                for j in value:
                    self.joint((*vkey, j), j)

    def activation_time(self, task: str) -> float | None:
        t = self.s.tasks.get(task)
        if t is not None and t.active:
            return 0.0
        for ev in self.s.events:
            names = [a if isinstance(a, str) else a.name for a in ev.activate or []]
            if task in names:
                return ev.at
        return None

    # ------------------------------------------------------------------ events

    def check_events(self) -> None:
        grasped: set[str] = set()
        for ev in self.s.events:
            for g in ev.grasp or []:
                grasped.add(g.point.split(".", 1)[0])
        intervals: dict[tuple[str, str], list[tuple[float, float, Key]]] = {}
        switchable = {
            **{n: "task" for n in self.s.tasks},
            **{n: "contact" for n in self.s.contacts},
        }
        for i, ev in enumerate(self.s.events):
            key: Key = ("events", i)
            at = ev.at
            if at is not None:
                self.time((*key, "at"), at)
            if ev.when is not None:
                self.check_condition((*key, "when"), ev.when)

            def span(kind: str, name: str, over: float, k: Key, at: float | None = at) -> None:
                if at is None:
                    return
                intervals.setdefault((kind, name), []).append((at, at + over, k))
                if over > 0:
                    self.time((*k, "over"), at + over, "the transition ends")

            for j, released in enumerate(ev.release or []):
                k = (*key, "release", j)
                if released not in self.objects:
                    self.err(k, unknown_name("object", released, self.objects))
                elif released not in grasped:
                    self.err(k, f"object '{released}' is released but never grasped")
                span("grasp", released, 0.0, k)
            for j, g in enumerate(ev.grasp or []):
                k = (*key, "grasp", j)
                self.frame((*k, "hand"), g.hand)
                if self.point((*k, "point"), g.point, object_point_only=True):
                    obj = self.objects[g.point.split(".", 1)[0]]
                    if obj.fixed:
                        self.err(
                            (*k, "point"), f"object '{obj.name}' is fixed and cannot be grasped"
                        )
                    span("grasp", obj.name, 0.0, k)
            for action in ("deactivate", "activate"):
                for j, item in enumerate(getattr(ev, action) or []):
                    k = (*key, action, j)
                    name = item if isinstance(item, str) else item.name
                    over = 0.0 if isinstance(item, str) else item.over
                    nk = k if isinstance(item, str) else (*k, "name")
                    if name not in switchable:
                        self.err(nk, unknown_name("task or contact", name, switchable))
                        continue
                    span("switch", name, over, k)
            for task, level in (ev.set_level or {}).items():
                k = (*key, "set_level", task)
                if self.task(k, task):
                    if self.s.controller.mode == "weighted":
                        self.err(k, "set_level needs controller.mode = 'hierarchical'")
                    top = max((lv for _, lv in self._levels()), default=0)
                    if level > top + 1:
                        self.err(k, f"level {level} would leave a gap (highest level now {top})")
                    span("level", task, 0.0, k)
            for action in ("set_weight", "set_stiffness"):
                for task, ramp in (getattr(ev, action) or {}).items():
                    k = (*key, action, task)
                    if not self.task(k, task, at_key=True):
                        continue
                    if ramp.ease == "log":
                        t = self.s.tasks[task]
                        start = t.weight if action == "set_weight" else t.stiffness
                        if ramp.to <= 0 or start <= 0:
                            self.err(
                                (*k, "ease"),
                                "easing 'log' needs positive values at both ends; "
                                "use 'smoothstep' or 'cosine' to reach or leave 0",
                            )
                    span(action, task, ramp.over, k)
            for task, change in (ev.set_target or {}).items():
                k = (*key, "set_target", task)
                if self.task(k, task, at_key=True):
                    self.check_target_change(k, task, change)
                    span("target", task, 0.0, k)
            for j, push in enumerate(ev.push or []):
                k = (*key, "push", j)
                self.frame((*k, "body"), push.body)
                if at is not None:
                    self.time((*k, "duration"), at + push.duration, "the push ends")
        self.check_push_names()
        self.check_overlaps(intervals)

    def check_push_names(self) -> None:
        """Push names are unique: each names its trace columns ``push/<name>/*``."""
        first: dict[str, NamedPush] = {}
        for p in scenario_pushes(self.s):
            seen = first.setdefault(p.name, p)
            if seen is not p:
                k: Key = ("events", p.event, "push", p.index)
                where = f"events[{seen.event}].push[{seen.index}]"
                self.err(
                    (*k, "name") if p.spec.name else k,
                    f"push name '{p.name}' is already used by {where}; give each push a "
                    "distinct 'name'",
                )

    def task(self, key: Key, name: str, at_key: bool = True) -> bool:
        if name not in self.s.tasks:
            self.err(key, unknown_name("task", name, self.s.tasks), at_key=at_key)
            return False
        return True

    def check_target_change(self, key: Key, task: str, change: dict[str, Any]) -> None:
        t = self.s.tasks[task]
        allowed = task_kind(t.kind).targets
        valid = ", ".join(allowed) or "none"
        if not change:
            self.err(key, f"set_target needs a new reference: {valid}", at_key=True)
        for field, raw in change.items():
            fkey: Key = (*key, field)
            if field not in allowed:
                self.err(
                    fkey,
                    f"a {t.kind} task has no '{field}' reference; valid: {valid}",
                    at_key=True,
                )
                continue
            value_kind = allowed[field]
            try:
                ref = reference_adapter(value_kind).validate_python(raw)
            except ValidationError as exc:
                for e in exc.errors(include_url=False):
                    path, _ = _raw_path(tuple(e["loc"]), raw)
                    root = m.REFERENCE_UNIONS[value_kind]
                    msg, at = _message(e, path, root=root, prefix=fkey)
                    if isinstance(at, tuple):
                        self.emit(at, msg)
                    else:
                        self.emit((*fkey, *path), msg, at_key=at)
                continue
            self.check_ref(fkey, ref, value_kind, getattr(t, "joints", None))
            if getattr(ref, "start", "measured") == "reference":
                kind = task_kind(t.kind)
                if field not in kind.continues:
                    can = sorted(
                        f"{k.name}.{f}" for k in task_kinds().values() for f in k.continues
                    )
                    self.err(
                        (*fkey, "start"),
                        f"a {t.kind} task's '{field}' cannot continue its reference "
                        f"(start = 'reference'); valid for: {', '.join(can)}; or "
                        "start = 'measured'",
                    )
                elif getattr(ref, "profile", "min_jerk") != "min_jerk":
                    self.err(
                        (*fkey, "start"),
                        "start = 'reference' needs profile = 'min_jerk' (a linear move "
                        "cannot start moving); valid: min_jerk",
                    )

    def check_condition(self, key: Key, cond: Any) -> None:
        if isinstance(cond, m.DistanceCondition):
            for j, p in enumerate(cond.distance):
                self.point((*key, "distance", j), p)
        elif isinstance(cond, m.TaskErrorCondition):
            self.task((*key, "task_error"), cond.task_error, at_key=False)
        elif isinstance(cond, m.ContactForceCondition):
            if cond.contact_force not in self.s.contacts:
                self.err(
                    (*key, "contact_force"),
                    unknown_name("contact", cond.contact_force, self.s.contacts),
                )
        elif isinstance(cond, m.AfterCondition):
            self.time((*key, "after"), cond.after, "holds from")
        elif isinstance(cond, m.AllCondition | m.AnyCondition):
            subs = cond.all if isinstance(cond, m.AllCondition) else cond.any
            field = "all" if isinstance(cond, m.AllCondition) else "any"
            for j, sub in enumerate(subs):
                self.check_condition((*key, field, j), sub)

    def check_overlaps(
        self, intervals: dict[tuple[str, str], list[tuple[float, float, Key]]]
    ) -> None:
        what = {
            "set_weight": "the weight of task",
            "set_stiffness": "the stiffness of task",
            "level": "the level of task",
            "target": "the target of task",
            "switch": "the activation of",
            "grasp": "the grasp of object",
        }
        for (kind, name), spans in intervals.items():
            spans.sort(key=lambda s: (s[0], s[1]))
            for (a0, a1, ak), (b0, _b1, bk) in zip(spans, spans[1:], strict=False):
                if ak[:2] == bk[:2]:
                    continue  # one event may hold an object with both hands
                if b0 < a1 or b0 == a0:
                    self.err(
                        bk,
                        f"changes {what[kind]} '{name}' at {b0:g} s while an earlier event "
                        f"changes it over [{a0:g}, {a1:g}] s",
                        at_key=True,
                    )


def check(
    scenario: m.Scenario,
    robot: RobotNames | str,
    limits: Limits | None = None,
    key: Key | None = None,
) -> list[Diagnostic]:
    """Every semantic diagnostic of a structurally valid scenario against ``robot`` — the
    names on its robot, or why the robot could not be loaded (then that is the only
    diagnostic, located at ``key``, by default ``robot.urdf``, ``robot.model`` or
    ``robot``). ``limits``: the resource bounds (default: from the environment)."""
    if isinstance(robot, str):
        path = scenario.source.path if scenario.source is not None else "<scenario>"
        doc = scenario._document
        if key is None:
            key = (
                ("robot", "urdf")
                if scenario.robot.urdf is not None
                else ("robot", "model")
                if scenario.robot.model is not None
                else ("robot",)
            )
        line, col = (0, 0)
        if isinstance(doc, Document):
            line, col = doc.positions.value(key)
        return [Diagnostic(path, line, col, f"{dotted(key)}: {robot}", dotted(key))]
    found = _Checker(scenario, robot, limits).run()
    found.sort(key=lambda d: (d.line, d.col))
    return found


def validate_scenario(
    scenario: m.Scenario,
    robot: RobotNames | str,
    limits: Limits | None = None,
    key: Key | None = None,
) -> m.Scenario:
    """Raise SpecError with every semantic diagnostic, or return the scenario (``limits``
    and ``key``: see :func:`check`)."""
    found = check(scenario, robot, limits, key)
    if found:
        raise SpecError(found)
    return scenario
