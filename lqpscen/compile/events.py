"""Events: triggers that fire once and the actions they apply (the language's
``[[events]]``).

An event fires at the first control step where its trigger holds — ``at`` a time,
or ``when`` a condition: a distance below or above a threshold, a task's error
below one, a contact's measured normal force above or below one, a time from
which on, and ``all``/``any`` of these. Conditions are data, never code.

Its actions apply at that time, in this order: release, grasp, deactivate,
activate, set_level, set_weight, set_stiffness, set_target, push. Ramps start from the
current value (:mod:`lqpscen.compile.schedule`), so weights — hence torques — stay
continuous (paper §4.3). A grasp closes a kinematic loop (eq. 8) keeping the hand
and the handle where they are, and asks the simulator to weld or pin them; a
release opens it. A push asks the simulator to apply an external wrench to a robot
body from this step on (:mod:`lqpscen.sim.push`); the controller is not told.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from pydantic import TypeAdapter, ValidationError

from lqpscen.compile.command import FiredEvent, SimAction
from lqpscen.compile.points import WorldPoints
from lqpscen.compile.slots import ClosureSlot, ContactSlot, TaskSlot, closure_name
from lqpscen.errors import CompileError
from lqpscen.model import Robot
from lqpscen.spec import models as sm
from lqpscen.spec.kinds import task_kind
from lqpscen.spec.pushes import event_label, scenario_pushes
from lqpscen.tasks import BuildContext, Observation
from lqpscen.tasks.behaviour import RELEASE_FORCE_WEIGHT


class EventTarget(Protocol):
    """What events read and change: the program's slots, its robot model (updated at
    this step's state), the point resolver and the builders' context."""

    robot: Robot
    points: WorldPoints
    tasks: dict[str, TaskSlot]
    contacts: dict[str, ContactSlot]
    closures: dict[str, ClosureSlot]

    @property
    def build_context(self) -> BuildContext: ...


@dataclass
class _EventSlot:
    label: str
    spec: sm.Event
    fired: bool = False
    #: the event's pushes with their names (:mod:`lqpscen.spec.pushes`)
    pushes: tuple[tuple[str, sm.Push], ...] = ()


@dataclass
class Events:
    """The scenario's events, each firing once."""

    slots: list[_EventSlot] = field(default_factory=list)

    @classmethod
    def of(cls, scenario: sm.Scenario) -> Events:
        named: dict[int, list[tuple[str, sm.Push]]] = {}
        for p in scenario_pushes(scenario):
            named.setdefault(p.event, []).append((p.name, p.spec))
        return cls(
            [
                _EventSlot(event_label(e, i), e, pushes=tuple(named.get(i, ())))
                for i, e in enumerate(scenario.events)
            ]
        )

    def fire(self, target: EventTarget, t: float, observation: Observation) -> list[FiredEvent]:
        """Fire, once each, the events whose trigger holds at ``t``; apply their actions."""
        fired: list[FiredEvent] = []
        for ev in self.slots:
            if ev.fired:
                continue
            spec = ev.spec
            due = (spec.at is not None and t >= spec.at - 1e-9) or (
                spec.when is not None and holds(spec.when, target, t, observation)
            )
            if due:
                ev.fired = True
                pending: list[SimAction] = []
                done = tuple(_apply(spec, target, t, pending, ev.pushes))
                fired.append(FiredEvent(t, ev.label, done, tuple(pending)))
        return fired


# --------------------------------------------------------------------------- conditions


def holds(cond: Any, target: EventTarget, t: float, observation: Observation) -> bool:
    """Whether a condition of the language holds at ``t`` (robot updated, world observed)."""
    if isinstance(cond, sm.AllCondition):
        return all(holds(c, target, t, observation) for c in cond.all)
    if isinstance(cond, sm.AnyCondition):
        return any(holds(c, target, t, observation) for c in cond.any)
    if isinstance(cond, sm.AfterCondition):
        return t >= cond.after
    if isinstance(cond, sm.DistanceCondition):
        a, b = (target.points.point(n)[0] for n in cond.distance)
        d = float(np.linalg.norm(a - b))
        return d < cond.below if cond.below is not None else d > float(cond.above or 0.0)
    if isinstance(cond, sm.TaskErrorCondition):
        slot = target.tasks[cond.task_error]
        term = slot.task.evaluate(target.robot, t)
        return float(np.linalg.norm(term.error)) < cond.below
    if isinstance(cond, sm.ContactForceCondition):
        fz = observation.contact_fz.get(cond.contact_force, 0.0)
        return fz > cond.above if cond.above is not None else fz < float(cond.below or 0.0)
    raise CompileError(f"unsupported condition {type(cond).__name__}")  # pragma: no cover


# --------------------------------------------------------------------------- actions


