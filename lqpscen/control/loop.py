"""The control loop: the one place where time advances.

Each control step (period ``controller.dt``):

1. read the simulator's state and contacts; ``robot.update(state)``;
2. give the program what was measured (objects, contact forces), fire events;
3. evaluate the tasks by level, hand the contacts' and closures' states to the controller,
   solve the QP(s) → τ;
4. record one trace row (state, τ, CoM, ZMP, forces, tasks, solver);
5. hold τ over ``controller.dt / simulation.dt`` simulator steps.

The run ends at the scenario's duration, or early on a failure: the robot
falls (base below :attr:`RunOptions.fall_height` or a kept contact carries no
force for :attr:`RunOptions.contact_lost_time`), a QP is not solved for more
than :attr:`RunOptions.max_held_steps` consecutive steps (the last good torques
are held meanwhile), a number is not finite, or the user interrupts (Ctrl-C /
SIGTERM). In every case the trace up to that point is written.
"""

from __future__ import annotations

import json
import math
import signal
import statistics
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lqpscen.compile.program import FiredEvent, Program, SimAction, WorldState
from lqpscen.errors import SolverError
from lqpscen.model import Robot, State
from lqpscen.qp.controller import Controller, Solution
from lqpscen.sim.protocol import Simulator
from lqpscen.sim.world import GROUND_NAME, ContactSample
from lqpscen.trace import columns as C
from lqpscen.trace.writer import TraceWriter
from lqpscen.walk.support import zmp_from_point_forces

FloatArray = NDArray[np.float64]

#: ``summary.json`` failure kinds, and the CLI exit code of each (README).
FAILURE_EXIT_CODES: dict[str, int] = {
    "fall": 3,
    "contact_lost": 3,
    "solver": 4,
    "non_finite": 5,
    "interrupted": 130,
}


@dataclass(frozen=True)
class RunOptions:
    """Limits of a run. ``duration`` cuts the scenario short (s); ``fall_height``:
    the run fails when the base is lower than this above the ground (m);
    ``contact_lost_time``: an active contact whose body the simulator sees carry
    less than ``contact_lost_force`` (N) for this long (s) means the robot fell
    or tipped; ``max_held_steps``: consecutive unsolved steps during which the
    last good torques are held before the run stops."""

    duration: float | None = None
    fall_height: float = 0.25
    contact_lost_time: float = 0.02
    contact_lost_force: float = 1.0
    max_held_steps: int = 5


@dataclass(frozen=True)
class Failure:
    """Why a run stopped early: ``kind`` (a key of :data:`FAILURE_EXIT_CODES`), when
    (simulated s), and a message naming the cause."""

    kind: str
    time: float
    message: str

    def as_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "time": self.time, "message": self.message}


