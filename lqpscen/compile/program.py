"""Scenario + robot → :class:`Program`: the runtime form of a scenario.

The program holds the tasks of each level with their weight and stiffness
schedules, the contacts and grasps, the events and the behaviours, and answers
each control step with one immutable :class:`~lqpscen.compile.command.StepCommand`:

    command = program.step(t, state, observation)

which, in this order, takes what the simulator measured (held objects' poses and
velocities complete the controller's model), updates the robot's model at
``state``, fires the events whose trigger holds (:mod:`lqpscen.compile.events`),
advances the active behaviours, evaluates the active tasks and groups them by
level (all in one group in weighted mode), and states every contact's and grasp's
condition. Weights, stiffnesses and force weights at ``t`` are a pure function of
``t`` and of the events fired so far (:mod:`lqpscen.compile.schedule`).

Tasks are built through their kind (:mod:`lqpscen.spec.kinds`); a kind may build a
behaviour (:class:`lqpscen.tasks.Behaviour`) — the compiler knows none in particular.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lqpscen.compile.command import FiredEvent, StepCommand, TaskStatus
from lqpscen.compile.events import Events
from lqpscen.compile.points import WorldPoints
from lqpscen.compile.schedule import ScalarSchedule
from lqpscen.compile.setup import contact_point_set, initial_state
from lqpscen.compile.slots import ClosureSlot, ContactSlot, TaskSlot, closure_name
from lqpscen.constraints.base import ConstraintTerm
from lqpscen.constraints.closure import ClosureSpec, ClosureState
from lqpscen.constraints.contacts import ContactSpec
from lqpscen.constraints.context import ConstraintContext
from lqpscen.errors import CompileError
from lqpscen.model import ContactPointSet, Robot, State
from lqpscen.qp.controller import ControllerSettings
from lqpscen.solve import SolverSettings
from lqpscen.spec import models as sm
from lqpscen.spec.kinds import constraint_kind, task_kind
from lqpscen.tasks import Behaviour, BuildContext, ContactCommand, Observation, Task, TaskTerm

FloatArray = NDArray[np.float64]


def controller_settings(ctrl: sm.ControllerSpec) -> ControllerSettings:
    """The controller's settings from the scenario's ``[controller]`` table."""
    return ControllerSettings(
        mode=ctrl.mode,
        dt=ctrl.dt,
        horizon=ctrl.joint_limits.horizon,
        joint_limit_damping=ctrl.joint_limits.damping,
        acceleration_error_filter=ctrl.joint_limits.acceleration_error_filter,
        joint_limits=ctrl.joint_limits.enabled,
        velocity_limits=ctrl.velocity_limits.enabled,
        torque_regularisation=ctrl.regularisation.torque,
        force_regularisation=ctrl.regularisation.force,
        acceleration_regularisation=ctrl.regularisation.acceleration,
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


#: the status of an inactive task, by level (immutable, so shared by every step)
_IDLE: dict[int, TaskStatus] = {}


def _idle(level: int) -> TaskStatus:
    status = _IDLE.get(level)
    if status is None:
        status = _IDLE[level] = TaskStatus(level, 0.0, None)
    return status


class Program:
    """The compiled scenario; see the module docstring for the per-step protocol."""

    def __init__(self, scenario: sm.Scenario, robot: Robot, base_dir: Path | None = None):
        self.scenario = scenario
        self.robot = robot
        ctrl = scenario.controller
        self.mode = ctrl.mode
        self.settings = controller_settings(ctrl)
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
        self.points = WorldPoints(scenario, robot)
        self.observation = Observation()
        self.contacts: dict[str, ContactSlot] = {}
        for name, c in scenario.contacts.items():
            cps = contact_point_set(robot, c)
            frame, points = cps.frame, cps.points
            spec = ContactSpec(
                name=name,
                frame=frame,
                points=points,
                friction=c.friction,
                facets=c.facets,
                active=c.active,
                normal=np.asarray(c.normal, dtype=float),
                model=c.model,
                damping=c.damping,
            )
            self.contacts[name] = ContactSlot(name, spec, c.body, c.active, ScalarSchedule(1.0))
        self._context = BuildContext(
            robot=robot,
            initial_state=self.initial_state,
            dt=self.settings.dt,
            point=self.points.point,
            rotation=self.points.rotation,
            contacts={
                n: ContactPointSet(c.body, c.spec.frame, c.spec.points)
                for n, c in self.contacts.items()
            },
        )
        self.tasks: dict[str, TaskSlot] = {}
        #: the behaviours by the name of their slot, in the scenario's order
        self.behaviours: dict[str, Behaviour] = {}
        for name, t in scenario.tasks.items():
            self.tasks[name] = self._build_task(name, t)
        # a behaviour's further tasks come after the scenario's (the trace's column order)
        for behaviour in self.behaviours.values():
            for bt in behaviour.tasks():
                self.tasks[bt.name] = TaskSlot(
                    name=bt.name,
                    kind=bt.kind,
                    task=bt.task,
                    level=bt.level,
                    weight=ScalarSchedule(bt.weight),
                    stiffness=ScalarSchedule(bt.task.kp),
                    active=False,
                    nominal_weight=bt.weight,
                    owner=behaviour,
                )
            if self.tasks[behaviour.name].active:
                behaviour.start(0.0)
        self.events = Events.of(scenario)
        constraint_ctx = ConstraintContext(
            robot=robot,
            contacts={n: c.spec for n, c in self.contacts.items()},
            dt=self.settings.dt,
            horizon=self.settings.horizon,
            scenario=scenario,
        )
        #: the terms of the scenario's [constraints] table, for every QP
        self.constraint_terms: tuple[ConstraintTerm[Any], ...] = tuple(
            constraint_kind(c.kind).build(name, c, constraint_ctx)
            for name, c in scenario.constraints.items()
        )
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
                closure = ClosureSpec(
                    cname,
                    frame_a=g.hand,
                    frame_b=g.point,
                    dofs=6 if g.joint == "weld" else 3,
                    active=False,
                )
                self.closures[cname] = ClosureSlot(cname, closure, g.hand, obj, g.point)

    # ------------------------------------------------------------------ building
    @property
    def build_context(self) -> BuildContext:
        """What a kind's builder and retarget read (the robot at the current state)."""
        return self._context

    def _build_task(self, name: str, spec: sm.TaskSpec) -> TaskSlot:
        built = task_kind(spec.kind).build(name, spec, self._context)
        behaviour: Behaviour | None = None
        frames: tuple[str, ...] = ()
        if isinstance(built, Behaviour):
            behaviour = built
            self.behaviours[name] = built
            task: Task = built.task
            frames = built.frames
        elif isinstance(built, Task):
            task = built
            frames = task.frames
        else:  # pragma: no cover - a kind's builder returns one of the two
            raise CompileError(
                f"task '{name}': the builder of kind '{spec.kind}' returned "
                f"{type(built).__name__}, not a Task or Behaviour"
            )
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
            behaviour=behaviour,
        )

    @property
    def contact_specs(self) -> list[ContactSpec]:
        """The contacts the controller must know, in the scenario's order."""
        return [c.spec for c in self.contacts.values()]

    @property
    def closure_specs(self) -> list[ClosureSpec]:
        """The loop closures the controller must know (the grasps of the events)."""
        return [c.spec for c in self.closures.values()]

    @property
    def duration(self) -> float:
        return self.scenario.scenario.duration

    # ------------------------------------------------------------------ per step
    def step(
        self,
        t: float,
        state: State,
        observation: Observation,
        mark: Callable[[str], None] | None = None,
    ) -> StepCommand:
        """The command of the control step at ``t``: observe, update the model at
        ``state``, fire events, evaluate (module docstring). ``mark("model")`` is
        called once the model is updated (the run's step timing)."""
        self.observe(observation)
        self.robot.update(state)
        if mark is not None:
            mark("model")
        fired = self.fire_events(t)
        return self.command(t, tuple(fired))

    def observe(self, observation: Observation) -> None:
        """This step's measurements of the world. Call it *before* ``robot.update`` of
        the simulator's (robot-only) state: the held objects' poses and velocities
        measured here complete the state of the controller's model."""
        self.observation = observation
        self.points.observation = observation
        for name in self.robot.objects:
            if name in observation.objects:
                p, R, v, w = observation.objects[name]
                self.robot.set_object_state(name, p, R, v, w)

    def fire_events(self, t: float) -> list[FiredEvent]:
        """Fire, once each, the events whose trigger holds at ``t``; apply their actions."""
        return self.events.fire(self, t, self.observation)

    def command(self, t: float, events: tuple[FiredEvent, ...] = ()) -> StepCommand:
        """Advance the behaviours, evaluate the active tasks and state the contacts at
        ``t`` (events fired, robot updated)."""
        behaviour_weights: dict[str, float | None] = {}
        driven: dict[str, ContactCommand] = {}
        for name, behaviour in self.behaviours.items():
            slot = self.tasks[name]
            was_active = slot.active
            if slot.is_active(t):
                out = behaviour.step(t, self.observation)
                behaviour_weights.update(out.tasks)
                driven.update(out.contacts)
            elif was_active:
                behaviour.stop(t)
        by_level: dict[int, list[tuple[TaskTerm, float]]] = {}
        names: dict[int, list[str]] = {}
        status: dict[str, TaskStatus] = {}
        weighted = self.mode == "weighted"
        for slot in self.tasks.values():
            if slot.owner is not None:
                w_owned = behaviour_weights.get(slot.name)
                slot.active = w_owned is not None
                if w_owned is None:
                    status[slot.name] = _idle(slot.level)
                    continue
                w = w_owned
            elif not slot.is_active(t):
                status[slot.name] = _idle(slot.level)
                continue
            else:
                kp = slot.stiffness.value(t)
                if kp != slot.task.kp:
                    slot.task.kp = kp
                w = slot.weight.value(t)
            term = slot.task.evaluate(self.robot, t)
            status[slot.name] = TaskStatus(slot.level, w, term)
            if w <= 0.0:
                continue
            level = 0 if weighted else slot.level
            by_level.setdefault(level, []).append((term, w))
            names.setdefault(level, []).append(slot.name)
        # empty levels (all their tasks inactive) are dropped: they constrain nothing
        keys = [0] if weighted else sorted(by_level)
        levels = tuple(tuple(by_level.get(k, ())) for k in keys)
        level_names = tuple(tuple(names.get(k, ())) for k in keys)
        return StepCommand(
            time=t,
            levels=levels,
            level_names=level_names,
            tasks=status,
            contacts=self._contact_commands(t, driven),
            closures={
                n: ClosureState(
                    c.active, c.offset_a
                )  # a grasp assigns a new array, never edits one
                for n, c in self.closures.items()
            },
            events=events,
        )

    def _contact_commands(
        self, t: float, driven: dict[str, ContactCommand]
    ) -> dict[str, ContactCommand]:
        out: dict[str, ContactCommand] = {}
        for c in self.contacts.values():
            c.settle(t)
            cmd = driven.get(c.name)
            if cmd is not None:  # a behaviour drives this contact (the walk's feet)
                c.active = cmd.active
                # kept in the slot: once the behaviour stops, the contact stays as it left it
                if c.weight.ramps or c.weight.initial != cmd.weight:
                    c.weight = ScalarSchedule(cmd.weight)
                carries = cmd.carries_load and c.deactivate_at is None
                out[c.name] = ContactCommand(cmd.active, cmd.weight, carries)
                continue
            w = c.weight.value(t)
            out[c.name] = ContactCommand(
                c.active, w, c.active and c.deactivate_at is None and w <= 1.0
            )
        return out


__all__ = ["Program", "controller_settings"]
