"""What the compiler builds at a time t: the levels, their tasks, the QPs.

Used by ``lqpscen compile FILE --at T``. The program is evaluated at the
scenario's *initial state* and at time ``T``: timed events up to ``T`` have
fired (in time order), condition events fire if their condition holds in that
state. The QPs of that step are solved so each level's report is real.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lqpscen.compile.command import FiredEvent, StepCommand
from lqpscen.compile.program import Program
from lqpscen.errors import CompileError
from lqpscen.maths.rotations import rpy_to_matrix
from lqpscen.qp.controller import Controller, Solution
from lqpscen.solve import QP
from lqpscen.tasks import Observation


@dataclass(frozen=True)
class TaskLine:
    name: str
    kind: str
    level: int
    weight: float
    stiffness: float
    rows: int
    error: float


@dataclass
class Snapshot:
    """The program's levels at time ``t`` and the solution of that step."""

    t: float
    mode: str
    levels: list[list[TaskLine]]
    inactive_tasks: list[str]
    active_contacts: list[str]
    inactive_contacts: list[str]
    constraints: list[str]
    events: list[FiredEvent]
    solution: Solution
    qps: list[QP] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return {
            "t": self.t,
            "mode": self.mode,
            "events": [
                {"time": e.time, "event": e.name, "actions": list(e.actions)} for e in self.events
            ],
            "contacts": {"active": self.active_contacts, "inactive": self.inactive_contacts},
            "constraints": self.constraints,
            "inactive_tasks": self.inactive_tasks,
            "levels": [
                {
                    "tasks": [line.__dict__ for line in level],
                    "qp": {"n": r.n, "n_eq": r.n_eq, "n_in": r.n_in},
                    "status": r.status,
                    "iterations": r.iterations,
                    "solve_ms": r.solve_ms,
                    "task_cost": r.task_cost,
                }
                for level, r in zip(self.levels, self.solution.levels, strict=False)
            ],
        }


def snapshot(program: Program, t: float) -> Snapshot:
    """Evaluate ``program`` at its initial state and time ``t`` and solve that step."""
    robot = program.robot
    state = program.initial_state
    robot.update(state)
    zero = np.zeros(3)
    program.observe(
        Observation(
            objects={
                o.name: (np.asarray(o.pose.position, float), rpy_to_matrix(*o.pose.rpy), zero, zero)
                for o in program.scenario.world.objects
            },
            contact_fz={},
        )
    )
    fired: list[FiredEvent] = []
    times = sorted({e.at for e in program.scenario.events if e.at is not None and e.at <= t})
    for te in times:
        fired += program.fire_events(te)
    fired += program.fire_events(t)
    controller = Controller(
        robot,
        program.contact_specs,
        program.closure_specs,
        settings=program.settings,
        terms=program.constraint_terms,
    )
    command = program.command(t, tuple(fired))
    # the task names go into each QP's meta
    names = [list(n) for n in command.level_names] if any(command.levels) else None
    solution = controller.solve(
        state,
        command.levels,
        command.contact_states,
        command.closures,
        names=names,
        meta={"t": t},
    )
    return describe(program, t, command, solution, fired)


def describe(
    program: Program,
    t: float,
    command: StepCommand,
    solution: Solution,
    fired: list[FiredEvent],
) -> Snapshot:
    """The snapshot of a step already solved: ``command`` the program's at ``t``,
    ``solution`` its controller's, ``fired`` the events fired up to it (``lqpscen
    compile --at T --from RUN`` describes a replayed step of a run this way)."""

    def line(name: str) -> TaskLine:
        status, slot = command.tasks[name], program.tasks[name]
        term = status.term
        if term is None:  # pragma: no cover - the levels hold evaluated tasks only
            raise CompileError(f"task '{name}' is in a level but was not evaluated")
        rows, err = int(term.J.shape[0]), float(np.linalg.norm(term.error))
        return TaskLine(name, slot.kind, status.level, status.weight, slot.task.kp, rows, err)

    lines = [[line(n) for n in level] for level in command.level_names]
    lines = lines if any(command.levels) else []
    s = program.settings
    constraints = ["equation of motion (eq. 1, base rows)"]
    if s.torque_limits:
        constraints.append("torque bounds (eq. 2)")
    if s.joint_limits:
        constraints.append(f"joint position limits, horizon h = {s.horizon:g} s (eq. 3)")
    if s.velocity_limits:
        constraints.append(f"joint velocity limits, dt = {s.dt:g} s (eq. 4)")
    active = [n for n, c in command.contacts.items() if c.active]
    if active:
        constraints.append(f"point contacts + friction cones (eqs. 5-6): {', '.join(active)}")
    held = [n for n, c in command.closures.items() if c.active]
    if held:
        constraints.append(f"loop closures (eq. 8): {', '.join(held)}")
    return Snapshot(
        t=t,
        mode=program.mode,
        levels=lines,
        inactive_tasks=[n for n, st in command.tasks.items() if st.term is None],
        active_contacts=active,
        inactive_contacts=[n for n, c in command.contacts.items() if not c.active],
        constraints=constraints,
        events=fired,
        solution=solution,
        qps=list(solution.qps),
    )


def save_qps(snap: Snapshot, directory: Path) -> list[Path]:
    """Write each level's QP to ``directory/level<k>.npz`` (replay with ``QP.load``)."""
    directory.mkdir(parents=True, exist_ok=True)
    return [qp.save(directory / f"level{k}.npz") for k, qp in enumerate(snap.qps)]
