"""What a run did: its options, its failure if any, its result and ``summary.json``.

Every run ends with a :class:`RunResult`: ``status`` ``ok``, ``failed`` or
``interrupted``, and for the last two a :class:`Failure` whose ``kind`` maps to the
command line's exit code (:data:`FAILURE_EXIT_CODES`, README).
"""

from __future__ import annotations

import json
import math
import statistics
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lqpscen.compile.command import FiredEvent

#: ``summary.json`` failure kinds, and the CLI exit code of each (README).
FAILURE_EXIT_CODES: dict[str, int] = {
    "fall": 3,
    "contact_lost": 3,
    "solver": 4,
    "non_finite": 5,
    "internal": 6,
    # the trace could not be written (the journal is kept for `lqpscen recover`)
    "output": 7,
    "interrupted": 130,
    # written by `lqpscen recover` for a run killed outright (SIGKILL: 128 + 9)
    "killed": 137,
}


@dataclass(frozen=True)
class RunOptions:
    """Limits of a run. ``duration`` cuts the scenario short (s); ``fall_height``:
    the run fails when the base is lower than this above the ground (m; None: the
    scenario's ``simulation.fall_height``, else a fraction of the base's initial height,
    :func:`lqpscen.control.failures.fall_threshold`);
    ``contact_lost_time``: an active contact whose body the simulator sees carry
    less than ``contact_lost_force`` (N) for this long (s) means the robot fell
    or tipped; ``max_held_steps``: consecutive unsolved steps during which the
    last good torques are held before the run stops."""

    duration: float | None = None
    fall_height: float | None = None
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
    #: the formatted traceback of an ``internal`` failure (written to traceback.txt)
    traceback: str | None = None
    #: what became of the optional outputs (plots, recording): "written", "skipped: …",
    #: "failed: …" — set once they are written
    outputs: dict[str, str] = field(default_factory=dict)
    #: the trace's torque-continuity figures (:mod:`lqpscen.trace.continuity`), set once
    #: the trace is written; None without a trace
    continuity: dict[str, Any] | None = None
    #: the failing steps kept under ``failures/`` (:mod:`lqpscen.control.keep`)
    failures: list[dict[str, Any]] = field(default_factory=list)
    #: median and p95 (ms) of each part of the control step (:mod:`lqpscen.control.timing`)
    split_ms: dict[str, dict[str, float]] = field(default_factory=dict)
    #: what each push did (:mod:`lqpscen.trace.disturbances`), set once the trace is
    #: written; empty for a scenario without pushes
    disturbances: list[dict[str, Any]] = field(default_factory=list)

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

        failure = None if self.failure is None else self.failure.as_dict()
        if failure is not None and self.failure is not None and self.failure.kind == "solver":
            # the diagnosis of the first of the unsolved steps the run stopped on: its top
            # three culprits
            last = [f for f in self.failures if f.get("culprits")]
            if last:
                failure["culprits"] = [c["message"] for c in last[-1]["culprits"][:3]]
                failure["culprits_time"] = last[-1]["time"]
        out = {
            "scenario": self.scenario,
            "status": self.status,
            "failure": failure,
            "sim_time": self.sim_time,
            "wall_time": self.wall_time,
            "real_time_factor": self.real_time_factor,
            "steps": self.steps,
            "timing": {
                "step_ms": stats(self.step_ms),
                "solve_ms": stats(self.solve_ms),
                "split_ms": dict(self.split_ms),
            },
            "events": [
                {"time": e.time, "event": e.name, "actions": list(e.actions)} for e in self.events
            ],
            "outputs": dict(self.outputs),
            "continuity": self.continuity,
            "disturbances": list(self.disturbances),
        }
        if self.failures:
            out["failures"] = self.failures
        return out


def write_summary(result: RunResult, path: Path) -> None:
    """``summary.json``, written atomically (unique temporary name, fsync, rename)."""
    from lqpscen.control.rundir import write_text_atomically

    write_text_atomically(path, json.dumps(result.summary(), indent=2) + "\n")
