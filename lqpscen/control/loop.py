"""The control loop: the one place where time advances.

Each control step (period ``controller.dt``):

1. read the simulator's state and contacts; ``robot.update(state)``;
2. the program's :class:`~lqpscen.compile.command.StepCommand` for what was measured
   (objects, contact forces): events fired, levels, contacts, grasps;
3. execute its simulator actions; solve the QP(s) → τ;
4. record one trace row (state, τ, CoM, ZMP, forces, tasks, solver);
5. hold τ over ``controller.dt / simulation.dt`` simulator steps.

The run ends at the scenario's duration, or early on a failure: the robot
falls (base below :attr:`RunOptions.fall_height` or a kept contact carries no
force for :attr:`RunOptions.contact_lost_time`, :mod:`lqpscen.control.failures`),
a QP is not solved for more than :attr:`RunOptions.max_held_steps` consecutive
steps (the last good torques are held meanwhile), a number is not finite, the
user interrupts (Ctrl-C / SIGTERM), or an unexpected exception is raised
(``internal``: its traceback is kept in :attr:`RunResult.traceback`). In every
case the trace holds every step completed until then.
"""

from __future__ import annotations

import signal
import time
import traceback
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType

import numpy as np
from numpy.typing import NDArray

from lqpscen.compile.command import SimAction, StepCommand
from lqpscen.compile.program import Program
from lqpscen.control.failures import FailureChecks
from lqpscen.control.result import Failure, RunOptions, RunResult
from lqpscen.errors import SolverError
from lqpscen.model import Robot, State
from lqpscen.qp.controller import Controller, Solution
from lqpscen.sim.protocol import Simulator
from lqpscen.sim.world import GROUND_NAME, ContactSample
from lqpscen.tasks import Observation
from lqpscen.trace import columns as C
from lqpscen.trace.writer import TraceWriter
from lqpscen.walk.support import zmp_from_point_forces

FloatArray = NDArray[np.float64]


class _Interrupted(Exception):
    pass


@contextmanager
def _interruptible() -> Iterator[None]:
    """Turn SIGINT/SIGTERM into :class:`_Interrupted` inside the loop (main thread only)."""

    def handler(signum: int, frame: FrameType | None) -> None:
        raise _Interrupted(signal.Signals(signum).name)

    try:
        old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    except ValueError:  # not in the main thread: no handlers, Ctrl-C is the caller's
        yield
        return
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


class TraceLayout:
    """The trace's columns for one program, and a preallocated row filled in place."""

    def __init__(self, program: Program) -> None:
        robot = program.robot
        self.joints = list(robot.joint_names)
        self.tasks = list(program.tasks)
        # the hands of the grasps too: the recording draws closure forces at them
        self.frames = list(
            dict.fromkeys(
                [f for s in program.tasks.values() for f in s.frames]
                + [c.hand for c in program.closures.values()]
            )
        )
        self.closures = list(program.closures)
        self.objects = [o.name for o in program.scenario.world.objects if not o.fixed]
        self.contacts = {n: c.spec.n_points for n, c in program.contacts.items()}
        cols = [C.TIME]
        cols += C.joint_columns("q", self.joints)
        cols += C.joint_columns("v", self.joints)
        cols += C.joint_columns("tau", self.joints)
        cols += C.base_columns() + C.com_columns() + C.zmp_columns()
        for t in self.tasks:
            cols += C.task_columns(t)
        for f in self.frames:
            cols += C.frame_columns(f)
        for o in self.objects:
            cols += C.object_columns(o)
        for n, k in self.contacts.items():
            cols += C.contact_columns(n, k)
        for n in self.closures:
            cols += C.closure_columns(n)
        cols += C.solver_columns()
        self.columns = cols
        self.index = {c: i for i, c in enumerate(cols)}
        na = len(self.joints)
        i0 = self.index[f"q/{self.joints[0]}"] if na else 1
        self.q_slice = slice(i0, i0 + na)
        self.v_slice = slice(i0 + na, i0 + 2 * na)
        self.tau_slice = slice(i0 + 2 * na, i0 + 3 * na)
        self.base = self.index["base/x"]
        self.row = np.full(len(cols), np.nan)

    def set3(self, prefix: str, value: FloatArray) -> None:
        i = self.index[f"{prefix}/x"]
        self.row[i : i + 3] = value


def _quat_of(R: FloatArray) -> FloatArray:
    import pinocchio as pin

    q = pin.Quaternion(R)
    return np.array([q.x, q.y, q.z, q.w])


