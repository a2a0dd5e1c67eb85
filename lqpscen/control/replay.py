"""Replay any control step of a run: the program and the controller rebuilt as they were.

The program (events, behaviours, schedules, grasps) and the controller (its layout and
the warm-start state of every level's solver: the active set the screening tries
first, PIQP's in-place updates and reused equilibration — :mod:`lqpscen.solve.piqp_solver`)
are deterministic functions of the sequence of their inputs, which the run kept in
``inputs.npz`` (:mod:`lqpscen.control.keep`). So the replay of step k runs the
program and the controller — not the simulator — over steps 0..k with those inputs,
exactly as the loop did (:class:`~lqpscen.control.loop.ControlLoop`): each step
``program.step(t, state, observation)`` then ``controller.solve``. Its solution at
step k is the recorded one to the last bits (the tests check |Δτ| ≤ 1e-9 N·m); a step
whose QP failed fails again, with the same QPs.

Cost: one controller step per step replayed (about a millisecond), no simulation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from lqpscen.compile.command import FiredEvent, StepCommand
from lqpscen.compile.program import Program
from lqpscen.control.keep import INPUTS_FILE, RecordedInputs
from lqpscen.errors import SolverError, TraceError
from lqpscen.model import State
from lqpscen.qp.controller import Controller, Solution
from lqpscen.spec import models as sm

FloatArray = NDArray[np.float64]


@dataclass
class Replay:
    """One step of a run, replayed: the ``program`` and ``controller`` as they were at
    step ``step`` (time ``time``, s) with its ``state`` and ``command``; ``solution``
    (None when its QP was not solved: ``error`` then), the events fired up to it, and
    the torques the run recorded at that step (``recorded_tau``, N·m; NaN-free)."""

    program: Program
    controller: Controller
    step: int
    time: float
    state: State
    command: StepCommand
    solution: Solution | None
    error: SolverError | None
    events: list[FiredEvent]
    recorded_tau: FloatArray | None


def replay_run(
    scenario: sm.Scenario,
    run_dir: Path,
    t: float,
    program: Program | None = None,
    on_step: Callable[[int, Solution | None], None] | None = None,
) -> Replay:
    """Replay the step of ``run_dir`` at time ``t`` (s) for the run's ``scenario``
    (module docstring). ``program``: a freshly compiled program of it (else compiled
    here); ``on_step(i, solution)`` is called after each step replayed (None: its QP
    was not solved)."""
    from lqpscen.control.run import compile_scenario

    run_dir = Path(run_dir)
    inputs = RecordedInputs.load(run_dir / INPUTS_FILE)
    k = inputs.step_at(t)
    program = program if program is not None else compile_scenario(scenario)
    if inputs.q.shape[1] != program.initial_state.q.shape[0]:
        raise TraceError(
            f"{run_dir}: the run's state has {inputs.q.shape[1]} coordinates, the "
            f"scenario's robot {program.initial_state.q.shape[0]}: not a run of this scenario"
        )
    controller = Controller(  # as the loop builds it (lqpscen.control.loop)
        program.robot,
        program.contact_specs,
        program.closure_specs,
        settings=program.settings,
        terms=program.constraint_terms,
    )
    events: list[FiredEvent] = []
    solution: Solution | None = None
    error: SolverError | None = None
    for i in range(k + 1):
        state = inputs.state(i)
        command = program.step(float(inputs.time[i]), state, inputs.observation(i))
        events.extend(command.events)
        try:
            solution = controller.solve(
                state, command.levels, command.contact_states, command.closures
            )
            error = None
        except SolverError as exc:  # as in the loop: the solvers' state is what it left
            solution, error = None, exc
        if on_step is not None:
            on_step(i, solution)
    return Replay(
        program,
        controller,
        k,
        float(inputs.time[k]),
        state,
        command,
        solution,
        error,
        events,
        _recorded_tau(run_dir, program, k),
    )


def _recorded_tau(run_dir: Path, program: Program, k: int) -> FloatArray | None:
    """The torques the trace holds at step ``k`` (None without a trace)."""
    from lqpscen.trace.reader import Trace

    path = run_dir / "trace.parquet"
    if not path.exists():
        return None
    trace = Trace.load(path)
    if k >= len(trace):
        return None
    return np.array([trace.array(f"tau/{j}")[k] for j in program.robot.joint_names])


__all__ = ["Replay", "replay_run"]
