"""Torque continuity of runs (paper §4.3, §5.2): one line per run, from its trace.

    uv run python tools/continuity.py RUN_OR_TRACE... [--json] [--detail [N]]

For each run directory (or trace file) the figures of :mod:`lqpscen.trace.continuity`,
the same as ``summary.json``'s ``continuity``: the largest torque step per control step
elsewhere (N·m, with its time and joint) and how many steps exceed
``TORQUE_STEP_GOAL``, the largest at events (± 2 control steps of a grasp, a release
or a contact switch, or while a push acts), the largest velocity reversal elsewhere
(rad/s) and how many exceed ``VELOCITY_REVERSAL_GOAL``, the largest at events, and
whether the run meets the goals (``n/a`` when its sensing is noisy: ``goal_applies``).
``--json`` prints them as one JSON document, keyed by the path.

``--detail N`` then lists, for each run, the N largest rows beyond a goal elsewhere
(torque steps, then reversals) with what the trace says around them: the joints beyond
the goal, the solver's status and iterations on the rows k−1, k, k+1, the distance to
the nearest instant, the simulator's normal force on each contact on those rows (a
one-row dip is the simulator's contact chattering), each listed joint's margin to its
position limits (the scenario's limits, from the trace's ``scenario_text``; ``AT LIMIT``
under ``LIMIT_MARGIN``) and every joint at a position limit on row k.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lqpscen.errors import LqpscenError
from lqpscen.trace.columns import SOLVER_STATUS, names_with
from lqpscen.trace.continuity import (
    TORQUE_STEP_GOAL,
    VELOCITY_REVERSAL_GOAL,
    Continuity,
    at_event_rows,
    continuity_of,
    torque_steps,
    velocity_reversals,
)
from lqpscen.trace.reader import Trace

FloatArray = NDArray[np.float64]

#: A joint closer than this to a position limit is reported at its limit (rad).
LIMIT_MARGIN = 0.01


def _peak(value: float | None, t: float | None, joint: str | None) -> str:
    if value is None:
        return "-"
    return f"{value:.3g} @ {t:.3f} s {joint}"


def table(runs: list[tuple[str, Continuity]]) -> str:
    """One line per run."""
    head = [
        "run",
        "rows",
        "step elsewhere (N·m)",
        f">{TORQUE_STEP_GOAL:g}",
        "step at events (N·m)",
        "reversal elsewhere (rad/s)",
        f">{VELOCITY_REVERSAL_GOAL:g}",
        "reversal at events (rad/s)",
        "instants",
        "goal",
    ]
    rows = [head]
    for name, c in runs:
        ts, vr = c.torque_step, c.velocity_reversal
        rows.append(
            [
                name,
                str(c.rows),
                _peak(ts.elsewhere.value, ts.elsewhere.time, ts.elsewhere.joint),
                str(ts.elsewhere.over_goal),
                _peak(ts.at_events.value, ts.at_events.time, ts.at_events.joint),
                _peak(vr.elsewhere.value, vr.elsewhere.time, vr.elsewhere.joint),
                str(vr.elsewhere.over_goal),
                _peak(vr.at_events.value, vr.at_events.time, vr.at_events.joint),
                str(len(c.instants)),
                ("yes" if c.meets_goal else "NO")
                + ("" if c.goal_applies else " (noisy sensing: n/a)"),
            ]
        )
    widths = [max(len(r[i]) for r in rows) for i in range(len(head))]
    return "\n".join(
        "  ".join(cell.ljust(w) for cell, w in zip(r, widths, strict=True)).rstrip() for r in rows
    )


def _limits(trace: Trace) -> dict[str, tuple[float, float]]:
    """Joint → (q_min, q_max) of the trace's scenario (empty when it cannot be loaded)."""
    text = trace.metadata.get("scenario_text")
    if not text:
        return {}
    from lqpscen import spec
    from lqpscen.compile.setup import load_robot

    path = trace.metadata.get("scenario_path", "<trace>")
    try:
        scenario = spec.loads(text, path, "yaml" if path.endswith((".yaml", ".yml")) else "toml")
        robot = load_robot(scenario, Path(path).parent if path != "<trace>" else None)
    except (LqpscenError, OSError):
        return {}
    lim = robot.limits
    return {j: (float(lim.q_min[i]), float(lim.q_max[i])) for i, j in enumerate(robot.joint_names)}


def _margin(q: float, lo: float, hi: float) -> str:
    low, high = q - lo, hi - q
    side, m = ("min", low) if low < high else ("max", high)
    flag = " AT LIMIT" if m < LIMIT_MARGIN else ""
    return f"q={q:+.3f}, {m:.3f} from {side}{flag}"


