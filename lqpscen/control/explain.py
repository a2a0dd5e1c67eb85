"""``lqpscen explain``: why a run's QP failed, or why a task falls short of its reference.

**A failing step** (default: the run's first, ``failures/<time>/``,
:mod:`lqpscen.control.keep`): the failing level's QP, its rows named
(:mod:`lqpscen.qp.rows`), is diagnosed by the elastic problem of
:mod:`lqpscen.solve.diagnose`: the named constraint groups that must give, ranked,
in the language's names and units. A time without a kept failure is replayed
(:mod:`lqpscen.control.replay`) and diagnosed if it fails.

**A task on a feasible step** (``--task NAME``): the step is replayed; in every
level, the named inequalities and bounds at their bounds (with PIQP's multipliers),
each task's residual ``‖J v̇ + J̇ v − v̇_des‖`` and its share of the level's task cost
``Σ wᵢ δᵢ²``; and for the task's level, each active group ranked by how much the
task's cost falls when that group alone is released (the level re-solved without
it: the exact, finite-size version of the sensitivity a multiplier gives).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import piqp

from lqpscen.control.keep import FAILURES_DIR
from lqpscen.errors import LqpscenError, TraceError, unknown_name, valid_names
from lqpscen.solve import QP
from lqpscen.solve.diagnose import diagnose

if TYPE_CHECKING:
    from lqpscen.spec import models as sm

#: a row is active when within this of its bound (relative to 1 + |bound|)
ACTIVE_TOL = 1e-6


def kept_failures(run_dir: Path) -> list[tuple[float, Path]]:
    """The run's kept failing steps, (time, directory), in time order."""
    root = run_dir / FAILURES_DIR
    if not root.is_dir():
        return []
    out = []
    for d in root.iterdir():
        try:
            out.append((float(d.name), d))
        except ValueError:
            continue
    return sorted(out)


def _levels_of(directory: Path) -> list[QP]:
    files = sorted(directory.glob("level*.npz"), key=lambda p: int(p.stem[5:]))
    return [QP.load(p) for p in files]


def explain_run(
    run_dir: Path,
    at: float | None,
    task: str | None,
    scenario_of: Callable[[], sm.Scenario],
) -> dict[str, Any]:
    """The explanation as a JSON-ready dict (``kind`` "failure" or "task")."""
    if not (run_dir / "trace.parquet").exists() and not (run_dir / FAILURES_DIR).is_dir():
        raise TraceError(f"{run_dir}: not a run directory (no trace.parquet)")
    if task is None:
        kept = kept_failures(run_dir)
        if at is None:
            if not kept:
                raise TraceError(
                    f"{run_dir}: every QP of the run was solved; give --at T --task NAME "
                    "to see why a task falls short"
                )
            at, directory = kept[0]
            return _failure(at, _levels_of(directory), str(directory.relative_to(run_dir)))
        near = [(t, d) for t, d in kept if abs(t - at) < 1e-9 + 1e-6 * abs(at)]
        if near:
            return _failure(
                near[0][0], _levels_of(near[0][1]), str(near[0][1].relative_to(run_dir))
            )
    if at is None:
        raise TraceError("--task needs --at T: the time of the step to explain")
    if task is None and _solved_at(run_dir, at):
        raise TraceError(
            f"the step at t = {at:g} s was solved; give --task NAME to see why a task falls short"
        )
    from lqpscen.control.replay import replay_run
    from lqpscen.control.run import compile_scenario
    from lqpscen.qp.rows import name_rows

    program = compile_scenario(scenario_of())
    if task is not None and task not in program.tasks:
        names = list(program.tasks)
        raise TraceError(f"{unknown_name('task', task, names)}; {valid_names(task, names)}")
    rp = replay_run(program.scenario, run_dir, at, program=program)
    if rp.error is not None:
        qps = [q for q in rp.error.levels if isinstance(q, QP)]
        name_rows(rp.controller, rp.state, qps, rp.command.level_names)
        return _failure(rp.time, qps, "replayed")
    if task is None:
        raise TraceError(
            f"the step at t = {rp.time:g} s was solved; give --task NAME to see why a task "
            f"falls short (tasks: {', '.join(rp.command.tasks)})"
        )
    return _task(rp, task)


def _solved_at(run_dir: Path, at: float) -> bool:
    """Whether the trace records the step at ``at`` as solved (``solver/status`` 0)."""
    from lqpscen.trace.reader import Trace

    path = run_dir / "trace.parquet"
    if not path.exists():
        return False
    trace = Trace.load(path)
    if "solver/status" not in trace or not len(trace):
        return False
    i = int(np.argmin(np.abs(trace.time - at)))
    return bool(trace.array("solver/status")[i] == 0)


