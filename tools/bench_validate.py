"""``lqpscen validate`` of one scenario, the whole process: its wall time and where it goes.

Three measurements, printed in one JSON document on stdout:

- ``process``: the installed command (``<venv>/bin/lqpscen validate SCENARIO``, the
  script next to this interpreter) in a fresh process, ``--runs`` times, timed from
  outside (wall; the child's CPU time): median, 10th percentile, min. ``--checkout DIR``
  (repeatable) runs another checkout's ``lqpscen`` (put first on ``PYTHONPATH``) in the
  same rounds, the order rotating every round: before / after comparisons on a loaded
  machine.
- ``phases``: ``--phase-runs`` more processes per checkout, each doing validate's
  stages in the order the command does them, timed in the process (wall and CPU, ms):
  importing the CLI, registering the commands, typer's parameter coercion (its pydantic
  adapters), importing the API, completing the language (robot profiles, kinds, the
  scenario model), loading the file, the semantic check. ``heavy`` lists which of
  numpy, Pinocchio, SciPy, DART were imported by the end.
- ``imports``: one ``python -X importtime`` run of the command per checkout, the self
  time (ms) summed by top-level package (``lqpscen``'s by sub-package) and the largest
  cumulative imports. CPython logs only ``import`` statements there, not
  ``importlib.import_module``: the kind modules the registry loads by name are missing
  (their time is in the ``phases``' language stage).

    uv run python tools/bench_validate.py [scenarios/walk.toml] [--runs 10] [--phase-runs 3]
        [--checkout /tmp/before]

The names cache (``docs/performance.md``) and the bytecode caches are used as a user's
install has them: ``PYTHONDONTWRITEBYTECODE`` is removed from the children's
environment and one warm-up run per checkout writes both. Not a test: figures depend on
the machine and its load, printed with each measurement.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

# the child processes' environment, as the whole-run benchmark sets it (this directory)
from bench_run import child_env

HERE = Path(__file__).resolve().parent.parent
#: The modules whose presence after a validation the report lists.
HEAVY = ("numpy", "pinocchio", "scipy", "dartpy")


def command() -> list[str]:
    """The installed ``lqpscen`` script of this interpreter's environment."""
    script = Path(sys.executable).parent / "lqpscen"
    if not script.is_file():
        raise SystemExit(f"{script} not found: run from the project's environment (uv run)")
    return [str(script)]


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * (len(ordered) - 1) + 0.5))]


def timed(cmd: list[str], env: dict[str, str]) -> tuple[float, float]:
    """Wall and CPU seconds of ``cmd`` (which must succeed)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, cwd=HERE, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def figures(values: list[float]) -> dict[str, float]:
    return {
        "median": round(statistics.median(values), 4),
        "p10": round(percentile(values, 0.1), 4),
        "min": round(min(values), 4),
    }


# ---------------------------------------------------------------------- phases (child)
def child_phases(scenario: str) -> None:
    """validate's stages in the command's order, each timed (wall and CPU, ms)."""
    stages: dict[str, dict[str, float]] = {}
    t0, c0 = time.perf_counter(), time.process_time()

    def mark(name: str) -> None:
        nonlocal t0, c0
        t, c = time.perf_counter(), time.process_time()
        stages[name] = {"wall_ms": round(1e3 * (t - t0), 2), "cpu_ms": round(1e3 * (c - c0), 2)}
        t0, c0 = t, c

    import lqpscen.cli as cli

    if hasattr(cli, "YOUNG_GENERATION_THRESHOLD"):  # what cli.entry sets for the command
        import gc

        gc.set_threshold(cli.YOUNG_GENERATION_THRESHOLD, *gc.get_threshold()[1:])
    mark("import lqpscen.cli")
    try:
        cli._register_commands(["validate"])
    except TypeError:  # a checkout whose CLI registers every command, always
        cli._register_commands()  # type: ignore[call-arg]
    mark("register commands")
    import typer._adapters  # noqa: F401  # what typer's parameter coercion imports

    mark("typer parameter coercion")
    from lqpscen import api

    mark("import lqpscen.api")
    from lqpscen.spec.kinds import ensure_language

    ensure_language()
    mark("language (profiles, kinds, Scenario)")
    from lqpscen.spec import load

    scenario_model = load(scenario)
    mark("load")
    api.check(scenario_model)
    mark("check")
    total = {k: round(sum(s[k] for s in stages.values()), 2) for k in ("wall_ms", "cpu_ms")}
    heavy = [m for m in HEAVY if m in sys.modules]
    print(json.dumps({"stages": stages, "total": total, "heavy": heavy}))


def phases(checkout: Path | None, scenario: str, runs: int) -> dict[str, Any]:
    """Median over ``runs`` processes of each stage's wall and CPU time."""
    cmd = [sys.executable, __file__, scenario, "--child-phases"]
    docs = []
    for _ in range(runs):
        proc = subprocess.run(
            cmd, env=child_env(checkout), cwd=HERE, capture_output=True, text=True, check=False
        )
        if proc.returncode != 0:
            raise SystemExit(f"phases of {checkout or 'this checkout'} failed:\n{proc.stderr}")
        docs.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    out: dict[str, Any] = {}
    for name in docs[0]["stages"]:
        out[name] = {
            k: round(statistics.median(d["stages"][name][k] for d in docs), 2)
            for k in ("wall_ms", "cpu_ms")
        }
    out["total"] = {
        k: round(statistics.median(d["total"][k] for d in docs), 2) for k in ("wall_ms", "cpu_ms")
    }
    out["heavy"] = docs[-1]["heavy"]
    return out


