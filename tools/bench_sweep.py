"""Benchmark of ``lqpscen sweep``'s local backend (and, with ``--ray``, its Ray backend).

The same 8 variants (the reach scenario's joint-limit horizon from 0.01 to 0.5 s, cut to
``--duration`` simulated seconds) are swept:

- **serial**: ``jobs = 1``, the variants one after the other in this process;
- **pool**: ``jobs = --jobs`` (default 2) processes of the local backend, started for the
  sweep (their start-up included);
- **ray** (``--ray``): the Ray backend on a local Ray instance started for the sweep
  (``ray.init`` and its shutdown included; its start-up is also timed alone).

Reported: each sweep's wall time, ``pool / serial`` (the goal is ≤ 0.6 on 2 cores), the
per-variant overhead beyond the run itself (``variant_time − run_time`` of each row:
loading the variant's scenario, measuring its row, writing it; and, for the pool, the
sweep's wall time beyond the sum of the runs divided by the jobs), and the peak resident
memory of a worker (the rows' ``worker_rss_mib``; serial: this process), MiB.

    uv run python tools/bench_sweep.py [--duration 1.0] [--jobs 2] [--ray]

``cores_worth_for_two_processes_*`` says how much parallelism the machine gave at the
start and the end (2: two free cores; 1: one core's worth): on a shared machine the pool
cannot beat that. Prints one JSON document on stdout. Not a test: figures depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

# one BLAS / OpenMP thread, before numpy is imported (by lqpscen, in main)
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

ROOT = Path(__file__).resolve().parents[1]
VALUES = [0.01, 0.02, 0.04, 0.07, 0.12, 0.2, 0.32, 0.5]


def _sweep(out: Path, duration: float, jobs: int, backend: str = "local") -> dict[str, Any]:
    from lqpscen import api

    t0 = time.perf_counter()
    result = api.sweep(
        ROOT / "scenarios" / "reach.toml",
        {"controller.joint_limits.horizon": VALUES},
        out,
        duration=duration,
        jobs=jobs,
        backend=backend,
    )
    wall = time.perf_counter() - t0
    rows = result.rows
    runs = [r["run_time"] for r in rows]
    overhead = [r["variant_time"] - r["run_time"] for r in rows]
    return {
        "wall_s": wall,
        "status": sorted({r["status"] for r in rows}),
        "sum_run_s": sum(runs),
        # CPU seconds of the variants in their workers: what a loaded machine does not stretch
        "sum_cpu_s": sum(r["cpu_time"] for r in rows),
        "run_s_median": statistics.median(runs),
        "in_worker_overhead_s_median": statistics.median(overhead),
        "in_worker_overhead_s_max": max(overhead),
        # the first variant of each worker also imports the libraries: left out
        "in_worker_overhead_s_after_first": statistics.median(overhead[jobs:] or overhead),
        # the sweep's time beyond its runs, shared among the jobs, per variant
        "sweep_overhead_s_per_variant": (wall - sum(runs) / jobs) / len(rows),
        "worker_rss_mib_max": max(r["worker_rss_mib"] for r in rows),
    }


_LOOP = "x = 0\nfor i in range(20_000_000):\n    x += i\n"


def _parallelism() -> float:
    """How many cores' worth this machine gives two processes now: ``2 t₁ / t₂`` with
    ``t₁`` the wall time of a pure-Python loop alone and ``t₂`` that of two at once
    (2: two free cores; 1: one core's worth, whatever the processes)."""
    import subprocess
    import sys

    def spawn() -> subprocess.Popen[bytes]:
        return subprocess.Popen([sys.executable, "-c", _LOOP])

    t0 = time.perf_counter()
    spawn().wait()
    t1 = time.perf_counter() - t0
    t0 = time.perf_counter()
    pair = [spawn(), spawn()]
    for p in pair:
        p.wait()
    t2 = time.perf_counter() - t0
    return 2 * t1 / t2


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=1.0, help="simulated s per variant")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--ray", action="store_true", help="also the Ray backend")
    ap.add_argument("--no-serial", action="store_true", help="the pool (and Ray) only")
    args = ap.parse_args()

    report: dict[str, Any] = {
        "variants": len(VALUES),
        "duration_s": args.duration,
        "cores": len(os.sched_getaffinity(0)),
        "load_average_at_start": os.getloadavg(),
        "cores_worth_for_two_processes_at_start": _parallelism(),
    }
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        if not args.no_serial:
            report["serial"] = _sweep(Path(tmp) / "serial", args.duration, 1)
        report["pool"] = _sweep(Path(tmp) / "pool", args.duration, args.jobs)
        if "serial" in report:
            report["pool_over_serial"] = report["pool"]["wall_s"] / report["serial"]["wall_s"]
        if args.ray:
            import ray

            t0 = time.perf_counter()
            ray.init(num_cpus=args.jobs, include_dashboard=False, log_to_driver=False)
            t1 = time.perf_counter()
            ray.shutdown()
            report["ray_init_s"] = t1 - t0
            report["ray_shutdown_s"] = time.perf_counter() - t1
            report["ray"] = _sweep(Path(tmp) / "ray", args.duration, args.jobs, "ray")
            if "serial" in report:
                report["ray_over_serial"] = report["ray"]["wall_s"] / report["serial"]["wall_s"]
    report["load_average_at_end"] = os.getloadavg()
    report["cores_worth_for_two_processes_at_end"] = _parallelism()
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
