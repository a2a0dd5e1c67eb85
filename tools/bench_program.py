"""Per-step cost of the program, and its commands compared bit for bit between versions.

The program (``Program.step``: the model update, the events, the behaviours and every
active task's term, eq. 11) is a deterministic function of the states and observations
it is given, which a run keeps in ``inputs.npz``. ``replay`` feeds those inputs to a
freshly compiled program (no controller, no simulator) and times each step's two parts
as the loop's ``timing.split_ms`` does: ``model`` (``Robot.update``) and ``tasks``
(the rest of ``Program.step``).

``--against PACKAGE`` replays a second version of lqpscen in the same process, step by
step in alternating order (so both see the same load), and compares the two programs'
commands at every step — each task's weight, J, J̇v, v̇des, err_p and err_d, each
contact's state — to the last bit. ``snapshot REV DIR`` makes such a version: the
``lqpscen`` package of git revision ``REV`` copied to ``DIR/lqpscen_old`` with its
imports renamed (then ``PYTHONPATH=DIR ... --against lqpscen_old``). ``profile`` is
cProfile of the same replay on the thread's CPU clock, per control step. ``traces A B``
compares two runs' trace columns the same way (the columns timing the run are left
out).

    uv run python tools/bench_program.py snapshot main /tmp/old
    PYTHONPATH=/tmp/old uv run python tools/bench_program.py replay scenarios/walk.toml --inputs RUN_DIR --against lqpscen_old [--rounds 3] [--window 2 8]
    uv run python tools/bench_program.py profile scenarios/walk.toml --inputs RUN_DIR [--package lqpscen_old]
    uv run python tools/bench_program.py traces RUN_A RUN_B

Prints one JSON document on stdout. Not a test: the times depend on the machine.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import importlib  # noqa: E402
import json  # noqa: E402
import re  # noqa: E402
import subprocess  # noqa: E402
import tarfile  # noqa: E402
import time  # noqa: E402
from io import BytesIO  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402


def _stats(ns: np.ndarray) -> dict[str, float]:
    us = ns * 1e-3
    return {
        "median_us": round(float(np.median(us)), 2),
        "p10_us": round(float(np.percentile(us, 10)), 2),
        "p95_us": round(float(np.percentile(us, 95)), 2),
        "mean_us": round(float(np.mean(us)), 2),
    }


def _command_rows(command: Any) -> dict[str, np.ndarray]:
    """One float vector per task and contact: what the controller reads of the step."""
    out: dict[str, np.ndarray] = {}
    for name, status in command.tasks.items():
        parts = [np.array([status.weight, status.level], dtype=float)]
        term = status.term
        if term is not None:
            parts += [
                np.asarray(term.J, dtype=float).ravel(),
                np.asarray(term.drift, dtype=float).ravel(),
                np.asarray(term.vdot_des, dtype=float).ravel(),
                np.asarray(term.error, dtype=float).ravel(),
                np.asarray(term.error_dot, dtype=float).ravel(),
            ]
        out[f"task/{name}"] = np.concatenate(parts)
    for name, c in command.contacts.items():
        out[f"contact/{name}"] = np.array([c.active, c.weight, c.carries_load], dtype=float)
    out["levels"] = np.array([len(level) for level in command.levels], dtype=float)
    return out


class _Version:
    """One importable lqpscen package (by name): its program on the scenario."""

    def __init__(self, package: str, scenario: Path) -> None:
        self.package = package
        spec = importlib.import_module(f"{package}.spec")
        run = importlib.import_module(f"{package}.control.run")
        self.root = str(Path(importlib.import_module(package).__file__ or "").parent)
        self._scenario = spec.load(scenario)
        self._compile = run.compile_scenario
        self.program: Any = None

    def compile(self) -> None:
        self.program = self._compile(self._scenario)


class _Difference:
    """The largest differences, per key, between two versions' commands over the steps."""

    def __init__(self) -> None:
        self.keys: dict[str, dict[str, Any]] = {}

    def add(self, step: int, a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
        for key in sorted(set(a) | set(b)):
            entry = self.keys.setdefault(key, {"identical": True})
            x, y = a.get(key), b.get(key)
            if x is None or y is None or x.shape != y.shape:
                entry["identical"] = False
                entry.setdefault("shape_differs_from_step", step)
                continue
            if np.array_equal(x, y, equal_nan=True):
                continue
            d = np.abs(x - y)
            scale = np.maximum(np.abs(x), np.abs(y))
            rel = float(np.nanmax(d / np.where(scale > 0, scale, 1.0)))
            if entry["identical"]:
                entry.update(identical=False, first_step=step, max_abs=0.0, max_rel=0.0)
            entry["max_abs"] = max(entry["max_abs"], float(np.nanmax(d)))
            entry["max_rel"] = max(entry["max_rel"], rel)

    def report(self) -> dict[str, Any]:
        return {
            "all_identical": all(v["identical"] for v in self.keys.values()),
            "differing": {k: v for k, v in self.keys.items() if not v["identical"]},
            "keys_compared": len(self.keys),
        }


def replay(args: argparse.Namespace) -> dict[str, Any]:
    scenario = Path(args.scenario)
    versions = [_Version("lqpscen", scenario)]
    if args.against:
        versions.append(_Version(args.against, scenario))
    keep = importlib.import_module("lqpscen.control.keep")
    inputs = keep.RecordedInputs.load(Path(args.inputs) / keep.INPUTS_FILE)
    n = len(inputs) if args.steps is None else min(args.steps, len(inputs))
    states = [inputs.state(i) for i in range(n)]
    observations = [inputs.observation(i) for i in range(n)]
    times = [float(x) for x in inputs.time[:n]]
    window = np.ones(n, dtype=bool)
    if args.window is not None:
        window = np.array([args.window[0] <= t < args.window[1] for t in times])
    marks: list[int] = []
    # wall time, as the loop's split; or this thread's CPU time, which leaves out the
    # time the thread waits for a core (a loaded machine)
    clock = time.perf_counter_ns if args.clock == "wall" else time.thread_time_ns

    def mark(part: str) -> None:
        marks.append(clock())

    rounds = []
    difference = _Difference()
    for r in range(args.rounds):
        for v in versions:
            v.compile()
        ns = np.zeros((len(versions), n, 2), dtype=np.int64)
        for i in range(n):
            order = range(len(versions)) if i % 2 == 0 else reversed(range(len(versions)))
            commands: dict[int, Any] = {}
            for j in order:
                marks.clear()
                t0 = clock()
                commands[j] = versions[j].program.step(times[i], states[i], observations[i], mark)
                t1 = clock()
                ns[j, i] = (marks[0] - t0, t1 - marks[0])
            if r == 0 and len(versions) == 2:
                difference.add(i, _command_rows(commands[0]), _command_rows(commands[1]))
        entry: dict[str, Any] = {}
        for j, v in enumerate(versions):
            entry[v.package] = {
                "model": _stats(ns[j, window, 0]),
                "tasks": _stats(ns[j, window, 1]),
            }
        if len(versions) == 2:
            ratio = ns[0, window] / np.maximum(ns[1, window], 1)
            entry["ratio_per_step_median"] = {
                "model": round(float(np.median(ratio[:, 0])), 3),
                "tasks": round(float(np.median(ratio[:, 1])), 3),
            }
        rounds.append(entry)
    out: dict[str, Any] = {
        "versions": {v.package: v.root for v in versions},
        "scenario": args.scenario,
        "steps": n,
        "clock": args.clock,
        "window_s": args.window,
        "steps_in_window": int(window.sum()),
        "load_average": [round(x, 2) for x in os.getloadavg()],
        "rounds": rounds,
    }
    if len(versions) == 2:
        out["commands"] = difference.report()
    return out


def profile(args: argparse.Namespace) -> dict[str, Any]:
    """cProfile of ``Program.step`` over a run's inputs, timed by this thread's CPU clock
    (a loaded machine's waits left out): the program's functions by cumulative time,
    with calls and cost per control step."""
    import cProfile
    import pstats

    version = _Version(args.package, Path(args.scenario))
    keep = importlib.import_module(f"{args.package}.control.keep")
    inputs = keep.RecordedInputs.load(Path(args.inputs) / keep.INPUTS_FILE)
    n = len(inputs) if args.steps is None else min(args.steps, len(inputs))
    states = [inputs.state(i) for i in range(n)]
    observations = [inputs.observation(i) for i in range(n)]
    version.compile()
    program = version.program
    profiler = cProfile.Profile(time.thread_time)
    profiler.enable()
    for i in range(n):
        program.step(float(inputs.time[i]), states[i], observations[i])
    profiler.disable()
    stats = pstats.Stats(profiler).stats  # type: ignore[attr-defined]
    rows = []
    for (file, line, name), (_, calls, own, cumulative, _) in stats.items():
        if not re.search(r"(compile|tasks|walk|model)[/\\]", file) or args.package not in file:
            continue
        where = file.split(f"{args.package}", 1)[-1].lstrip("/\\")
        rows.append(
            {
                "function": f"{where}:{line}({name})",
                "calls_per_step": round(calls / n, 2),
                "us_per_call": round(cumulative / calls * 1e6, 2),
                "us_per_step": round(cumulative / n * 1e6, 2),
                "own_us_per_step": round(own / n * 1e6, 2),
            }
        )
    rows.sort(key=lambda r: -r["us_per_step"])
    return {
        "package": version.root,
        "steps": n,
        "clock": "thread CPU",
        "functions": rows[: args.top],
    }


def snapshot(args: argparse.Namespace) -> dict[str, Any]:
    """``lqpscen`` at git revision ``rev`` as the package ``lqpscen_old`` under ``dir``."""
    archive = subprocess.run(
        ["git", "archive", "--format=tar", args.rev, "lqpscen"],
        check=True,
        capture_output=True,
    ).stdout
    dest = Path(args.dir)
    root = dest / args.name
    if root.exists():
        raise SystemExit(f"{root} exists: remove it or choose another directory")
    dest.mkdir(parents=True, exist_ok=True)
    with tarfile.open(fileobj=BytesIO(archive)) as tar:
        for member in tar.getmembers():
            if not member.isfile():
                continue
            data = tar.extractfile(member)
            if data is None:
                continue
            target = root / Path(member.name).relative_to("lqpscen")
            target.parent.mkdir(parents=True, exist_ok=True)
            content = data.read()
            if target.suffix == ".py":
                text = content.decode("utf-8")
                text = re.sub(r"\blqpscen\.", f"{args.name}.", text)
                text = re.sub(r"\bfrom lqpscen import\b", f"from {args.name} import", text)
                text = re.sub(
                    r"^(\s*)import lqpscen$", rf"\1import {args.name} as lqpscen", text, flags=re.M
                )
                content = text.encode("utf-8")
            target.write_bytes(content)
    return {"rev": args.rev, "package": str(root)}


def _difference(a: np.ndarray, b: np.ndarray) -> dict[str, Any]:
    if a.shape != b.shape:
        return {"identical": False, "shapes": [list(a.shape), list(b.shape)]}
    if np.array_equal(a, b, equal_nan=True):
        return {"identical": True}
    d = np.abs(a - b)
    scale = np.maximum(np.abs(a), np.abs(b))
    rel = d / np.where(scale > 0, scale, 1.0)
    return {
        "identical": False,
        "entries_differing": int(np.count_nonzero(d)),
        "max_abs": float(np.nanmax(d)),
        "max_rel": float(np.nanmax(rel)),
    }


def traces(args: argparse.Namespace) -> dict[str, Any]:
    from lqpscen.trace.reader import Trace

    a, b = Trace.load(args.a), Trace.load(args.b)
    timed = [c for c in a.columns if c.endswith("_ms") or c.startswith("timing/")]
    compared = [c for c in a.columns if c not in timed and c in b.columns]
    differing = {}
    if len(a) == len(b):
        for c in compared:
            d = _difference(a.array(c), b.array(c))
            if not d["identical"]:
                differing[c] = d
    missing = sorted(set(a.columns) ^ set(b.columns))
    return {
        "rows": [len(a), len(b)],
        "left_out": timed,
        "columns_compared": len(compared),
        "columns_missing_in_one": missing,
        "columns_differing": differing,
        "all_identical": not differing and not missing and len(a) == len(b),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("replay", help="time Program.step over a run's inputs")
    p.add_argument("scenario", nargs="?", default="scenarios/walk.toml")
    p.add_argument("--inputs", required=True, help="a run directory of this scenario")
    p.add_argument("--against", default=None, help="another lqpscen package, by name")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--steps", type=int, default=None)
    p.add_argument("--window", type=float, nargs=2, default=None, metavar=("FROM", "TO"))
    p.add_argument("--clock", choices=("wall", "cpu"), default="wall")
    p.set_defaults(fn=replay)
    f = sub.add_parser("profile", help="cProfile of Program.step over a run's inputs")
    f.add_argument("scenario", nargs="?", default="scenarios/walk.toml")
    f.add_argument("--inputs", required=True, help="a run directory of this scenario")
    f.add_argument("--package", default="lqpscen", help="which lqpscen package, by name")
    f.add_argument("--steps", type=int, default=None)
    f.add_argument("--top", type=int, default=25)
    f.set_defaults(fn=profile)
    s = sub.add_parser("snapshot", help="a git revision's lqpscen as package lqpscen_old")
    s.add_argument("rev")
    s.add_argument("dir")
    s.add_argument("--name", default="lqpscen_old")
    s.set_defaults(fn=snapshot)
    t = sub.add_parser("traces", help="compare two runs' traces column by column")
    t.add_argument("a")
    t.add_argument("b")
    t.set_defaults(fn=traces)
    args = parser.parse_args()
    print(json.dumps(args.fn(args), indent=1))


if __name__ == "__main__":
    main()
