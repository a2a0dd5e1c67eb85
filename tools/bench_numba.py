"""Would numba pay for the controller's assembly and screening? A measured answer.

The screening (``lqpscen.solve.piqp_solver.Solver._screen``) solves, for one held
active set, the KKT system ``[P Ãᵀ; Ã 0] [x; λ] = [−c; b̃]`` by the Schur complement
(``P = LLᵀ``, ``W = L⁻¹ [Ãᵀ c]``, ``S = WₐᵀWₐ`` Jacobi-scaled, ``posv``, two
refinement steps) and checks the slacks of every other constraint: ~30 numpy and
LAPACK calls of 1–10 µs each. The weighted level's cost (``regularisation`` and
``level_qp`` in ``lqpscen.qp.assembly``: ``2ατ TᵀT + 2αv I + diag(2αf w) + 2 JᵀWJ``
and its linear term) is ~15 more. ``tools/_numba_kernels.py`` ports both to
numba kernels calling the same LAPACK routines (SciPy's ``cython_lapack``) and can
put them in place of the Python code (``apply``). Subcommands:

- ``bench``: per call, on ``tools/bench_peer.py``'s states (the weighted QP and the
  three cascade levels of each), Python against the kernels, alternating per QP in
  one process: median and 10th percentile (µs) and the largest relative difference
  of ``x`` and ``P`` (numba's ``@`` is SciPy's BLAS, numpy's its own);
- ``compile``: in fresh processes, numba's import and the kernel's first call without
  a cache, with a cold cache (compile and write), a warm one (load), and an
  unwritable cache directory (``NUMBA_CACHE_DIR`` under a file);
- ``peer``: ``tools/bench_peer.py``'s whole benchmark in this process, rounds
  alternating the Python code and the kernels (needs placo: the bench environment);
- ``split``: lqpscen's weighted step of bench_peer split into its parts, timed inline
  (µs), alone or ``--interleaved`` with placo and the cascade as bench_peer runs them
  (needs placo for ``--interleaved``); no numba;
- the tests: ``tools/_numba_pytest.py`` is a pytest plugin that applies the kernels
  (``-p _numba_pytest`` with ``tools`` on ``PYTHONPATH``), for timing a test run;
- ``walk``: ``lqpscen run`` of a scenario in fresh processes (recording off),
  alternating the Python code and the kernels (warm cache), wall and CPU time.

numba is not a dependency of lqpscen; add it for the run only::

    uv run --with numba==0.68.1 python tools/bench_numba.py bench --steps 200
    uv run --with numba==0.68.1 python tools/bench_numba.py compile --rounds 2
    UV_PROJECT_ENVIRONMENT=.venv-bench uv run --no-dev --group bench --with numba==0.68.1 \
        python tools/bench_numba.py peer --rounds 3 --steps 400
    uv run --with numba==0.68.1 python tools/bench_numba.py walk scenarios/walk.toml --rounds 3
    UV_PROJECT_ENVIRONMENT=.venv-bench uv run --no-dev --group bench \
        python tools/bench_numba.py split --steps 400 [--interleaved]

Prints one JSON document. Not a test: figures depend on the machine.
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
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent


def build_kernel(cache: bool) -> Any:
    """The numba kernel (compiled on first call); numba imported here only."""
    os.environ["LQPSCEN_BENCH_NUMBA_CACHE"] = "1" if cache else "0"
    sys.path.insert(0, str(HERE))
    import _numba_kernels

    return _numba_kernels.screen


def _qps(steps: int) -> list[Any]:
    """The weighted QP and the cascade's level QPs at each of bench_peer's states."""
    sys.path.insert(0, str(HERE))
    import bench_peer as bp

    states = bp.record_states(steps, 0.001, "dense")
    weighted = bp.Ours("weighted", 0.001, "dense")
    cascade = bp.Ours("hierarchical", 0.001, "dense")
    out = []
    for t, state in states:
        out += weighted.step(state, t).qps
        out += cascade.step(state, t).qps
    return out


def bench(steps: int) -> dict[str, Any]:
    from lqpscen.solve.piqp_solver import _EMPTY, Solver

    qps = _qps(steps)
    kernel = build_kernel(cache=False)
    solver = Solver()
    eps = solver.settings.eps_abs
    empty = _EMPTY
    args = [(q.P, q.A, q.b, q.c, q.G, q.h_l, q.h_u, q.x_l, q.x_u, *empty, eps) for q in qps]
    kernel(*args[0])
    clock = time.perf_counter_ns
    t_py, t_nb, diffs, codes = [], [], [], []
    for k, (qp, a) in enumerate(zip(qps, args, strict=True)):
        for j in range(2):
            if (k + j) % 2 == 0:
                t0 = clock()
                solver._factored = None
                x_py = solver._screen(qp, qp.G, qp.h_l, qp.h_u, empty)
                t_py.append(clock() - t0)
            else:
                t0 = clock()
                code, x_nb, _ = kernel(*a)
                t_nb.append(clock() - t0)
        codes.append(int(code))
        if x_py is not None and code == 0:
            diffs.append(float(np.max(np.abs(x_py - x_nb)) / max(1.0, np.max(np.abs(x_py)))))
        elif (x_py is None) != (code != 0):
            raise SystemExit(f"QP {k}: the kernel and the screening disagree (code {code})")
    py, nb = np.array(t_py) / 1e3, np.array(t_nb) / 1e3
    assembly = bench_assembly(steps)
    return {
        "screening": {
            "qps": len(qps),
            "accepted": int(sum(c == 0 for c in codes)),
            "python_us": {
                "median": round(float(np.median(py)), 2),
                "p10": round(float(np.percentile(py, 10)), 2),
            },
            "numba_us": {
                "median": round(float(np.median(nb)), 2),
                "p10": round(float(np.percentile(nb, 10)), 2),
            },
            "ratio_median": round(float(np.median(nb) / np.median(py)), 3),
            "x_max_rel_diff": max(diffs, default=0.0),
            "x_rel_diff_quantiles_50_90_99": [
                float(v) for v in np.quantile(diffs, [0.5, 0.9, 0.99])
            ]
            if diffs
            else [],
        },
        "assembly": assembly,
        "load_average": list(os.getloadavg()),
    }


def bench_assembly(steps: int) -> dict[str, Any]:
    """The weighted level's P and c: ``regularisation`` + ``level_qp`` against the
    kernel ``assemble``, alternating per state."""
    sys.path.insert(0, str(HERE))
    import _numba_kernels as kernels
    import bench_peer as bp

    from lqpscen.qp.assembly import level_qp, regularisation, stack_tasks

    states = bp.record_states(steps, 0.001, "dense")
    ours = bp.Ours("weighted", 0.001, "dense")
    ctrl, s = ours.ctrl, ours.ctrl.settings
    clock = time.perf_counter_ns
    t_py, t_nb, diffs = [], [], []
    for k, (t, state) in enumerate(states):
        ours.step(state, t)
        layout = ctrl.layout
        assert layout is not None
        cons = layout.fill(ctrl.terms, [None] * len(ctrl.terms), ours.robot, state)
        fd = layout.force_diagonal(tuple(1.0 for _ in layout.force_terms), s.force_regularisation)
        sc, w = ours.scene, bp.WEIGHTS
        level = [
            (sc.com.evaluate(ours.robot, t), w["com"]),
            (sc.chest.evaluate(ours.robot, t), w["chest"]),
            (sc.hand.evaluate(ours.robot, t), w["hand"]),
            (sc.posture.evaluate(ours.robot, t), w["posture"]),
        ]
        tasks = stack_tasks(level, cons.nv, cons.blocks, cons.n)
        T, t0 = cons.torque
        args = (T, t0, fd, s.torque_regularisation, s.acceleration_regularisation, *tasks, cons.nv)
        for j in range(2):
            if (k + j) % 2 == 0:
                c0 = clock()
                reg = regularisation(
                    cons, s.torque_regularisation, s.acceleration_regularisation, fd
                )
                qp = level_qp(cons, reg, tasks, cons.A, cons.b, "w", {}, mode="weighted", last=True)
                t_py.append(clock() - c0)
            else:
                c0 = clock()
                P, c, _ = kernels.assemble(*args)
                t_nb.append(clock() - c0)
        diffs.append(float(np.max(np.abs(P - qp.P)) / np.max(np.abs(qp.P))))
    py, nb = np.array(t_py[10:]) / 1e3, np.array(t_nb[10:]) / 1e3
    return {
        "python_us": {
            "median": round(float(np.median(py)), 2),
            "p10": round(float(np.percentile(py, 10)), 2),
        },
        "numba_us": {
            "median": round(float(np.median(nb)), 2),
            "p10": round(float(np.percentile(nb, 10)), 2),
        },
        "P_max_rel_diff": max(diffs),
    }


_CHILD = """
import os, sys, time, warnings
t0 = time.perf_counter()
import numba
t1 = time.perf_counter()
sys.path.insert(0, {here!r})
import numpy as np
from bench_numba import build_kernel
k = build_kernel(cache={cache})
import _numba_kernels as kernels
rng = np.random.default_rng(0)
X = rng.standard_normal((62, 62)); P = X @ X.T + np.eye(62)
A = rng.standard_normal((18, 62)); G = rng.standard_normal((64, 62))
T = rng.standard_normal((32, 62)); J = rng.standard_normal((41, 38))
e = np.zeros(0, dtype=np.intp)
t2 = time.perf_counter()
with warnings.catch_warnings(record=True) as w:
    warnings.simplefilter("always")
    k(P, A, np.zeros(18), np.ones(62), G, -np.ones(64) * 1e9, np.ones(64) * 1e9,
      -np.ones(62) * 1e9, np.ones(62) * 1e9, e, e, e, e, 1e-6)
    kernels.assemble(T, np.ones(32), np.ones(24), 1e-4, 1e-6, J, np.ones(41), np.ones(41), 38)