def _rotation_of(quat_xyzw: FloatArray) -> FloatArray:
    import pinocchio as pin

    x, y, z, w = (float(a) for a in quat_xyzw)
    return np.asarray(pin.Quaternion(w, x, y, z).toRotationMatrix())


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
            self.robot, program.contact_specs, program.closure_specs, settings=program.settings
        )
        self.layout = TraceLayout(program)
        self.writer = writer_factory(self.layout.columns)
        self._body_of_contact = {n: c.body for n, c in program.contacts.items()}
        self._ground = program.scenario.simulation.ground.height
        self.checks = FailureChecks(
            self.options,
            floating_base=self.robot.floating_base,
            ground_height=self._ground,
            bodies=self._body_of_contact,
        )
        self._last_quat: dict[str, FloatArray] = {}

    # ------------------------------------------------------------------ run
    def run(self, progress: Callable[[float, float], None] | None = None) -> RunResult:
        """Simulate until the duration or a failure; the trace is in ``self.writer``.

        Every step completed is in the trace whatever stops the run; an exception that
        is not one of the run's failures ends it as ``internal`` with its traceback."""
        program, opts = self.program, self.options
        duration = (
            program.duration if opts.duration is None else min(opts.duration, program.duration)
        )
        dt = program.settings.dt
        n_steps = int(round(duration / dt))
        self.sim.reset(program.initial_state)
        result = RunResult(program.scenario.scenario.name, "ok", None, 0.0, 0.0, 0)
        last_tau = np.zeros(self.robot.na)
        held = 0
        wall0 = time.perf_counter()
        t = 0.0
        try:
            with _interruptible():
                for step in range(n_steps):
                    t = step * dt
                    t_step = time.perf_counter()
                    state = self.sim.state()
                    if not (np.all(np.isfinite(state.q)) and np.all(np.isfinite(state.v))):
                        result.failure = Failure(
                            "non_finite", t, f"the simulator's state is not finite at t={t:.3f} s"
                        )
                        break
                    contacts = self.sim.contacts()
                    observation = self._observe(contacts)
                    command = program.step(t, state, observation)
                    for ev in command.events:
                        self.writer.add_event(ev.time, ev.name, list(ev.actions))
                    for action in command.sim_actions:
                        self._execute(action)
                    result.events.extend(command.events)
                    solution: Solution | None = None
                    status = 0
                    try:
                        solution = self._solve(state, command)
                        tau = solution.tau
                        if not np.all(np.isfinite(tau)):
                            result.failure = Failure(
                                "non_finite", t, f"the QP's torques are not finite at t={t:.3f} s"
                            )
                            break
                        last_tau, held = tau, 0
                    except SolverError as exc:
                        held += 1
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
                    failure = self.checks.check(t, state, command.contacts, observation.contact_fz)
                    self.sim.set_torques(tau)
                    self._record(t, state, tau, solution, command, contacts, status)
                    self.sim.step(program.substeps)
                    step_ms = (time.perf_counter() - t_step) * 1e3
                    self.layout.row[self.layout.index["step_ms"]] = step_ms
                    self.writer.append(self.layout.row)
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
        except _Interrupted as exc:
            result.failure = Failure(
                "interrupted", result.sim_time, f"interrupted by {exc} at t={result.sim_time:.3f} s"
            )
        except Exception as exc:  # a defect: end the run as 'internal', keeping its trace
            result.failure = Failure(
                "internal",
                t,
                f"internal error at t={t:.3f} s: {type(exc).__name__}: {exc} "
                "(the traceback is in the run directory's traceback.txt)",
            )
            result.traceback = traceback.format_exc()
        result.wall_time = time.perf_counter() - wall0
        if result.failure is not None:
            result.status = "interrupted" if result.failure.kind == "interrupted" else "failed"
        return result

    def _solve(self, state: State, command: StepCommand) -> Solution:
        """The controller's solution for the step's levels, contacts and closures."""
        for name, cmd in command.contacts.items():
            self.controller.set_contact(name, active=cmd.active, weight=cmd.weight)
        for name, cl in command.closures.items():
            spec = self.program.closures[name].spec
            if cl.offset_a is not None:
                spec.offset_a = cl.offset_a
            self.controller.set_closure(name, active=cl.active)
        return self.controller.solve(state, command.levels)

    # ------------------------------------------------------------------ pieces
    def _execute(self, action: SimAction) -> None:
        """Grasp or release in the simulator, as a fired event asks."""
        if action.kind == "release":
            self.sim.release(action.object)
            return
        points = None if action.points is None else [np.asarray(p) for p in action.points]
        self.sim.grasp(self._link_of(action.frame), action.object, points)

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

    def _continuous(self, key: str, quat: FloatArray) -> FloatArray:
        """``quat`` or ``-quat`` (the same rotation), whichever continues the last one
        recorded under ``key``; the first is chosen with its largest component > 0.
        A trace is then continuous in time and two runs that differ in the last bits
        (a yaw of π has w ≈ 0) record the same sign, so diffs compare rotations."""
        last = self._last_quat.get(key)
        if last is None:
            flip = quat[int(np.argmax(np.abs(quat)))] < 0
        else:
            flip = float(np.dot(quat, last)) < 0
        out = -quat if flip else quat.copy()
        self._last_quat[key] = out
        return out

    def _observe(self, contacts: list[ContactSample]) -> Observation:
        objects = {}
        for name in self.layout.objects:
            p, quat = self.sim.object_pose(name)
            R = _rotation_of(quat)
            vel = self.sim.object_velocity(name)  # local linear, local angular
            objects[name] = (p, R, R @ vel[:3], R @ vel[3:])
        fz = dict.fromkeys(self._body_of_contact, 0.0)
        for c in contacts:
            for name, body in self._body_of_contact.items():
                if c.body == body:
                    fz[name] += float(c.force[2])
        return Observation(objects=objects, contact_fz=fz)

    def _record(
        self,
        t: float,
        state: State,
        tau: FloatArray,
        solution: Solution | None,
        command: StepCommand,
        contacts: list[ContactSample],
        status: int,
    ) -> None:
        L, robot, program = self.layout, self.robot, self.program
        observation = program.observation
        row = L.row
        row[0] = t
        row[L.q_slice] = robot.joint_positions(state)
        row[L.v_slice] = robot.joint_velocities(state)
        row[L.tau_slice] = tau
        if robot.floating_base:
            row[L.base : L.base + 3] = state.q[:3]
            row[L.base + 3 : L.base + 7] = self._continuous("base", state.q[3:7])
        else:
            row[L.base : L.base + 7] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
        L.set3("com", robot.com())
        ground_pts = [c.point for c in contacts if c.other == GROUND_NAME]
        ground_f = [c.force for c in contacts if c.other == GROUND_NAME]
        zmp = zmp_from_point_forces(ground_pts, ground_f, self._ground) if ground_pts else None
        i = L.index["zmp/x"]
        row[i : i + 2] = (np.nan, np.nan) if zmp is None else zmp
        for name in L.tasks:
            task = command.tasks[name]
            i = L.index[f"task/{name}/error"]
            row[i] = np.nan if task.term is None else float(np.linalg.norm(task.term.error))
            row[i + 1] = task.weight
            row[i + 2] = task.level
        for f in L.frames:
            L.set3(f"frame/{f}", robot.frame_pose(f).translation)
        for o in L.objects:
            p, R, _, _ = observation.objects[o]
            i = L.index[f"object/{o}/x"]
            row[i : i + 3] = p
            row[i + 3 : i + 7] = self._continuous(o, _quat_of(R))
        for name, cslot in program.contacts.items():
            i = L.index[f"contact/{name}/active"]
            row[i] = 1.0 if command.contacts[name].active else 0.0
            row[i + 1] = observation.contact_fz.get(name, 0.0)
            pts = robot.points_kinematics(cslot.spec.frame, cslot.spec.points).positions
            k = len(pts)
            row[i + 2 : i + 2 + 3 * k] = pts.reshape(-1)
            j = i + 2 + 3 * k
            qp_f = (
                solution.contact_forces[name].sum(axis=0)
                if solution is not None and name in solution.contact_forces
                else np.full(3, np.nan)
            )
            row[j : j + 3] = qp_f
            sim_f = np.zeros(3)
            for c in contacts:
                if c.body == cslot.body:
                    sim_f += c.force
            row[j + 3 : j + 6] = sim_f
        for name in L.closures:
            i = L.index[f"closure/{name}/x"]
            row[i : i + 3] = (
                solution.closure_forces[name][:3]
                if solution is not None and command.closures[name].active
                else 0.0
            )
        i = L.index["solver/status"]
        row[i] = status
        row[i + 1] = solution.iterations if solution is not None else np.nan
        row[i + 2] = solution.solve_ms if solution is not None else np.nan