# ---------------------------------------------------------------------- imports
def import_split(checkout: Path | None, scenario: str, top: int) -> dict[str, Any]:
    """Self time (ms) by package and the largest cumulative imports, from -X importtime."""
    cmd = [sys.executable, "-X", "importtime", *command(), "validate", scenario]
    proc = subprocess.run(
        cmd, env=child_env(checkout), cwd=HERE, capture_output=True, text=True, check=True
    )
    by_package: dict[str, float] = {}
    cumulative: list[tuple[float, str]] = []
    for line in proc.stderr.splitlines():
        if not line.startswith("import time:") or "self [us]" in line:
            continue
        self_us, cum_us, name = (part.strip() for part in line[len("import time:") :].split("|"))
        parts = name.split(".")
        package = ".".join(parts[:2]) if parts[0] == "lqpscen" and len(parts) > 1 else parts[0]
        by_package[package] = by_package.get(package, 0.0) + int(self_us) / 1e3
        cumulative.append((int(cum_us) / 1e3, name))
    ordered = sorted(by_package.items(), key=lambda kv: -kv[1])
    return {
        "self_ms_by_package": {k: round(v, 1) for k, v in ordered[:top]},
        "self_ms_total": round(sum(by_package.values()), 1),
        "largest_cumulative_ms": {n: round(c, 1) for c, n in sorted(cumulative)[::-1][:top]},
    }


# ---------------------------------------------------------------------- main
def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="scenarios/walk.toml")
    parser.add_argument("--runs", type=int, default=10, help="timed processes per checkout")
    parser.add_argument("--phase-runs", type=int, default=3, help="phase processes per checkout")
    parser.add_argument("--top", type=int, default=12, help="packages and imports listed")
    parser.add_argument(
        "--checkout",
        type=Path,
        action="append",
        default=[],
        help="another checkout to time in the same rounds (its root, holding lqpscen/)",
    )
    parser.add_argument("--child-phases", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child_phases:
        child_phases(args.scenario)
        return

    labels: list[tuple[str, Path | None]] = [("this", None)] + [
        (str(c), c.resolve()) for c in args.checkout
    ]
    cmd = [*command(), "validate", args.scenario]
    for _, checkout in labels:  # warm-up: bytecode and the names cache
        timed(cmd, child_env(checkout))
    load_start = os.getloadavg()
    walls: dict[str, list[float]] = {label: [] for label, _ in labels}
    cpus: dict[str, list[float]] = {label: [] for label, _ in labels}
    for i in range(args.runs):
        order = labels[i % len(labels) :] + labels[: i % len(labels)]
        for label, checkout in order:
            wall, cpu = timed(cmd, child_env(checkout))
            walls[label].append(wall)
            cpus[label].append(cpu)
    load_end = os.getloadavg()
    report: dict[str, Any] = {
        "command": " ".join(["lqpscen", "validate", args.scenario]),
        "runs": args.runs,
        "load_1min": {"start": round(load_start[0], 2), "end": round(load_end[0], 2)},
        "process": {
            label: {
                "wall_s": figures(walls[label]),
                "cpu_s": figures(cpus[label]),
                "wall_s_all": [round(w, 3) for w in walls[label]],
            }
            for label, _ in labels
        },
    }
    if len(labels) > 1:
        base = labels[0][0]
        report["ratio_this_over"] = {
            label: {
                "wall_median": round(
                    statistics.median(walls[base]) / statistics.median(walls[label]), 3
                ),
                "cpu_median": round(
                    statistics.median(cpus[base]) / statistics.median(cpus[label]), 3
                ),
            }
            for label, _ in labels[1:]
        }
    report["phases"] = {
        label: phases(checkout, args.scenario, args.phase_runs) for label, checkout in labels
    }
    report["imports"] = {
        label: import_split(checkout, args.scenario, args.top) for label, checkout in labels
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