@dataclass
class RunResult:
    """What a run did (``summary.json`` is :meth:`summary`)."""

    scenario: str
    status: str  # ok | failed | interrupted
    failure: Failure | None
    sim_time: float
    wall_time: float
    steps: int
    step_ms: list[float] = field(default_factory=list)
    solve_ms: list[float] = field(default_factory=list)
    events: list[FiredEvent] = field(default_factory=list)

    @property
    def real_time_factor(self) -> float:
        return self.sim_time / self.wall_time if self.wall_time > 0 else math.inf

    @property
    def exit_code(self) -> int:
        return 0 if self.failure is None else FAILURE_EXIT_CODES[self.failure.kind]

    def summary(self) -> dict[str, Any]:
        def stats(xs: list[float]) -> dict[str, float]:
            if not xs:
                return {"median": math.nan, "p95": math.nan}
            return {
                "median": statistics.median(xs),
                "p95": float(np.percentile(np.asarray(xs), 95)),
            }

        return {
            "scenario": self.scenario,
            "status": self.status,
            "failure": None if self.failure is None else self.failure.as_dict(),
            "sim_time": self.sim_time,
            "wall_time": self.wall_time,
            "real_time_factor": self.real_time_factor,
            "steps": self.steps,
            "timing": {"step_ms": stats(self.step_ms), "solve_ms": stats(self.solve_ms)},
            "events": [
                {"time": e.time, "event": e.name, "actions": list(e.actions)} for e in self.events
            ],
        }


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
            self.robot,
            [c.spec for c in program.contacts.values()],
            program.closure_specs,
            settings=program.settings,
        )
        self.layout = TraceLayout(program)
        self.writer = writer_factory(self.layout.columns)
        self._body_of_contact = {n: c.body for n, c in program.contacts.items()}
        self._ground = program.scenario.simulation.ground.height
        self._lost_since: dict[str, float] = {}
        self._last_quat: dict[str, FloatArray] = {}

    # ------------------------------------------------------------------ run
    def run(self, progress: Callable[[float, float], None] | None = None) -> RunResult:
        """Simulate until the duration or a failure; the trace is in ``self.writer``."""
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
        step = 0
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
                    # objects first: their measured state completes the model's state
                    program.observe(self._world(contacts))
                    self.robot.update(state)
                    fired = program.fire_events(t)
                    for ev in fired:
                        self.writer.add_event(ev.time, ev.name, list(ev.actions))
                        for action in ev.sim_actions:
                            self._execute(action)
                    result.events.extend(fired)
                    levels, terms = program.levels(t)
                    contact_states = program.sync_contacts(t)
                    solution: Solution | None = None
                    status = 0
                    try:
                        solution = self.controller.solve(
                            state, levels, contact_states, program.closure_states()
                        )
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
                    failure = self._check_fall(state, contacts, t)
                    self.sim.set_torques(tau)
                    self._record(t, state, tau, solution, terms, contacts, status)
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
        result.wall_time = time.perf_counter() - wall0
        if result.failure is not None:
            result.status = "interrupted" if result.failure.kind == "interrupted" else "failed"
        return result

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

    def _world(self, contacts: list[ContactSample]) -> WorldState:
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
        return WorldState(objects=objects, contact_fz=fz)

    def _check_fall(self, state: State, contacts: list[ContactSample], t: float) -> Failure | None:
        opts = self.options
        if self.robot.floating_base and state.q[2] - self._ground < opts.fall_height:
            return Failure(
                "fall",
                t,
                f"the robot fell: base height {state.q[2] - self._ground:.3f} m above the ground "
                f"at t={t:.3f} s (threshold {opts.fall_height} m)",
            )
        world = self.program.world
        for name, slot in self.program.contacts.items():
            kept = slot.active and slot.deactivate_at is None and slot.weight.value(t) <= 1.0
            if not kept or world.contact_fz.get(name, 0.0) >= opts.contact_lost_force:
                self._lost_since.pop(name, None)
                continue
            since = self._lost_since.setdefault(name, t)
            if t - since >= opts.contact_lost_time:
                return Failure(
                    "contact_lost",
                    t,
                    f"contact '{name}' (body {slot.body}) carries no force since "
                    f"t={since:.3f} s although the scenario keeps it: the robot tipped or fell",
                )
        return None

    def _record(
        self,
        t: float,
        state: State,
        tau: FloatArray,
        solution: Solution | None,
        terms: dict[str, Any],
        contacts: list[ContactSample],
        status: int,
    ) -> None:
        L, robot, program = self.layout, self.robot, self.program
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
            slot = program.tasks[name]
            term = terms.get(name)
            i = L.index[f"task/{name}/error"]
            row[i] = np.nan if term is None else float(np.linalg.norm(term.error))
            row[i + 1] = slot.weight.value(t) if slot.active else 0.0
            row[i + 2] = slot.level
        for f in L.frames:
            L.set3(f"frame/{f}", robot.frame_pose(f).translation)
        for o in L.objects:
            p, R, _, _ = program.world.objects[o]
            i = L.index[f"object/{o}/x"]
            row[i : i + 3] = p
            row[i + 3 : i + 7] = self._continuous(o, _quat_of(R))
        for name, cslot in program.contacts.items():
            i = L.index[f"contact/{name}/active"]
            row[i] = 1.0 if cslot.active else 0.0
            row[i + 1] = program.world.contact_fz.get(name, 0.0)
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
                if solution is not None and program.closures[name].active
                else 0.0
            )
        i = L.index["solver/status"]
        row[i] = status
        row[i + 1] = solution.iterations if solution is not None else np.nan
        row[i + 2] = solution.solve_ms if solution is not None else np.nan


def write_summary(result: RunResult, path: Path) -> None:
    """``summary.json``, written atomically."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(result.summary(), indent=2) + "\n")
    tmp.replace(path)