t3 = time.perf_counter()
print(t1 - t0, t3 - t2, len(w))
"""


def compile_times(rounds: int) -> dict[str, Any]:
    """Fresh processes: numba's import, the first call without cache, cold, warm,
    and with an unwritable cache directory."""
    out: dict[str, list[list[float]]] = {
        "no_cache": [],
        "cache_cold": [],
        "cache_warm": [],
        "cache_unwritable": [],
    }
    for _ in range(rounds):
        with tempfile.TemporaryDirectory() as tmp:
            env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "cache"))
            for label, cache in (("no_cache", False), ("cache_cold", True), ("cache_warm", True)):
                code = _CHILD.format(here=str(HERE), cache=cache)
                res = subprocess.run(
                    [sys.executable, "-c", code],
                    env=env,
                    capture_output=True,
                    text=True,
                    check=True,
                )
                out[label].append([float(v) for v in res.stdout.split()])
            # a cache directory under a file cannot be created, even by root
            blocker = Path(tmp) / "file"
            blocker.write_text("")
            env["NUMBA_CACHE_DIR"] = str(blocker / "cache")
            code = _CHILD.format(here=str(HERE), cache=True)
            res = subprocess.run(
                [sys.executable, "-c", code], env=env, capture_output=True, text=True
            )
            out["cache_unwritable"].append(
                [float(v) for v in res.stdout.split()]
                if res.returncode == 0
                else [float("nan")] * 3
            )
    summary: dict[str, Any] = {}
    for label, rows in out.items():
        arr = np.array(rows)
        summary[label] = {
            "import_s": [round(float(v), 3) for v in arr[:, 0]],
            "first_call_s": [round(float(v), 3) for v in arr[:, 1]],
            "warnings": [int(v) for v in arr[:, 2]] if arr.shape[1] > 2 else [],
        }
    summary["load_average"] = list(os.getloadavg())
    return summary


def peer(rounds: int, steps: int) -> dict[str, Any]:
    """bench_peer's JSON per round, alternating the Python code and the kernels."""
    import contextlib
    import io

    sys.path.insert(0, str(HERE))
    import _numba_kernels as kernels
    import bench_peer

    out: list[dict[str, Any]] = []
    for r in range(rounds):
        for variant in ("python", "numba") if r % 2 == 0 else ("numba", "python"):
            (kernels.apply if variant == "numba" else kernels.restore)()
            buf = io.StringIO()
            with contextlib.redirect_stdout(buf):
                bench_peer.main(
                    ["--steps", str(steps), "--contact-model", "points", "--check", "2"]
                )
            d = json.loads(buf.getvalue())
            sm = d["step_ms"]
            out.append(
                {
                    "round": r + 1,
                    "variant": variant,
                    "load_1min": round(d["machine"]["load_average"][0], 2),
                    "step_ms": sm,
                    "ratio_weighted_to_placo": d["ratio_weighted_to_placo"],
                    "ratio_weighted_to_placo_p10": round(
                        sm["weighted"]["p10"] / sm["placo"]["p10"], 3
                    ),
                    "ratio_cascade_to_weighted": d["ratio_cascade_to_weighted"],
                    "tau_max_abs_diff_to_placo_Nm": d["agreement"]["tau_max_abs_diff_Nm_max"],
                }
            )
    kernels.restore()
    return {"rounds": out}


