"""The whole ``lqpscen run`` process: its wall time, and where it goes outside the steps.

Two measurements, each printed in one JSON document on stdout:

- ``process``: ``python -m lqpscen run SCENARIO --no-recording --no-plots -q`` in a
  fresh process, ``--rounds`` times, timed from outside (wall, CPU of the child); the
  real-time factor is the simulated time over the *process's* wall time (start-up and
  outputs included), not the loop's. ``--checkout DIR`` (repeatable) runs another
  checkout's ``lqpscen`` (put first on ``PYTHONPATH``) in the same rounds, alternating
  with this one: before / after comparisons on a loaded machine.
- ``phases`` (``--phases``): one more process per checkout in which the same command
  runs through :func:`lqpscen.cli.entry` (``main`` where there is none) with timers around the run's stages (imports,
  validation, the program's compile, DART's construction — URDF parsing, leaf pruning,
  ``addSkeleton`` —, the loop's construction, the reset, the control steps, and each
  output written), inclusive seconds; ``…/other`` is a stage's time outside its timed
  parts, and ``process/start`` the interpreter's start-up before the first timer,
  ``process/exit`` its shutdown after the run's last output. ``cpu_phases``: the same
  stages in the process's CPU time, which waiting for a busy CPU does not inflate.

    uv run python tools/bench_run.py [scenarios/walk.toml] [--duration 8] [--rounds 3] [--phases]
        [--checkout /tmp/before]

Bytecode caches are used as a user's install has them (``PYTHONDONTWRITEBYTECODE`` is
removed from the children's environment; the first round writes them). Not a test:
figures depend on the machine and its load, printed with each run.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent.parent


def child_env(checkout: Path | None) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env.setdefault(var, "1")
    if checkout is not None:
        env["PYTHONPATH"] = os.pathsep.join(
            [str(checkout)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else [])
        )
    return env


def run_args(scenario: str, out: Path, duration: float | None) -> list[str]:
    args = ["run", scenario, "--out", str(out), "--overwrite", "--no-recording", "--no-plots"]
    args += ["-q"] + ([] if duration is None else ["--duration", repr(duration)])
    return args


def timed_process(cmd: list[str], env: dict[str, str], out: Path, cwd: Path) -> dict[str, Any]:
    """Run ``cmd`` in ``cwd``; its wall and CPU time, and what its run's summary says."""
    load = os.getloadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    summary = json.loads((out / "summary.json").read_text())
    sim_time = float(summary["sim_time"])
    return {
        "load_1min": round(load, 2),
        "wall_s": round(wall, 3),
        "cpu_s": round((after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), 3),
        "sim_time_s": sim_time,
        "real_time_factor": round(sim_time / wall, 3),
        "loop_wall_s": round(float(summary["wall_time"]), 3),
        "outside_loop_s": round(wall - float(summary["wall_time"]), 3),
        "step_ms_median": round(float(summary["timing"]["step_ms"]["median"]), 4),
        "stdout": proc.stdout.strip(),
    }


