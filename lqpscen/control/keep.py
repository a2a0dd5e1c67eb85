"""What a run keeps beside its trace to replay and explain any step.

**Inputs** (``inputs.npz``). The program and the controller are a deterministic
function of what the loop hands them each step: the simulator's state (q, v, in
Pinocchio's coordinates) and the observation (free objects' poses and twists, each
contact's measured normal force). :class:`StepInputs` keeps these, exactly (float64,
rotation matrices as measured), one row per control step; replaying the program and
the controller over them (:mod:`lqpscen.control.replay`) rebuilds every step — fired
events, behaviours, schedules and the solvers' warm-start state — as it was. The
trace's columns alone do not suffice: it has no base velocity and no object twist.
Arrays: ``time`` (k,), ``q`` (k, nq), ``v`` (k, nv), ``contact_fz`` (k, nc) and per
object ``object/<name>`` (k, 18: p, R row-major, v, ω, world); ``header`` a JSON
object ``{"format", "objects", "contacts"}``.

**Failures** (``failures/<time>/``). On a step whose QP was not solved the loop keeps
each level's QP (the levels above the failing one solved, the failing one last, their
rows named by :mod:`lqpscen.qp.rows`), the state and the program's state; they are
written with the run directory (:func:`write_failures`), each file atomically:
``level<k>.npz`` (:meth:`lqpscen.solve.QP.save`'s format), ``state.npz`` (``q``, ``v``) and
``program.json`` (time, level names, fired events, contacts, grasps, tasks' weights,
levels and errors, the solver's message). A step that solves costs nothing.
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from lqpscen.errors import SolverError, TraceError
from lqpscen.solve import QP
from lqpscen.trace.durable import write_atomically

if TYPE_CHECKING:  # at run time only where used: `lqpscen explain` starts fast
    from lqpscen.compile.command import FiredEvent, StepCommand
    from lqpscen.model import State
    from lqpscen.tasks import Observation

FloatArray = NDArray[np.float64]

INPUTS_FILE = "inputs.npz"
FAILURES_DIR = "failures"
INPUTS_FORMAT = 1
#: at most this many failing steps are kept per run (the first ones)
MAX_KEPT = 20


class StepInputs:
    """The per-step inputs of the program (module docstring), kept in memory."""

    def __init__(self, objects: tuple[str, ...], contacts: tuple[str, ...]) -> None:
        self.objects = objects
        self.contacts = contacts
        self._time: list[float] = []
        self._q: list[FloatArray] = []
        self._v: list[FloatArray] = []
        self._fz: list[list[float]] = []
        self._obj: list[FloatArray] = []

    def __len__(self) -> int:
        return len(self._time)

    def add(self, t: float, state: State, observation: Observation) -> None:
        self._time.append(t)
        self._q.append(state.q.copy())
        self._v.append(state.v.copy())
        fz = observation.contact_fz
        self._fz.append([fz.get(n, 0.0) for n in self.contacts])
        if self.objects:
            parts = []
            for name in self.objects:
                p, R, v, w = observation.objects[name]
                parts += [p, np.ravel(R), v, w]
            self._obj.append(np.concatenate(parts))

    def arrays(self) -> dict[str, Any]:
        k = len(self._time)

        def rows(values: list[NDArray[np.float64]]) -> NDArray[np.float64]:
            # a run stopped before its first step (interrupted at start-up) has none
            return np.array(values, dtype=np.float64).reshape(k, -1) if k else np.zeros((0, 0))

        out: dict[str, Any] = {
            "time": np.array(self._time, dtype=np.float64),
            "q": rows(self._q),
            "v": rows(self._v),
            "contact_fz": np.array(self._fz, dtype=np.float64).reshape(k, len(self.contacts)),
        }
        if self.objects:
            block = np.array(self._obj, dtype=np.float64).reshape(k, 18 * len(self.objects))
            for i, name in enumerate(self.objects):
                out[f"object/{name}"] = block[:, 18 * i : 18 * i + 18]
        header = {"format": INPUTS_FORMAT, "objects": list(self.objects)}
        header["contacts"] = list(self.contacts)
        out["header"] = np.array(json.dumps(header))
        return out

    def write(self, path: Path) -> Path:
        """``inputs.npz``, atomically."""
        arrays = self.arrays()
        return write_atomically(path, lambda f: np.savez(f, **arrays))


@dataclass(frozen=True)
class RecordedInputs:
    """``inputs.npz`` read back: :meth:`state` and :meth:`observation` of step i."""

    time: FloatArray
    q: FloatArray
    v: FloatArray
    contact_fz: FloatArray
    objects: dict[str, FloatArray]
    contacts: tuple[str, ...]

    @classmethod
    def load(cls, path: Path) -> RecordedInputs:
        try:
            with np.load(path, allow_pickle=False) as data:
                header = json.loads(str(data["header"]))
                objects = {n: np.array(data[f"object/{n}"]) for n in header["objects"]}
                return cls(
                    np.array(data["time"]),
                    np.array(data["q"]),
                    np.array(data["v"]),
                    np.array(data["contact_fz"]),
                    objects,
                    tuple(header["contacts"]),
                )
        except FileNotFoundError:
            raise TraceError(
                f"{path}: no such file; runs made before replay was possible have none "
                "(run the scenario again)"
            ) from None
        except (OSError, KeyError, ValueError) as exc:
            raise TraceError(f"{path}: not a run's inputs file: {exc}") from exc

    def __len__(self) -> int:
        return len(self.time)

    def state(self, i: int) -> State:
        from lqpscen.model import State

        return State(self.q[i].copy(), self.v[i].copy())

    def observation(self, i: int) -> Observation:
        from lqpscen.tasks import Observation

        objects = {}
        for name, block in self.objects.items():
            row = block[i]
            objects[name] = (
                row[:3].copy(),
                row[3:12].reshape(3, 3).copy(),
                row[12:15].copy(),
                row[15:18].copy(),
            )
        fz = {n: float(self.contact_fz[i, j]) for j, n in enumerate(self.contacts)}
        return Observation(objects=objects, contact_fz=fz)

    def step_at(self, t: float) -> int:
        """The index of the step that starts at ``t`` (s), to within half a period."""
        if not len(self.time):
            raise TraceError("the run recorded no step")
        i = int(np.argmin(np.abs(self.time - t)))
        dt = float(self.time[1] - self.time[0]) if len(self.time) > 1 else math.inf
        if abs(self.time[i] - t) > 0.5 * dt:
            raise TraceError(
                f"no step of the run at t = {t:g} s: it holds steps from {self.time[0]:g} to "
                f"{self.time[-1]:g} s"
            )
        return i


@dataclass
class KeptFailure:
    """One failing step, kept in memory until the run directory is written."""

    time: float
    level: str
    status: str
    message: str
    qps: list[QP]
    state: State
    program: dict[str, Any]
    #: the diagnosis's top culprits, filled in when the run directory is written
    culprits: list[dict[str, Any]] = field(default_factory=list)


def program_state(command: StepCommand, events: list[FiredEvent]) -> dict[str, Any]:
    """The program's state at a step (``program.json``): what it commanded."""
    return {
        "time": command.time,
        "levels": [list(n) for n in command.level_names],
        "events": [{"time": e.time, "event": e.name, "actions": list(e.actions)} for e in events],
        "contacts": {
            n: {"active": c.active, "weight": c.weight, "carries_load": c.carries_load}
            for n, c in command.contacts.items()
        },
        "closures": {n: {"active": bool(c.active)} for n, c in command.closures.items()},
        "tasks": {
            n: {
                "level": s.level,
                "weight": s.weight,
                "error": None if s.term is None else float(np.linalg.norm(s.term.error)),
            }
            for n, s in command.tasks.items()
        },
    }