def detail(trace: Trace, c: Continuity, n: int) -> list[str]:
    """The ``n`` largest rows beyond each goal elsewhere, with their context."""
    out: list[str] = []
    rows = len(trace)
    at_event = at_event_rows(trace, c.instants, c.window_steps)
    instant_rows = np.array([i.row for i in c.instants], dtype=np.int64)
    status = trace.array("solver/status") if "solver/status" in trace else np.full(rows, np.nan)
    iters = (
        trace.array("solver/iterations") if "solver/iterations" in trace else np.full(rows, np.nan)
    )
    limits = _limits(trace)
    joints = [col[len("tau/") :] for col in trace.columns if col.startswith("tau/")]
    if not joints or rows < 3:
        return out
    tau = np.stack([trace.array(f"tau/{j}") for j in joints], axis=1)
    v = np.stack([trace.array(f"v/{j}") for j in joints], axis=1)
    q = np.stack([trace.array(f"q/{j}") for j in joints], axis=1) if limits else None
    contacts = names_with(trace.columns, "contact", "fz")
    figures = (
        ("torque step", "N·m", torque_steps(tau), 1, TORQUE_STEP_GOAL),
        ("reversal", "rad/s", velocity_reversals(v), 1, VELOCITY_REVERSAL_GOAL),
    )
    for label, unit, values, first_row, goal in figures:
        filled = np.where(np.isnan(values), -np.inf, values)
        per_row = filled.max(axis=1)
        krow = np.arange(first_row, first_row + len(values))
        beyond = np.flatnonzero((per_row > goal) & ~at_event[krow])
        if not len(beyond):
            continue
        order = beyond[np.argsort(-per_row[beyond], kind="stable")][:n]
        out.append(f"  {label}s beyond {goal:g} {unit} elsewhere: {len(beyond)} rows")
        for i in order:
            k = int(krow[i])
            over = [(joints[j], float(filled[i, j])) for j in np.flatnonzero(filled[i] > goal)]
            over.sort(key=lambda x: -x[1])
            span = range(max(k - 1, 0), min(k + 2, rows))
            solver = ", ".join(
                f"{SOLVER_STATUS.get(int(status[r]), str(status[r])) if np.isfinite(status[r]) else 'nan'}"
                f"/{iters[r]:.0f}it"
                for r in span
            )
            near = (
                f"{int(np.min(np.abs(instant_rows - k)))} rows from an instant"
                if len(instant_rows)
                else "no instant"
            )
            out.append(f"    t={trace.time[k]:.4f} s  solver k-1..k+1: {solver}; {near}")
            fz = [
                f"{name} " + "/".join(f"{trace.array(f'contact/{name}/fz')[r]:.0f}" for r in span)
                for name in contacts
            ]
            if fz:
                out.append(f"      measured fz k-1..k+1 (N): {'; '.join(fz)}")
            if q is not None:
                at = [
                    f"{j} (q={q[k, i]:+.4f}, v={v[k, i]:+.3f} rad/s)"
                    for i, j in enumerate(joints)
                    if j in limits
                    and min(q[k, i] - limits[j][0], limits[j][1] - q[k, i]) < LIMIT_MARGIN
                ]
                out.append(f"      at a position limit: {', '.join(at) if at else 'none'}")
            for joint, value in over[:4]:
                lim = ""
                if q is not None and joint in limits:
                    lo, hi = limits[joint]
                    lim = "  " + _margin(float(q[k, joints.index(joint)]), lo, hi)
                out.append(f"      {joint:<18} {value:.3g} {unit}{lim}")
            if len(over) > 4:
                out.append(f"      … and {len(over) - 4} more joints")
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run directories or trace files")
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    parser.add_argument(
        "--detail",
        type=int,
        nargs="?",
        const=5,
        default=0,
        help="list the N largest rows beyond a goal elsewhere, with their context",
    )
    args = parser.parse_args(argv)
    results: list[tuple[str, Continuity]] = []
    traces: list[Trace] = []
    cost: dict[str, float] = {}
    for path in args.runs:
        try:
            trace = Trace.load(path)
        except LqpscenError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        t0 = time.perf_counter()
        c = continuity_of(trace)
        cost[str(path)] = (time.perf_counter() - t0) * 1e3
        results.append((str(path), c))
        traces.append(trace)
    if args.json:
        doc: dict[str, Any] = {name: {**c.to_dict(), "cost_ms": cost[name]} for name, c in results}
        print(json.dumps(doc, indent=2))
        return 0
    print(table(results))
    for (name, c), trace in zip(results, traces, strict=True):
        lines = detail(trace, c, args.detail) if args.detail else []
        if lines:
            print(f"\n{name}:")
            print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