def _apply(
    ev: sm.Event,
    target: EventTarget,
    t: float,
    pending: list[SimAction],
    pushes: tuple[tuple[str, sm.Push], ...] = (),
) -> list[str]:
    done: list[str] = []
    # the tasks tracking their references before this event (a retarget may continue
    # those); read without completing a deactivation, which the step does later
    tracking = {n for n in ev.set_target or {} if _tracking(target.tasks[n], t)}
    for obj in ev.release or []:
        done.append(_release(target, obj, pending))
    for g in ev.grasp or []:
        done.append(_grasp(target, target.closures[closure_name(g.hand, g.point)], pending))
    for item in ev.deactivate or []:
        name, over, easing = _switch_item(item)
        done.append(_switch(target, name, False, t, over, easing))
    for item in ev.activate or []:
        name, over, easing = _switch_item(item)
        done.append(_switch(target, name, True, t, over, easing))
    for name, level in (ev.set_level or {}).items():
        target.tasks[name].level = level
        done.append(f"level {name} = {level}")
    for name, ramp in (ev.set_weight or {}).items():
        slot = target.tasks[name]
        slot.weight.ramp_to(t, ramp.to, ramp.over, ramp.ease)
        slot.nominal_weight = ramp.to
        done.append(f"weight {name} → {ramp.to:g} over {ramp.over:g} s ({ramp.ease})")
    for name, ramp in (ev.set_stiffness or {}).items():
        target.tasks[name].stiffness.ramp_to(t, ramp.to, ramp.over, ramp.ease)
        done.append(f"stiffness {name} → {ramp.to:g} over {ramp.over:g} s ({ramp.ease})")
    for name, change in (ev.set_target or {}).items():
        retarget(target, target.tasks[name], change, t, was_active=name in tracking)
        done.append(f"target {name}")
    for name, push in pushes:
        pending.append(SimAction("push", name, push.body, push=push, time=t))
        done.append(
            f"push {name} on {push.body}: force {push.force} N, torque {push.torque} N·m "
            f"({push.frame} axes), {push.duration:g} s {push.profile}"
        )
    return done


def _tracking(slot: TaskSlot, t: float) -> bool:
    """The task is active at ``t`` (:meth:`TaskSlot.is_active`, without its side effect)."""
    end = slot.deactivate_at
    return slot.active and (end is None or t < end)


def _grasp(target: EventTarget, slot: ClosureSlot, pending: list[SimAction]) -> str:
    """Hold the closure, keeping hand and handle where they are now (robot updated at
    this step's state, objects included)."""
    robot = target.robot
    hand = robot.frame_pose(slot.hand)
    p_point = robot.frame_pose(slot.point).translation
    slot.offset_a = hand.rotation.T @ (p_point - hand.translation)
    slot.active = True
    points = (
        None
        if slot.spec.dofs == 6
        else ((float(p_point[0]), float(p_point[1]), float(p_point[2])),)
    )
    pending.append(SimAction("grasp", slot.object, slot.hand, points))
    gap = float(np.linalg.norm(p_point - hand.translation))
    kind = "weld" if slot.spec.dofs == 6 else "ball joint"
    return f"grasp {slot.point} with {slot.hand} ({kind}, {gap * 1e3:.1f} mm apart)"


def _release(target: EventTarget, obj: str, pending: list[SimAction]) -> str:
    held = [c for c in target.closures.values() if c.object == obj and c.active]
    for c in held:
        c.active = False
    if not held:  # nothing to let go of: the simulator holds nothing either
        return f"release {obj} (not held)"
    pending.append(SimAction("release", obj))
    return f"release {obj} ({', '.join(c.hand for c in held)})"


def _switch(target: EventTarget, name: str, on: bool, t: float, over: float, easing: str) -> str:
    if name in target.tasks:
        slot = target.tasks[name]
        if on:
            if not slot.active:
                slot.weight.ramp_to(t, 0.0, 0.0)
                if slot.behaviour is not None:
                    slot.behaviour.start(t)
            slot.active, slot.deactivate_at = True, None
            slot.weight.ramp_to(t, slot.nominal_weight, over, easing)
        else:
            slot.weight.ramp_to(t, 0.0, over, easing)
            slot.deactivate_at = t + over
        return f"{'activate' if on else 'deactivate'} task {name} over {over:g} s"
    c = target.contacts[name]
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


def retarget(
    target: EventTarget,
    slot: TaskSlot,
    change: Mapping[str, Any],
    t: float,
    was_active: bool = False,
) -> None:
    """Apply a ``set_target`` to a task: each field is validated against the reference
    union of its value kind, then handed to the kind's ``retarget``. ``was_active``: the
    task was active before the event's actions — only then may a trajectory with
    ``start = "reference"`` continue its reference (``BuildContext.continue_reference``;
    the task error then does not step at the event, paper §4.3); a task activated by
    the event, or inactive, starts from where it is."""
    kind = task_kind(slot.kind)
    if kind.retarget is None or not kind.targets:
        raise CompileError(f"task '{slot.name}': a {slot.kind} task has no retargetable reference")
    refs: dict[str, Any] = {}
    for field_name, raw in change.items():
        value_kind = kind.targets.get(field_name)
        if value_kind is None:  # the semantic checks report this first
            raise CompileError(
                f"task '{slot.name}': a {slot.kind} task has no '{field_name}' reference; "
                f"valid: {', '.join(kind.targets)}"
            )
        refs[field_name] = _parse_ref(raw, sm.REFERENCE_UNIONS[value_kind], slot.name)
    ctx = target.build_context
    if was_active:
        ctx = dataclasses.replace(ctx, continue_reference=True)
    kind.retarget(slot.task, refs, ctx, t)


def _switch_item(item: Any) -> tuple[str, float, str]:
    if isinstance(item, str):
        return item, 0.0, "smoothstep"
    return item.name, item.over, item.ease


_ADAPTERS: dict[int, TypeAdapter[Any]] = {}


def _parse_ref(value: Any, union: Any, task: str) -> Any:
    """Validate a raw target change against a reference union."""
    if not isinstance(value, Mapping):
        value = {"target": value}
    adapter = _ADAPTERS.setdefault(id(union), TypeAdapter(union))
    try:
        return adapter.validate_python(dict(value))
    except ValidationError as exc:  # semantic validation should have caught it
        raise CompileError(f"task '{task}': bad set_target reference: {exc}") from None
