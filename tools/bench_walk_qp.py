"""Benchmark of the controller's share of the walk's control step: assembly and solve.

A run of ``scenarios/walk.toml`` keeps every step's state and observation in its
``inputs.npz``; this tool replays the program over them and times
``Controller.solve`` alone at every step, split as the run's ``summary.json`` splits
it (``assembly``: the solve call less the solver's time; ``solve``: the solver's,
screening and PIQP; ``total`` their sum; ``cpu`` the same call's thread CPU time,
which preemption by other processes does not inflate). The states are the real walk's (seated, rising, walking), the
same for every run of the tool, so two versions of the controller compare on the same
sequence of QPs; ``--save`` writes the torques and accelerations of every step, and
``--compare`` reports their largest difference from a saved file (0 when the new code
computes the same numbers).

    uv run python tools/bench_walk_qp.py [--run DIR] [--from 0] [--to 8] [--repeat 1]
        [--save OUT.npz] [--compare OUT.npz]

``--run`` a run directory of the walk (made with ``lqpscen run scenarios/walk.toml
--no-recording --no-plots`` when omitted, into a temporary directory). ``--repeat``
replays the whole range several times in one process (medians per pass). Prints one
JSON document on stdout. Not a test: figures depend on the machine.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from lqpscen import api  # noqa: E402
from lqpscen.control.keep import INPUTS_FILE, RecordedInputs  # noqa: E402
from lqpscen.control.run import compile_scenario  # noqa: E402
from lqpscen.errors import SolverError  # noqa: E402
from lqpscen.qp.controller import Controller  # noqa: E402

SCENARIO = Path(__file__).resolve().parent.parent / "scenarios" / "walk.toml"


def stats(values: list[float]) -> dict[str, float]:
    a = np.asarray(values, dtype=float)
    return {
        "median": round(float(np.median(a)), 4),
        "p10": round(float(np.percentile(a, 10)), 4),
        "p95": round(float(np.percentile(a, 95)), 4),
    }


def replay(run_dir: Path, t0: float, t1: float) -> dict[str, object]:
    """One pass over the steps of ``run_dir`` in [t0, t1): per-step times (ms) and the
    solutions' τ and v̇ (NaN rows where the QP failed)."""
    scenario = api.validate(SCENARIO)
    inputs = RecordedInputs.load(run_dir / INPUTS_FILE)
    program = compile_scenario(scenario)
    controller = Controller(
        program.robot, program.contact_specs, program.closure_specs, settings=program.settings
    )
    n = len(inputs.time)
    assembly, solve, total, cpu, taus, vdots, steps = [], [], [], [], [], [], []
    piqp = 0
    for i in range(n):
        t = float(inputs.time[i])
        if t >= t1:
            break
        state = inputs.state(i)
        command = program.step(t, state, inputs.observation(i))
        start, start_cpu = time.perf_counter(), time.thread_time()
        try:
            sol = controller.solve(state, command.levels, command.contact_states, command.closures)
        except SolverError:
            sol = None
        elapsed = (time.perf_counter() - start) * 1e3
        elapsed_cpu = (time.thread_time() - start_cpu) * 1e3
        if t < t0:
            continue
        steps.append(i)
        if sol is None:
            taus.append(np.full(program.robot.na, np.nan))
            vdots.append(np.full(program.robot.nv, np.nan))
            continue
        total.append(elapsed)
        cpu.append(elapsed_cpu)
        solve.append(sol.solve_ms)
        assembly.append(elapsed - sol.solve_ms)
        piqp += sum(1 for r in sol.levels if r.iterations > 0)
        taus.append(np.asarray(sol.tau, dtype=float))
        vdots.append(np.asarray(sol.vdot, dtype=float))
    return {
        "assembly": assembly,
        "solve": solve,
        "total": total,
        "cpu": cpu,
        "tau": np.array(taus),
        "vdot": np.array(vdots),
        "steps": np.array(steps),
        "piqp_levels": piqp,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", type=Path, default=None, help="a run directory of walk.toml")
    ap.add_argument("--from", dest="t0", type=float, default=0.0, help="first time (s)")
    ap.add_argument("--to", dest="t1", type=float, default=np.inf, help="end time (s)")
    ap.add_argument("--repeat", type=int, default=1, help="passes in this process")
    ap.add_argument("--save", type=Path, default=None, help="write τ and v̇ per step (.npz)")
    ap.add_argument("--compare", type=Path, default=None, help="compare with a saved .npz")
    args = ap.parse_args(argv)
    run_dir = args.run
    if run_dir is None:
        run_dir = Path(tempfile.mkdtemp(prefix="bench_walk_qp_"))
        subprocess.run(
            [sys.executable, "-m", "lqpscen", "run", str(SCENARIO), "--out", str(run_dir),
             "--no-recording", "--no-plots", "-q"],
            check=True,
        )  # fmt: skip
    passes = []
    last: dict[str, object] = {}
    for _ in range(max(1, args.repeat)):
        last = replay(run_dir, args.t0, args.t1)
        passes.append(
            {
                key: stats(last[key])  # type: ignore[arg-type]
                for key in ("assembly", "solve", "total", "cpu")
            }
        )
    out: dict[str, object] = {
        "run": str(run_dir),
        "steps": int(len(last["steps"])),  # type: ignore[arg-type]
        "levels_to_piqp": last["piqp_levels"],
        "load_average": os.getloadavg(),
        "passes_ms": passes,
    }
    if args.save is not None:
        np.savez(args.save, tau=last["tau"], vdot=last["vdot"], steps=last["steps"])
    if args.compare is not None:
        with np.load(args.compare) as ref:
            tau, vdot = np.asarray(last["tau"]), np.asarray(last["vdot"])
            same = ref["steps"].shape == np.asarray(last["steps"]).shape
            out["compare"] = {
                "same_steps": bool(same),
                "max_abs_dtau": float(np.nanmax(np.abs(tau - ref["tau"]))) if same else None,
                "max_abs_dvdot": float(np.nanmax(np.abs(vdot - ref["vdot"]))) if same else None,
                "failed_here": int(np.isnan(tau[:, 0]).sum()),
                "failed_there": int(np.isnan(ref["tau"][:, 0]).sum()),
            }
    json.dump(out, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
