"""The control loop: the one place where time advances.

Each control step (period ``controller.dt``):

1. read the simulator's state and contacts; ``robot.update(state)``;
2. the program's :class:`~lqpscen.compile.command.StepCommand` for what was measured
   (objects, contact forces): events fired, levels, contacts, grasps;
3. execute its simulator actions (grasps, releases, pushes); solve the QP(s) → τ;
4. record one trace row (state, τ, CoM, ZMP, forces, tasks, solver);
5. apply τ over ``controller.dt / simulation.dt`` simulator steps
   (:mod:`lqpscen.sim.actuation`: held as solved by default).

The program and the QP read the state through the run's sensor
(:mod:`lqpscen.control.sensing`, the true state without ``[sensing]``).

The run ends at the scenario's duration, or early on a failure: the robot
falls (base below :func:`~lqpscen.control.failures.fall_threshold` or a kept contact carries no
force for :attr:`RunOptions.contact_lost_time`, :mod:`lqpscen.control.failures`),
a QP is not solved for more than :attr:`RunOptions.max_held_steps` consecutive
steps (the last good torques are held meanwhile), a number is not finite, the
user interrupts (Ctrl-C / SIGTERM), or an unexpected exception is raised
(``internal``: its traceback is kept in :attr:`RunResult.traceback`). In every
case the trace holds every step completed until then.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from lqpscen.compile.command import SimAction, StepCommand
from lqpscen.compile.program import Program
from lqpscen.control.failures import FailureChecks, fall_threshold
from lqpscen.control.keep import MAX_KEPT, KeptFailure, StepInputs, keep_failure
from lqpscen.control.realism import (
    extra_columns,
    make_actuation,
    make_sensor,
    reads_desired_state,
    true_ground_friction,
)
from lqpscen.control.result import Failure, RunOptions, RunResult
from lqpscen.control.row import RowSources
from lqpscen.control.signals import StopRequest, stop_on_signals
from lqpscen.control.timing import StepTimes
from lqpscen.errors import DivergenceError, SolverError
from lqpscen.maths.rotations import matrix_to_quat, quat_to_matrix
from lqpscen.model import Robot, State
from lqpscen.qp.controller import Controller, Solution
from lqpscen.sim.protocol import Simulator
from lqpscen.sim.push import ExternalWrench
from lqpscen.sim.world import ContactSet
from lqpscen.spec.pushes import scenario_pushes
from lqpscen.tasks import Observation
from lqpscen.trace import columns as C
from lqpscen.trace.recorder import TraceRecorder, TraceSchema
from lqpscen.trace.writer import TraceWriter

FloatArray = NDArray[np.float64]


def trace_schema(program: Program) -> TraceSchema:
    """What the trace of a run of ``program`` holds."""
    return TraceSchema(
        joints=tuple(program.robot.joint_names),
        tasks=tuple(program.tasks),
        # the hands of the grasps too: the recording draws closure forces at them
        frames=tuple(
            dict.fromkeys(
                [f for s in program.tasks.values() for f in s.frames]
                + [c.hand for c in program.closures.values()]
            )
        ),
        objects=tuple(o.name for o in program.scenario.world.objects if not o.fixed),
        contacts={n: c.spec.n_points for n, c in program.contacts.items()},
        closures=tuple(program.closures),
        extra=extra_columns(program),  # sensed state, applied torques: only when configured
        pushes=tuple(p.name for p in scenario_pushes(program.scenario)),
    )


class ControlLoop:
    """One run of a compiled program against a simulator, recording a trace."""

    def __init__(
        self,
        program: Program,
        simulator: Simulator,
        writer_factory: Callable[[list[str]], TraceWriter],
        options: RunOptions | None = None,
    ) -> None:
        self.program = program
        self.robot: Robot = program.robot
        self.sim = simulator
        self.options = options if options is not None else RunOptions()
        self.controller = Controller(
            self.robot,
            program.contact_specs,
            program.closure_specs,
            settings=program.settings,
            terms=program.constraint_terms,
        )
        schema = trace_schema(program)
        self.writer = writer_factory(list(schema.columns))
        self.recorder = TraceRecorder(schema, self.writer)
        #: what replay needs of every step, and the failing steps (lqpscen.control.keep)
        self.inputs = StepInputs(schema.objects, tuple(program.contacts))
        self.kept: list[KeptFailure] = []
        # what the controller reads and how its torques are applied (lqpscen.control.realism)
        self.sensor = make_sensor(program)
        self.actuation = make_actuation(program, simulator)
        self._open_loop = reads_desired_state(program)
        self._sensed_differs = self.sensor is not None or self._open_loop
        self._body_of_contact = {n: c.body for n, c in program.contacts.items()}
        # the pushes' (frame, point in it) by name, and the wrench of each that fired
        self._push_at = {
            p.name: (p.spec.body, np.asarray(p.spec.point, dtype=np.float64))
            for p in scenario_pushes(program.scenario)
        }
        self._wrenches: dict[str, ExternalWrench] = {}
        self._push_rows = np.zeros((len(self._push_at), 9))
        self._ground = program.scenario.simulation.ground.height
        #: the step's contact forces and points, ZMP, frames and task figures, as arrays
        self.row = RowSources(
            self.robot,
            {n: (c.body, c.spec.frame, c.spec.points) for n, c in program.contacts.items()},
            schema.frames,
            self._ground,
            len(schema.tasks),
            schema.objects,
        )
        placed = self.robot.fixed_base_placement  # a fixed base's pose, in the trace's base/*
        self._fixed_base = (
            None if placed is None else (placed.translation.copy(), matrix_to_quat(placed.rotation))
        )
        self.checks = FailureChecks(
            self.options,
            floating_base=self.robot.floating_base,
            ground_height=self._ground,
            bodies=self._body_of_contact,
            frictions={n: c.spec.friction for n, c in program.contacts.items()},
            ground_friction=(  # the simulated ground's (simulation.model_error)
                true_ground_friction(program.scenario)
                if program.scenario.simulation.ground.enabled
                else None
            ),
            fall_height=fall_threshold(
                self.options,
                program.scenario.simulation.fall_height,
                float(program.initial_state.q[2]) - self._ground
                if self.robot.floating_base
                else None,
            ),
        )

    # ------------------------------------------------------------------ run
    def run(
        self,
        progress: Callable[[float, float], None] | None = None,
        stop: StopRequest | None = None,
    ) -> RunResult:
        """Simulate until the duration or a failure; the trace is in ``self.writer``.

        Every step completed is in the trace whatever stops the run; an exception that
        is not one of the run's failures ends it as ``internal`` with its traceback.
        ``stop``: the run's stop request (:mod:`lqpscen.control.signals`), checked
        between steps; by default the loop routes Ctrl-C and SIGTERM to its own."""
        program, opts = self.program, self.options
        duration = (
            program.duration if opts.duration is None else min(opts.duration, program.duration)
        )
        dt = program.settings.dt
        n_steps = int(round(duration / dt))
        self.sim.reset(program.initial_state)
        self.actuation.reset(program.initial_state)
        if self.sensor is not None:
            self.sensor.reset()
        result = RunResult(program.scenario.scenario.name, "ok", None, 0.0, 0.0, 0)
        last_tau = np.zeros(self.robot.na)
        held = 0
        extra = bool(self.recorder.schema.extra)
        times = StepTimes(n_steps)
        mark = times.mark
        wall0 = time.perf_counter()
        t = 0.0
        try:
            with stop_on_signals(stop) as request:
                for step in range(n_steps):
                    t = step * dt
                    if request.reason is not None:
                        result.failure = Failure(
                            "interrupted",
                            result.sim_time,
                            f"interrupted by {request.reason} at t={result.sim_time:.3f} s",
                        )
                        break
                    t_step = time.perf_counter()
                    times.start()
                    try:
                        state = self.sim.state()
                    except DivergenceError as exc:  # detected by the simulator itself
                        result.failure = Failure("non_finite", t, f"{exc}")
                        break
                    if not (np.all(np.isfinite(state.q)) and np.all(np.isfinite(state.v))):
                        result.failure = Failure(
                            "non_finite", t, f"the simulator's state is not finite at t={t:.3f} s"
                        )
                        break
                    contacts = self.sim.contacts()
                    observation = self._observe(contacts)
                    mark("simulation")
                    # the controller sees the measured state; checks and trace the true one
                    sensed = state if self.sensor is None else self.sensor.sense(state)
                    if self._open_loop:  # position servos: the controller's own state
                        sensed = self.actuation.desired()  # type: ignore[union-attr]
                    self.inputs.add(t, sensed, observation)
                    command = program.step(t, sensed, observation, mark)
                    mark("tasks")
                    for ev in command.events:
                        self.writer.add_event(ev.time, ev.name, list(ev.actions))
                    for action in command.sim_actions:
                        self._execute(action)
                    result.events.extend(command.events)
                    solution: Solution | None = None
                    status = 0
                    try:
                        mark("other")
                        solution = self._solve(sensed, command)
                        mark("assembly")
                        times.add("solve", int(solution.solve_ms * 1e6), "assembly")
                        tau = solution.tau
                        if not np.all(np.isfinite(tau)):
                            result.failure = Failure(
                                "non_finite", t, f"the QP's torques are not finite at t={t:.3f} s"
                            )
                            break
                        last_tau, held = tau, 0
                    except SolverError as exc:
                        held += 1
                        kept = keep_failure(exc, self.controller, sensed, command, result.events)
                        # the first ones, and always the latest (the one a run stops on)
                        if len(self.kept) < MAX_KEPT:
                            self.kept.append(kept)
                        else:
                            self.kept[-1] = kept
                        # PIQP's own code (1-6) when it has one; -2 "held last torques" else
                        status = C.PIQP_STATUS_CODE.get(f"PIQP_{exc.status.upper()}", -2)
                        if held > opts.max_held_steps:
                            result.failure = Failure(
                                "solver",
                                t,
                                f"the QP was not solved for {held} consecutive steps at "
                                f"t={t:.3f} s: {exc}",
                            )
                            break
                        tau = last_tau
                    mark("assembly" if solution is None else "other")
                    failure = self.checks.check(t, state, command.contacts, observation.contact_fz)
                    mark("other")
                    self.actuation.command(tau, solution.vdot if solution is not None else None)
                    mark("simulation")
                    if self._sensed_differs:
                        self.robot.update(state)  # the trace's CoM and frames: the true ones
                    self._record(t, state, tau, solution, command, contacts, status)
                    mark("recording")
                    self.actuation.step(program.substeps)
                    mark("simulation")
                    if extra:
                        self.recorder.record_extra(self._extra_row())
                    step_ms = (time.perf_counter() - t_step) * 1e3
                    self.recorder.commit(step_ms)
                    mark("recording")
                    times.commit()
                    result.step_ms.append(step_ms)
                    if solution is not None:
                        result.solve_ms.append(solution.solve_ms)
                    result.steps = step + 1
                    result.sim_time = (step + 1) * dt
                    if failure is not None:
                        result.failure = failure
                        break
                    if progress is not None and step % 50 == 0:
                        progress(result.sim_time, time.perf_counter() - wall0)
        except Exception as exc:  # a defect: end the run as 'internal', keeping its trace
            result.failure = Failure(
                "internal",
                t,
                f"internal error at t={t:.3f} s: {type(exc).__name__}: {exc} "
                "(the traceback is in the run directory's traceback.txt)",
            )
            result.traceback = traceback.format_exc()
        result.wall_time = time.perf_counter() - wall0
        result.split_ms = times.summary()
        if result.failure is not None and result.failure.kind in ("solver", "contact_lost"):
            result.failure = self.checks.explain(result.failure)
        if result.failure is not None:
            result.status = "interrupted" if result.failure.kind == "interrupted" else "failed"
        return result

    def _solve(self, state: State, command: StepCommand) -> Solution:
        """The controller's solution for the step's levels, contacts and closures."""
        return self.controller.solve(
            state, command.levels, command.contact_states, command.closures
        )

    # ------------------------------------------------------------------ pieces
    def _extra_row(self) -> FloatArray:
        """The step's sensed state and applied torques (:func:`extra_columns`)."""
        parts = [] if self.sensor is None else [self.sensor.row()]
        actuation = self.program.scenario.actuation
        if not actuation.is_ideal:
            parts.append(self.actuation.applied)
        if actuation.mode == "position":
            parts.append(self.actuation.period_q_des)  # type: ignore[union-attr]
        return np.concatenate(parts)

    def _execute(self, action: SimAction) -> None:
        """Grasp, release or push in the simulator, as a fired event asks."""
        if action.kind == "release":
            self.sim.release(action.object)
            return
        if action.kind == "push":
            self._push(action)
            return
        points = None if action.points is None else [np.asarray(p) for p in action.points]
        self.sim.grasp(self._link_of(action.frame), action.object, points)

    def _push(self, action: SimAction) -> None:
        """Hand a push to the simulator on the link that carries its frame: the point and,
        in body axes, the force and torque are moved from the frame to the link (rigidly
        attached: their relative placement is the models' at this step's state)."""
        push = action.push
        if push is None:  # pragma: no cover - the compiler always sets it
            raise ValueError(f"push action '{action.object}' without its push")
        link = self._link_of(push.body)
        link_pose = self.robot.frame_pose(link)
        frame_pose = self.robot.frame_pose(push.body)
        R = link_pose.rotation.T @ frame_pose.rotation  # frame axes → link axes
        point = R @ np.asarray(push.point) + link_pose.rotation.T @ (
            frame_pose.translation - link_pose.translation
        )
        local = push.frame == "body"
        force, torque = np.asarray(push.force), np.asarray(push.torque)
        if local:
            force, torque = R @ force, R @ torque

        def vec(x: FloatArray) -> tuple[float, float, float]:
            return (float(x[0]), float(x[1]), float(x[2]))

        wrench = ExternalWrench(
            action.object,
            link,
            vec(force),
            vec(torque),
            vec(point),
            local,
            action.time,
            push.duration,
            push.profile,
        )
        self.sim.push(wrench)
        self._wrenches[action.object] = wrench

    def _push_values(self, t: float) -> FloatArray:
        """Per push (trace order): its force and torque (world axes), their mean over the
        control step from ``t`` (zero when inactive), and its application point (world)."""
        rows = self._push_rows
        h = self.sim.time_step
        n = self.program.substeps
        robot = self.robot
        for i, (name, (frame, point)) in enumerate(self._push_at.items()):
            pose = robot.frame_pose(frame)
            rows[i, 6:] = pose.translation + pose.rotation @ point
            w = self._wrenches.get(name)
            s = 0.0 if w is None or t >= w.end else w.mean_scale(t, n, h)
            if w is None or s == 0.0:
                rows[i, :6] = 0.0
                continue
            R = robot.frame_pose(w.link).rotation if w.local else None
            for k, v in ((0, w.force), (3, w.torque)):
                vec = np.asarray(v)
                rows[i, k : k + 3] = s * (R @ vec if R is not None else vec)
        return rows

    def _link_of(self, frame: str) -> str:
        """The simulator's robot link that carries the controller's frame ``frame``:
        Pinocchio merges fixed links into their parent body, DART may keep them, so walk
        up the frame tree to the first frame the simulator has as a link."""
        links = set(getattr(self.sim, "link_names", ()) or ())
        model = self.robot.model
        fid = self.robot.frame_id(frame)
        while links and model.frames[fid].name not in links and fid > 0:
            fid = model.frames[fid].parentFrame
        return str(model.frames[fid].name) if links else frame

    def _observe(self, contacts: ContactSet) -> Observation:
        """The objects' poses and twists (world) and each contact's measured normal
        force; the step's contact set is read into :attr:`row` on the way."""
        objects = {}
        for name in self.recorder.schema.objects:
            p, quat = self.sim.object_pose(name)
            R = quat_to_matrix(quat)
            vel = self.sim.object_velocity(name)  # local linear, local angular
            objects[name] = (p, R, R @ vel[:3], R @ vel[3:])
        return Observation(objects=objects, contact_fz=self.row.read(contacts))

    def _record(
        self,
        t: float,
        state: State,
        tau: FloatArray,
        solution: Solution | None,
        command: StepCommand,
        contacts: ContactSet,
        status: int,
    ) -> None:
        """Hand this step's values to the trace recorder (all but the step's wall time);
        the contacts' forces are the step's contact set's, read by :meth:`_observe`."""
        robot, program, row = self.robot, self.program, self.row
        schema = self.recorder.schema
        observation = program.observation
        row.place()
        self.checks.watch(t, command.contacts, row.points_of)
        tasks = row.read_tasks(command.tasks)
        self.recorder.record(
            t,
            q=robot.joint_positions(state),
            v=robot.joint_velocities(state),
            tau=tau,
            base=(state.q[:3], state.q[3:7]) if robot.floating_base else self._fixed_base,
            com=robot.com(),
            zmp=row.zmp(contacts),
            task_error=tasks[:, 0],
            task_weight=tasks[:, 1],
            task_level=tasks[:, 2],
            frames=row.frames,
            objects=[observation.objects[o][:2] for o in schema.objects],
            env_force=row.env_force,
            contact_active=row.active(command.contacts),
            contact_fz=row.sim_force[:, 2],
            contact_points=row.points,
            qp_force=row.qp_forces(None if solution is None else solution.contact_forces),
            sim_force=row.sim_force,
            closure_force=[
                solution.closure_forces[n][:3]
                if solution is not None and command.closures[n].active
                else np.zeros(3)
                for n in schema.closures
            ],
            push=self._push_values(t) if self._push_at else None,
            status=status,
            iterations=solution.iterations if solution is not None else None,
            solve_ms=solution.solve_ms if solution is not None else None,
        )