def _failure(t: float, qps: list[QP], source: str) -> dict[str, Any]:
    if not qps:
        raise TraceError(f"the failing step at t = {t:g} s kept no QP")
    qp = qps[-1]
    d = diagnose(qp)
    return {
        "kind": "failure",
        "time": t,
        "source": source,
        "level": qp.name,
        "levels_solved": [q.name for q in qps[:-1]],
        "culprits": [c.as_dict() for c in d.culprits],
    }


def _solve_with_duals(qp: QP) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The QP solved from scratch by PIQP, with its multipliers."""
    s = piqp.DenseSolver()
    G, hl, hu = qp.G, qp.h_l, qp.h_u
    keep = ~(np.isneginf(hl) & np.isposinf(hu))
    s.setup(
        P=qp.P, c=qp.c, A=qp.A, b=qp.b, G=G[keep], h_l=hl[keep], h_u=hu[keep],
        x_l=qp.x_l, x_u=qp.x_u,
    )  # fmt: skip
    status = s.solve()
    if status != piqp.PIQP_SOLVED:
        raise LqpscenError(f"QP {qp.name} not solved again ({status})")
    r = s.result
    z_u, z_l = np.zeros(qp.n_in), np.zeros(qp.n_in)
    z_u[keep], z_l[keep] = np.asarray(r.z_u), np.asarray(r.z_l)
    return np.asarray(r.x, dtype=float), {
        "z_u": z_u,
        "z_l": z_l,
        "z_bu": np.asarray(r.z_bu),
        "z_bl": np.asarray(r.z_bl),
    }


def _active_groups(qp: QP, x: np.ndarray, duals: dict[str, np.ndarray]) -> list[dict[str, Any]]:
    """The named groups with a row at its bound: name, largest multiplier."""
    gx = qp.G @ x
    out = []
    for g in qp.meta.get("rows", []):
        a, b = g["rows"]
        if g["section"] == "eq":
            continue
        if g["section"] == "in":
            lo, hi, val = qp.h_l[a:b], qp.h_u[a:b], gx[a:b]
            mult = np.maximum(duals["z_u"][a:b], duals["z_l"][a:b])
        else:
            lo, hi, val = np.array([g["lo"]]), np.array([g["hi"]]), x[a:b]
            mult = np.maximum(duals["z_bu"][a:b], duals["z_bl"][a:b])
        tol = ACTIVE_TOL * (1.0 + np.minimum(np.abs(np.nan_to_num(lo)), np.abs(np.nan_to_num(hi))))
        at_bound = (np.abs(val - hi) <= tol) | (np.abs(val - lo) <= tol)
        if at_bound.any():
            out.append({"group": g, "name": g["name"], "multiplier": float(mult.max(initial=0.0))})
    return out


def _released(qp: QP, g: dict[str, Any]) -> QP:
    """``qp`` without the group ``g``'s rows (bounds set to infinity)."""
    a, b = g["rows"]
    h_l, h_u, x_l, x_u = qp.h_l.copy(), qp.h_u.copy(), qp.x_l.copy(), qp.x_u.copy()
    if g["section"] == "in":
        h_l[a:b], h_u[a:b] = -np.inf, np.inf
    else:
        x_l[a:b], x_u[a:b] = -np.inf, np.inf
    return QP(qp.P, qp.c, qp.A, qp.b, qp.G, h_l, h_u, x_l, x_u, qp.blocks, qp.meta)