_WALK = (
    "import sys; sys.path.insert(0, {here!r}); import _numba_kernels as k; k.apply(); "
    "from lqpscen.cli import entry; sys.argv = ['lqpscen', *{args!r}]; entry()"
)


def walk(scenario: str, rounds: int, duration: float | None) -> dict[str, Any]:
    """Fresh ``lqpscen run`` processes, alternating plain and with the kernels."""
    sys.path.insert(0, str(HERE))
    from bench_run import child_env, run_args, timed_process

    env = child_env(None)
    env["LQPSCEN_BENCH_NUMBA_CACHE"] = "1"
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        env["NUMBA_CACHE_DIR"] = str(Path(tmp) / "numba")
        out = Path(tmp) / "run"
        args = run_args(scenario, out, duration)
        commands = {
            "python": [sys.executable, "-m", "lqpscen", *args],
            "numba": [sys.executable, "-c", _WALK.format(here=str(HERE), args=args)],
        }
        timed_process(commands["numba"], env, out, HERE.parent)  # writes the cache
        for r in range(rounds):
            for variant in ("python", "numba") if r % 2 == 0 else ("numba", "python"):
                res = timed_process(commands[variant], env, out, HERE.parent)
                res.pop("stdout")
                runs.append({"round": r + 1, "variant": variant, **res})
    return {"scenario": scenario, "runs": runs}


