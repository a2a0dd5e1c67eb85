"""Benchmark of ``lqpscen explain`` and of what a run pays to make it possible.

* ``inputs_add_us``: the per-step cost of keeping the program's inputs for replay
  (:class:`lqpscen.control.keep.StepInputs.add`, iCub's state and two contacts), the
  only work a step that solves does for replay and explain (failing steps are kept
  only when a QP fails);
* ``explain_cli``: ``lqpscen explain RUN`` as a fresh process, start-up included:
  wall and CPU (user + system) seconds, the median of ``--repeat`` runs;
* ``diagnose_ms``: the elastic solve alone, on the run's first kept QP.

    uv run python tools/bench_explain.py RUN [--repeat 5]

RUN is a run directory with a failing step, e.g. from
``lqpscen run scenarios/failing/weak_knees.toml --out RUN``. Prints one JSON document.
Not a test: figures depend on the machine (and on its load: CPU time is the figure
that does not count waiting for a shared core).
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

import numpy as np


def _child_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()

    from lqpscen.control.explain import kept_failures
    from lqpscen.control.keep import StepInputs
    from lqpscen.model import State
    from lqpscen.solve import QP
    from lqpscen.solve.diagnose import diagnose
    from lqpscen.tasks import Observation

    rec = StepInputs((), ("left_foot", "right_foot"))
    state = State(np.zeros(39), np.zeros(38))
    obs = Observation(objects={}, contact_fz={"left_foot": 160.0, "right_foot": 160.0})
    n = 20000
    t0 = time.perf_counter()
    for i in range(n):
        rec.add(i * 0.002, state, obs)
    add_us = (time.perf_counter() - t0) / n * 1e6

    kept = kept_failures(args.run)
    if not kept:
        sys.exit(f"{args.run}: no failing step kept")
    qp = QP.load(kept[0][1] / "level0.npz")
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        diagnose(qp)
        times.append((time.perf_counter() - t0) * 1e3)

    env = dict(os.environ, OMP_NUM_THREADS="1")
    walls, cpus = [], []
    for _ in range(args.repeat):
        c0, w0 = _child_cpu(), time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "lqpscen", "explain", str(args.run)],
            check=True,
            capture_output=True,
            env=env,
        )
        walls.append(time.perf_counter() - w0)
        cpus.append(_child_cpu() - c0)
    print(
        json.dumps(
            {
                "inputs_add_us": add_us,
                "diagnose_ms": statistics.median(times),
                "explain_cli": {
                    "wall_s": statistics.median(walls),
                    "cpu_s": statistics.median(cpus),
                    "repeat": args.repeat,
                },
                "load_average": os.getloadavg(),
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