def _task(rp: Any, task: str) -> dict[str, Any]:
    command = rp.command
    if task not in command.tasks:
        names = list(command.tasks)
        raise TraceError(f"{unknown_name('task', task, names)}; {valid_names(task, names)}")
    status = command.tasks[task]
    if status.term is None or status.weight <= 0:
        raise TraceError(f"task '{task}' is not active at t = {rp.time:g} s")
    from lqpscen.qp.rows import name_rows

    qps = list(rp.solution.qps)
    name_rows(rp.controller, rp.state, qps, command.level_names)
    nv = rp.controller.robot.nv
    levels = []
    task_level = None
    for k, (qp, names) in enumerate(zip(qps, command.level_names, strict=False)):
        x, duals = _solve_with_duals(qp)
        vdot = rp.solution.x[:nv] if k == len(qps) - 1 else x[:nv]
        costs = {}
        for n in names:
            st = command.tasks[n]
            term = st.term
            delta = term.J @ vdot + term.drift - term.vdot_des
            costs[n] = (float(np.linalg.norm(delta)), float(np.sum(st.weight * delta * delta)))
        total = sum(c for _, c in costs.values()) or 1.0
        active = _active_groups(qp, x, duals)
        levels.append(
            {
                "level": qp.name,
                "active": [{"name": a["name"], "multiplier": a["multiplier"]} for a in active],
                "tasks": {
                    n: {"residual": r, "cost": c, "share": c / total} for n, (r, c) in costs.items()
                },
            }
        )
        if task in names:
            task_level = (k, qp, active, costs)
    out: dict[str, Any] = {"kind": "task", "time": rp.time, "task": task, "levels": levels}
    if task_level is not None:
        k, qp, active, costs = task_level
        st = command.tasks[task]
        term = st.term

        def task_cost(z: np.ndarray) -> float:
            d = term.J @ z[:nv] + term.drift - term.vdot_des
            return float(np.sum(st.weight * d * d))

        base = costs[task][1]
        holds = []
        for a in active:
            try:
                z, _ = _solve_with_duals(_released(qp, a["group"]))
            except LqpscenError:
                continue
            holds.append(
                {"name": a["name"], "multiplier": a["multiplier"], "cost_drop": base - task_cost(z)}
            )
        # equal drops (releasing any one lets the task reach its reference): the larger
        # multiplier, the dearer constraint, first
        holds.sort(key=lambda h: (-float(f"{h['cost_drop']:.6g}"), -h["multiplier"]))
        others = {n: c for n, c in levels[k]["tasks"].items() if n != task}
        out["focus"] = {
            "level": qp.name,
            "residual": costs[task][0],
            "share": levels[k]["tasks"][task]["share"],
            "error": float(np.linalg.norm(term.error)),
            "unit": _error_unit(rp.program, task),
            "held_back_by": holds,
            "competing": dict(sorted(others.items(), key=lambda kv: -kv[1]["share"])),
        }
    return out


def _error_unit(program: Any, task: str) -> str:
    """The unit of ``task``'s error from its kind (:attr:`TaskKind.unit`), else ""."""
    from lqpscen.spec.kinds import task_kind

    spec = program.scenario.tasks.get(task)
    if spec is None:
        return ""
    unit = task_kind(spec.kind).unit
    return unit(spec) if unit is not None else ""


def _with_unit(value: float, unit: str) -> str:
    """``value`` in ``unit``, lengths below 1 m in mm or cm (as the README's examples)."""
    if unit == "m" and abs(value) < 0.01:
        return f"{value * 1e3:.3g} mm"
    if unit == "m" and abs(value) < 1.0:
        return f"{value * 1e2:.3g} cm"
    return f"{value:.3g} {unit}"


def render(result: dict[str, Any]) -> str:
    """The explanation as text for a terminal."""
    lines = []
    if result["kind"] == "failure":
        lines.append(
            f"t = {result['time']:g} s: {result['level']} has no solution ({result['source']})"
        )
        if not result["culprits"]:
            lines.append("  no named constraint had to give (numerical failure?)")
        lines.append("the constraints that must give, most first:")
        for i, c in enumerate(result["culprits"], 1):
            lines.append(f"  {i}. {c['message']}")
        return "\n".join(lines)
    lines.append(f"t = {result['time']:g} s, task {result['task']}:")
    for lv in result["levels"]:
        lines.append(f"  {lv['level']}:")
        act = ", ".join(f"{a['name']} ({a['multiplier']:.3g})" for a in lv["active"]) or "none"
        lines.append(f"    active: {act}")
        for n, t in lv["tasks"].items():
            lines.append(
                f"    {n}: residual {t['residual']:.3g}, {100 * t['share']:.0f} % of the cost"
            )
    f = result.get("focus")
    if f is not None:
        unit = f.get("unit") or ""
        error = (
            _with_unit(f["error"], unit) + " from its reference" if unit else f"{f['error']:.3g}"
        )
        lines.append(
            f"{result['task']}: error {error}, residual {f['residual']:.3g} "
            f"({100 * f['share']:.0f} % of {f['level']}'s cost)"
        )
        for h in f["held_back_by"][:5]:
            lines.append(
                f"  held back by {h['name']} (multiplier {h['multiplier']:.3g}): released, "
                f"the task's cost falls by {h['cost_drop']:.3g}"
            )
        for n, t in list(f["competing"].items())[:3]:
            lines.append(f"  {n} pulls with {100 * t['share']:.0f} % of the cost")
    return "\n".join(lines)


def to_json(result: dict[str, Any]) -> str:
    return json.dumps(result, indent=2, default=float)


__all__ = ["explain_run", "kept_failures", "render", "to_json"]