# ---------------------------------------------------------------------- phases (child)
class Phases:
    """Inclusive wall times (s) of named stages, nested by ``/`` in their names."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}
        self.cpu: dict[str, float] = {}  # the process's CPU time: not inflated by waiting

    def add(self, name: str, seconds: float, cpu: float) -> None:
        self.seconds[name] = self.seconds.get(name, 0.0) + seconds
        self.cpu[name] = self.cpu.get(name, 0.0) + cpu

    @contextmanager
    def timing(self, name: str) -> Iterator[None]:
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            yield
        finally:
            self.add(name, time.perf_counter() - t0, time.process_time() - c0)

    def wrap(self, owner: Any, attr: str, name: str) -> None:
        """Time every call of ``owner.attr`` (a module function, a method, a pybind
        method) under ``name``."""
        original: Callable[..., Any] = getattr(owner, attr)
        phases = self

        def wrapper(*args: Any, **kwargs: Any) -> Any:
            t0, c0 = time.perf_counter(), time.process_time()
            try:
                return original(*args, **kwargs)
            finally:
                phases.add(name, time.perf_counter() - t0, time.process_time() - c0)

        if isinstance(owner, type) and isinstance(owner.__dict__.get(attr), classmethod):
            setattr(owner, attr, classmethod(lambda cls, *a, **k: wrapper(*a, **k)))
        else:
            setattr(owner, attr, wrapper)

    def table(self, total: float, cpu: bool = False) -> dict[str, Any]:
        """Each stage's seconds (wall, or the process's CPU time), with ``<stage>/other``
        for its untimed remainder."""
        seconds = self.cpu if cpu else self.seconds
        out: dict[str, Any] = {}
        names = sorted(seconds)
        for name in names:
            out[name] = round(seconds[name], 4)
            children = [
                n for n in names if n.startswith(name + "/") and "/" not in n[len(name) + 1 :]
            ]
            if children:
                rest = seconds[name] - sum(seconds[c] for c in children)
                out[name + "/other"] = round(rest, 4)
        top = [n for n in names if "/" not in n]
        out["other"] = round(total - sum(seconds[n] for n in top), 4)
        return out


def child(args: argparse.Namespace) -> None:
    """The instrumented run: import, wrap the stages, run through the CLI."""
    t_main, c_main = time.perf_counter(), time.process_time()
    phases = Phases()
    with phases.timing("imports"):
        with phases.timing("imports/cli"):
            import lqpscen.cli as cli
        # the modules run_scenario imports lazily, in its order
        with phases.timing("imports/control.run"):
            import lqpscen.control.run as run_mod
        with phases.timing("imports/sim.dartsim"):
            import dartpy as dart

            import lqpscen.sim.dartsim as dartsim
        with phases.timing("imports/trace"):
            import lqpscen.trace.continuity as continuity
            import lqpscen.trace.disturbances as disturbances
            import lqpscen.trace.reader as reader
            import lqpscen.trace.writer as writer
        with phases.timing("imports/rest"):
            import lqpscen.control.keep  # noqa: F401
            import lqpscen.control.loop as loop_mod
            import lqpscen.control.realism  # noqa: F401
            import lqpscen.sim.model_error  # noqa: F401
            import lqpscen.solve.diagnose  # noqa: F401
            import lqpscen.trace.provenance  # noqa: F401
    from lqpscen import api
    from lqpscen.compile import program as program_mod

    w = phases.wrap
    w(api, "validate", "cli/validate")
    w(run_mod, "run_scenario", "cli/run")
    w(run_mod, "load_robot", "cli/run/compile/robot")
    w(program_mod.Program, "__init__", "cli/run/compile/program")
    w(run_mod, "compile_scenario", "cli/run/compile")
    w(dartsim.DartSimulator, "__init__", "cli/run/dart")
    w(dartsim, "_without_visuals", "cli/run/dart/urdf_text")
    w(dart.utils.DartLoader, "parseSkeletonString", "cli/run/dart/parse")
    w(dartsim, "_prune_inert_leaves", "cli/run/dart/prune")
    w(dart.simulation.World, "addSkeleton", "cli/run/dart/add_skeleton")
    w(dartsim, "_collision_detector", "cli/run/dart/detector")
    w(loop_mod.ControlLoop, "__init__", "cli/run/loop_init")
    w(loop_mod.ControlLoop, "run", "cli/run/loop")
    w(dartsim.DartSimulator, "reset", "cli/run/loop/reset")
    w(dartsim.DartSimulator, "close", "cli/run/close_sim")
    w(run_mod, "write_run_directory", "cli/run/outputs")
    w(writer.TraceWriter, "write", "cli/run/outputs/trace_parquet")
    w(run_mod, "write_replay_files", "cli/run/outputs/replay_files")
    w(reader.Trace, "load", "cli/run/outputs/trace_load")
    w(continuity, "continuity_of", "cli/run/outputs/continuity")
    w(disturbances, "disturbances_of", "cli/run/outputs/disturbances")
    w(run_mod, "write_summary", "cli/run/outputs/summary")

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        argv = run_args(args.scenario, out, args.duration)
        # the console script's own entry point where the checkout has one
        sys.argv = ["lqpscen", *argv]
        command = getattr(cli, "entry", cli.main)
        with phases.timing("cli"):
            code = command()
        if code != 0:
            raise SystemExit(f"lqpscen {' '.join(argv)} exited with {code}")
        summary = json.loads((out / "summary.json").read_text())
    total = time.perf_counter() - t_main
    table = phases.table(total)
    # the steps, apart from the loop's reset and set-up (the loop's own figure)
    table["cli/run/loop/steps"] = round(float(summary["wall_time"]), 4)
    table["cli/run/loop/other"] = round(
        table["cli/run/loop/other"] - table["cli/run/loop/steps"], 4
    )
    cpu = phases.table(time.process_time() - c_main, cpu=True)
    doc = {
        "in_main_s": round(total, 4),
        "phases": table,
        "cpu_phases": cpu,
        "sim_time": summary["sim_time"],
    }
    print(json.dumps(doc), flush=True)


# ---------------------------------------------------------------------- parent
def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", nargs="?", default="scenarios/walk.toml")
    parser.add_argument("--duration", type=float, default=None, help="simulated time (s)")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--phases", action="store_true", help="also one instrumented run each")
    parser.add_argument(
        "--checkout",
        action="append",
        type=Path,
        default=[],
        help="another checkout to alternate with (its directory; repeatable)",
    )
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args)
        return
    args.scenario = str(Path(args.scenario).resolve())  # the children run in their checkout
    checkouts: list[Path | None] = [None, *(c.resolve() for c in args.checkout)]
    label = {c: "this" if c is None else str(c) for c in checkouts}
    runs: list[dict[str, Any]] = []
    phases: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        for r in range(args.rounds):
            for c in checkouts if r % 2 == 0 else checkouts[::-1]:
                cmd = [
                    sys.executable,
                    "-m",
                    "lqpscen",
                    *run_args(args.scenario, out, args.duration),
                ]
                # in its checkout: ``-m`` puts the working directory first on sys.path
                row = timed_process(cmd, child_env(c), out, c or HERE)
                runs.append({"round": r + 1, "checkout": label[c], **row})
                print(json.dumps(runs[-1]), file=sys.stderr)
        if args.phases:
            for c in checkouts:
                cmd = [sys.executable, str(Path(__file__).resolve()), args.scenario, "--child"]
                cmd += [] if args.duration is None else ["--duration", repr(args.duration)]
                t0 = time.perf_counter()
                with subprocess.Popen(
                    cmd, env=child_env(c), cwd=c or HERE, stdout=subprocess.PIPE, text=True
                ) as proc:
                    line = ""  # the document the child prints as its main ends
                    for line in proc.stdout if proc.stdout is not None else ():
                        if line.startswith('{"in_main_s"'):
                            break
                    t_line = time.perf_counter() - t0
                    proc.wait()
                wall = time.perf_counter() - t0
                if proc.returncode != 0 or not line:
                    raise SystemExit(f"the instrumented run failed ({proc.returncode})")
                doc = json.loads(line)
                doc["phases"]["process/start"] = round(t_line - doc["in_main_s"], 4)
                doc["phases"]["process/exit"] = round(wall - t_line, 4)
                phases[label[c]] = {"wall_s": round(wall, 3), **doc}
    per: dict[str, Any] = {}
    for c in checkouts:
        mine = sorted(x["wall_s"] for x in runs if x["checkout"] == label[c])
        if mine:
            sim = next(x["sim_time_s"] for x in runs if x["checkout"] == label[c])
            per[label[c]] = {
                "wall_s_sorted": mine,
                "wall_s_min": mine[0],
                "real_time_factor_best": round(sim / mine[0], 3),
            }
    print(
        json.dumps(
            {"scenario": args.scenario, "runs": runs, "summary": per, "phases": phases}, indent=1
        )
    )


if __name__ == "__main__":
    main()