def split(steps: int, interleaved: bool) -> dict[str, Any]:
    """Where lqpscen's weighted step of bench_peer goes: each part of
    ``Controller.solve`` timed inline over the states (µs, median and p10); with
    ``interleaved``, placo and the cascade run between two steps, as in bench_peer."""
    sys.path.insert(0, str(HERE))
    import bench_peer as bp

    from lqpscen.qp.assembly import level_qp, regularisation, report, stack_tasks

    states = bp.record_states(steps + 20, 0.001, "dense")
    ours = bp.Ours("weighted", 0.001, "dense")
    ctrl, robot, sc, w = ours.ctrl, ours.robot, ours.scene, bp.WEIGHTS
    others: list[Any] = []
    if interleaved:
        peer_ = bp.Peer(bp.Ours("weighted", 0.001, "dense"), 0.001)
        peer_.place_feet()
        others = [peer_.step, bp.Ours("hierarchical", 0.001, "dense").step]
    s = ctrl.settings
    clock = time.perf_counter_ns
    names = ("update", "tasks", "fill", "kinematic rows", "regularisation", "stack tasks",
             "level QP", "solve (screening)", "report", "solution")  # fmt: skip
    rows = []
    for k, (t, state) in enumerate(states):
        for other in others:
            other(state, t)
        m = [clock()]
        robot.update(state)
        m.append(clock())
        level = [
            (sc.com.evaluate(robot, t), w["com"]),
            (sc.chest.evaluate(robot, t), w["chest"]),
            (sc.hand.evaluate(robot, t), w["hand"]),
            (sc.posture.evaluate(robot, t), w["posture"]),
        ]
        m.append(clock())
        inputs = ctrl._no_inputs
        if ctrl.layout is None:
            ctrl.solve(state, [level])
        layout = ctrl.layout
        assert layout is not None
        cons = layout.fill(ctrl.terms, inputs, robot, state)
        m.append(clock())
        ctrl._kinematic(cons.A, cons.b, cons.nv)
        m.append(clock())
        fd = layout.force_diagonal(tuple(1.0 for _ in layout.force_terms), s.force_regularisation)
        reg = regularisation(cons, s.torque_regularisation, s.acceleration_regularisation, fd)
        m.append(clock())
        tasks = stack_tasks(level, cons.nv, cons.blocks, cons.n)
        m.append(clock())
        qp = level_qp(cons, reg, tasks, cons.A, cons.b, "weighted", {}, mode="weighted", last=True)
        m.append(clock())
        res = ctrl._solver("weighted").solve(qp)
        m.append(clock())
        reports = [report(qp, res, tasks, cons.nv)]
        m.append(clock())
        ctrl._solution(res.x, cons, layout, inputs, reports, [qp])
        m.append(clock())
        if k >= 20:
            rows.append(np.diff(m))
    a = np.array(rows) / 1e3
    total = a.sum(axis=1)
    parts = {
        name: {
            "median": round(float(np.median(col)), 1),
            "p10": round(float(np.percentile(col, 10)), 1),
        }
        for name, col in zip(names, a.T, strict=True)
    }
    return {
        "interleaved": interleaved,
        "parts_us": parts,
        "total_us": {
            "median": round(float(np.median(total)), 1),
            "p10": round(float(np.percentile(total, 10)), 1),
        },
        "load_average": list(os.getloadavg()),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    b = sub.add_parser("bench")
    b.add_argument("--steps", type=int, default=300)
    c = sub.add_parser("compile")
    c.add_argument("--rounds", type=int, default=2)
    p = sub.add_parser("peer")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--steps", type=int, default=400)
    sp = sub.add_parser("split")
    sp.add_argument("--steps", type=int, default=400)
    sp.add_argument("--interleaved", action="store_true")
    w = sub.add_parser("walk")
    w.add_argument("scenario", nargs="?", default="scenarios/walk.toml")
    w.add_argument("--rounds", type=int, default=3)
    w.add_argument("--duration", type=float, default=None)
    args = parser.parse_args(argv)
    if args.cmd == "bench":
        out = bench(args.steps)
    elif args.cmd == "compile":
        out = compile_times(args.rounds)
    elif args.cmd == "split":
        out = split(args.steps, args.interleaved)
    elif args.cmd == "peer":
        out = peer(args.rounds, args.steps)
    else:
        out = walk(args.scenario, args.rounds, args.duration)
    out["load_average_end"] = list(os.getloadavg())
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