def keep_failure(
    exc: SolverError,
    controller: Any,
    state: State,
    command: StepCommand,
    events: list[FiredEvent],
) -> KeptFailure:
    """The failing step of ``exc`` with its QPs named (``meta["rows"]``)."""
    from lqpscen.qp.rows import name_rows

    qps = [q for q in exc.levels if isinstance(q, QP)]
    for qp, names in zip(qps, command.level_names, strict=False):
        qp.meta["task_names"] = list(names)
        qp.meta["time"] = command.time
    if qps and controller.layout is not None:
        name_rows(controller, state, qps, command.level_names)
    level = qps[-1].name if qps else "?"
    return KeptFailure(
        command.time, level, exc.status, str(exc), qps, state.copy(), program_state(command, events)
    )


def failure_dir_name(t: float, dt: float) -> str:
    """``failures/<time>`` with as many decimals as the control period needs (≥ 3)."""
    decimals = max(3, math.ceil(-math.log10(dt) - 1e-9)) if dt > 0 else 6
    return f"{t:.{decimals}f}"


def write_failures(kept: list[KeptFailure], run_dir: Path, dt: float) -> list[dict[str, Any]]:
    """Write each kept failure under ``run_dir/failures/<time>/``; returns the
    summary's list of them."""
    out = []
    for f in kept:
        d = run_dir / FAILURES_DIR / failure_dir_name(f.time, dt)
        files = []
        for k, qp in enumerate(f.qps):
            files.append(write_atomically(d / f"level{k}.npz", qp.write).name)
        buf = io.BytesIO()
        np.savez(buf, q=f.state.q, v=f.state.v)
        _write(d / "state.npz", buf.getvalue())
        text = json.dumps({**f.program, "message": f.message, "status": f.status}, indent=2)
        _write(d / "program.json", text.encode("utf-8"))
        entry: dict[str, Any] = {
            "time": f.time,
            "directory": str(d.relative_to(run_dir)),
            "level": f.level,
            "status": f.status,
            "files": files + ["state.npz", "program.json"],
        }
        if f.culprits:
            entry["culprits"] = f.culprits
        out.append(entry)
    return out


def _write(path: Path, data: bytes) -> Path:
    return write_atomically(path, lambda fh: fh.write(data))


__all__ = [
    "FAILURES_DIR",
    "INPUTS_FILE",
    "MAX_KEPT",
    "KeptFailure",
    "RecordedInputs",
    "StepInputs",
    "failure_dir_name",
    "keep_failure",
    "program_state",
    "write_failures",
]
