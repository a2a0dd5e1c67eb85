"""A walk's torque steps by phase of its gait, with the lower bound each phase imposes.

    uv run python tools/walk_phases.py RUN_OR_TRACE... [--goal 1.0]

Each row ``k`` (the torque step ``|τ(t_k) − τ(t_{k−1})|`` of
:func:`lqpscen.trace.continuity.torque_steps`) is put in one phase of the gait, read
from the trace's contact columns (``contact/<name>/active``) and the walk's
``swing.contact_ramp`` ``T_r`` (from the trace's scenario):

- ``start`` / ``stop``: before the first lift-off / after the last touch-down;
- ``lift-off``: the ``± window`` rows of a contact switch (the rows the continuity
  figures count *at events*, docs/simulation.md);
- ``single support``: one contact on;
- ``after touch-down``: double support, within ``T_r`` of the landing foot's contact on
  (its force weight ramps down from ``W_max``, :mod:`lqpscen.walk.behaviour`);
- ``before lift-off``: double support, within ``T_r`` of the trailing foot's contact off
  (its weight ramps up to ``W_max``);
- ``DS middle``: the rest of a double support.

For each phase: its rows, the largest step and how many rows exceed ``--goal`` (N·m),
counting only rows not at events (as the continuity figures do), and its *lower
bound*. A torque that must change by ``Δτ_j`` between the two ends of an interval of
``n`` control steps changes by at least ``|Δτ_j| / n`` on one of them, whatever the
controller does, so ``max_j |Δτ_j| / n`` over one interval (the phase's whole double
support for the three double-support phases: the load transfer from the trailing to the
landing foot, the end states read from the trace) bounds its largest step from below;
the table gives the largest such bound over the run's intervals, and, per double
support, the bound next to the step actually taken (their ratio: how far the load
transfer is from an even one).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from lqpscen.errors import LqpscenError
from lqpscen.trace.continuity import TORQUE_STEP_GOAL, at_event_rows, instants, torque_steps
from lqpscen.trace.reader import Trace

FloatArray = NDArray[np.float64]

PHASES = (
    "start",
    "lift-off",
    "single support",
    "after touch-down",
    "DS middle",
    "before lift-off",
    "stop",
)

#: ``swing.contact_ramp`` when the trace's scenario cannot be read (s, the default).
DEFAULT_RAMP = 0.1


@dataclass(frozen=True)
class DoubleSupport:
    """One double support between a touch-down (row ``begin``) and a lift-off (``end``)."""

    begin: int
    end: int
    landing: str
    trailing: str


def contact_ramp(trace: Trace) -> float:
    """The walk's ``swing.contact_ramp`` (s) from the trace's scenario."""
    text = trace.metadata.get("scenario_text")
    if not text:
        return DEFAULT_RAMP
    from lqpscen import spec

    path = trace.metadata.get("scenario_path", "<trace>")
    try:
        scenario = spec.loads(text, path, "yaml" if path.endswith((".yaml", ".yml")) else "toml")
    except LqpscenError:
        return DEFAULT_RAMP
    for task in scenario.tasks.values():
        swing = getattr(task, "swing", None)
        if swing is not None and hasattr(swing, "contact_ramp"):
            return float(swing.contact_ramp)
    return DEFAULT_RAMP


def double_supports(active: dict[str, NDArray[np.bool_]]) -> list[DoubleSupport]:
    """Every double support that starts with a touch-down and ends with a lift-off."""
    names = list(active)
    both = np.logical_and.reduce([active[n] for n in names])
    out: list[DoubleSupport] = []
    k = 1
    n = len(both)
    while k < n:
        if both[k] and not both[k - 1]:
            landing = next(m for m in names if active[m][k] and not active[m][k - 1])
            e = k
            while e < n and both[e]:
                e += 1
            if e < n:
                trailing = next(m for m in names if not active[m][e])
                out.append(DoubleSupport(k, e, landing, trailing))
            k = e
        k += 1
    return out


def classify(
    time: FloatArray, active: dict[str, NDArray[np.bool_]], ramp: float
) -> tuple[NDArray[np.int64], list[DoubleSupport]]:
    """Phase index (into :data:`PHASES`) of every row, and the double supports."""
    n = len(time)
    names = list(active)
    on = np.stack([active[m] for m in names], axis=1).sum(axis=1)
    switch = np.zeros(n, dtype=bool)
    for m in names:
        switch[1:] |= active[m][1:] != active[m][:-1]
    phase = np.full(n, PHASES.index("single support"), dtype=np.int64)
    rows = np.flatnonzero(switch)
    first, last = (rows[0], rows[-1]) if len(rows) else (n, n)
    phase[:first] = PHASES.index("start")
    phase[last:] = PHASES.index("stop")
    supports = double_supports(active)
    dt = float(np.median(np.diff(time))) if n > 1 else 1.0
    r = round(ramp / dt)  # the ramp's rows: its weight exceeds 1 on r − 1 of them before
    for ds in supports:  # a lift-off (t_off − t < T_r), on r after a touch-down
        phase[ds.begin : ds.end] = PHASES.index("DS middle")
        phase[ds.begin : min(ds.end, ds.begin + r)] = PHASES.index("after touch-down")
        if r > 1:
            phase[max(ds.begin, ds.end - r + 1) : ds.end] = PHASES.index("before lift-off")
    phase[(on < 2) & (phase != PHASES.index("start")) & (phase != PHASES.index("stop"))] = (
        PHASES.index("single support")
    )
    return phase, supports


def report(path: str, trace: Trace, goal: float) -> list[str]:
    """The phase table and the per-double-support lines of one run."""
    time = trace.array("time")
    names = [
        c.split("/")[1] for c in trace.columns if c.startswith("contact/") and c.endswith("/active")
    ]
    active = {m: trace.array(f"contact/{m}/active") > 0.5 for m in names}
    joints = [c[len("tau/") :] for c in trace.columns if c.startswith("tau/")]
    tau = np.stack([trace.array(f"tau/{j}") for j in joints], axis=1)
    steps = torque_steps(tau)
    per_row = np.concatenate([[0.0], np.nan_to_num(steps, nan=0.0).max(axis=1)])
    argj = np.concatenate([[0], np.nan_to_num(steps, nan=0.0).argmax(axis=1)])
    ramp = contact_ramp(trace)
    phase, supports = classify(time, active, ramp)
    at_event = at_event_rows(trace, instants(trace))
    phase = np.where(at_event, PHASES.index("lift-off"), phase)
    dt = float(np.median(np.diff(time)))
    bound_of_phase = dict.fromkeys(PHASES, 0.0)
    ds_lines: list[str] = []
    for ds in supports:
        n = ds.end - 1 - ds.begin
        if n <= 0:
            continue
        delta = np.abs(tau[ds.end - 1] - tau[ds.begin])
        j = int(np.nanargmax(delta))
        bound = float(delta[j]) / n
        for name in ("after touch-down", "DS middle", "before lift-off"):
            bound_of_phase[name] = max(bound_of_phase[name], bound)
        inside = slice(ds.begin + 1, ds.end)
        k = ds.begin + 1 + int(np.argmax(per_row[inside]))
        taken = per_row[k]
        over = int(((per_row[inside] > goal) & ~at_event[inside]).sum())
        ds_lines.append(
            f"  DS {time[ds.begin]:.3f}-{time[ds.end]:.3f} s ({n * dt:.3f} s, {ds.landing} lands):"
            f" {joints[j]} {tau[ds.begin, j]:+.1f} -> {tau[ds.end - 1, j]:+.1f} N·m,"
            f" even {bound:.2f} N·m/step; largest {taken:.2f} @ {time[k]:.3f} s"
            f" {joints[argj[k]]} ({taken / bound:.1f}x even), {over} rows > {goal:g}"
        )
    # The other phases: each contiguous run of rows of that phase is one interval.
    edges = np.flatnonzero(np.diff(phase) != 0) + 1
    for a, b in zip(np.r_[0, edges], np.r_[edges, len(phase)], strict=True):
        name = PHASES[int(phase[a])]
        if name in ("after touch-down", "DS middle", "before lift-off") or b - a < 2:
            continue
        delta = np.nanmax(np.abs(tau[b - 1] - tau[a]))
        bound_of_phase[name] = max(bound_of_phase[name], float(delta) / (b - 1 - a))
    head = ["phase", "rows", f"rows > {goal:g} N·m", "largest step (N·m)", "lower bound (N·m)"]
    table = [head]
    for i, name in enumerate(PHASES):
        mask = phase[1:] == i
        mask_rows = np.flatnonzero(mask) + 1
        if not len(mask_rows):
            continue
        vals = per_row[mask_rows]
        big = int(np.argmax(vals))
        k = mask_rows[big]
        over = int((vals > goal).sum())
        note = " (at events)" if name == "lift-off" else ""
        table.append(
            [
                name + note,
                str(len(mask_rows)),
                str(over),
                f"{vals[big]:.2f} @ {time[k]:.3f} s {joints[argj[k]]}",
                f"{bound_of_phase[name]:.2f}",
            ]
        )
    widths = [max(len(r[i]) for r in table) for i in range(len(head))]
    lines = [f"{path}: contact ramp {ramp:g} s, control step {dt * 1e3:g} ms"]
    lines += [
        "  " + "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in table
    ]
    return lines + ds_lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run directories or trace files")
    parser.add_argument("--goal", type=float, default=TORQUE_STEP_GOAL, help="N·m per step")
    args = parser.parse_args(argv)
    for path in args.runs:
        try:
            trace = Trace.load(path)
        except LqpscenError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        print("\n".join(report(str(path), trace, args.goal)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
