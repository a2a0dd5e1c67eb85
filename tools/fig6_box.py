"""The paper's Fig. 6 from the three box runs, and the torque steps of their transitions.

    uv run python tools/fig6_box.py RUN_SMOOTH RUN_SWITCH RUN_LEVELS OUT.png [--exclude S]

``RUN_SMOOTH`` is a run of ``scenarios/box.toml`` (after the lift the back upright becomes
the more important task by weights sliding over a ramp), ``RUN_SWITCH`` of
``scenarios/box_switch.toml`` (the same change as one step of the weights, in the middle
of that ramp) and ``RUN_LEVELS`` of ``scenarios/box_levels.toml`` (the back upright moved
into a strict level above the hands at that instant, §4.2). One column per run: the torso
joints' torques (N·m), their velocities (rad/s) and the task weights over time; the lift
and put-down instants (the events that grasp and release) are red lines, level switches
(``set_level``) dashed purple ones, the windows
where some task weight is changing (read from the traces' ``task/<name>/weight``
columns) are shaded, and the compared transition window is outlined.

It prints one JSON document (paper §4.3): the **transition window** is the smooth run's
weight ramp that starts at the lift, ``(lift + exclude, lift + ramp]`` — the lift's own
jump (the box's weight arriving on the hands) left out, ``exclude`` by default
:data:`~lqpscen.trace.continuity.EVENT_WINDOW_STEPS` control steps as in ``summary.json``'s
``continuity`` — and for each run the largest torque step ``|τ_j(t_k) − τ_j(t_{k−1})|``
(N·m per control step, any actuated joint) over the rows ``t_k`` inside it, with its time
and joint, and the ratios ``switch / smooth`` and ``levels / smooth`` (``ok`` when both are
at least :data:`RATIO_GOAL`). The runs must lift at the same instant (one control step).
Everything is read from the traces.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import NDArray

from lqpscen.trace.continuity import EVENT_WINDOW_STEPS, torque_steps
from lqpscen.trace.reader import Trace
from lqpscen.viz._figures import save_png

TORSO = ("torso_pitch", "torso_roll", "torso_yaw")
#: the smooth transition's largest torque step must be this many times smaller (issue goal)
RATIO_GOAL = 10.0
RUNS = ("smooth", "switch", "levels")


def transition_windows(trace: Trace, tol: float = 1e-9) -> list[tuple[float, float]]:
    """Time intervals where any task weight changes from one step to the next (s).

    A step change (zero-length transition) gives a window of one control step (drawn 40 ms wide so it shows)."""
    t = trace.time
    changing = np.zeros(max(len(t) - 1, 0), dtype=bool)
    for col in trace.columns:
        if col.startswith("task/") and col.endswith("/weight"):
            w = trace.array(col)
            changing |= np.abs(np.diff(w)) > tol
    windows: list[tuple[float, float]] = []
    k = 0
    while k < len(changing):
        if changing[k]:
            start = k
            while k < len(changing) and changing[k]:
                k += 1
            windows.append((float(t[start]), float(t[k])))
        k += 1
    return windows


def key_instants(trace: Trace) -> list[tuple[float, str]]:
    """(time, label) of the grasps (lift) and releases (put-down)."""
    out: list[tuple[float, str]] = []
    for e in trace.events:
        actions = " ".join(str(a) for a in e.get("actions", []))
        if "grasp " in actions:
            out.append((float(e["time"]), "lift"))
        elif "release " in actions:
            out.append((float(e["time"]), "put down"))
    return out


def level_switches(trace: Trace) -> list[float]:
    """Times of the events that move a task to another level (``set_level``)."""
    return [
        float(e["time"])
        for e in trace.events
        if any(str(a).startswith("level ") for a in e.get("actions", []))
    ]


def largest_step(
    time: NDArray[np.float64], tau: NDArray[np.float64], start: float, end: float
) -> tuple[float, float, int]:
    """Largest ``|τ_j(t_k) − τ_j(t_{k−1})|`` (N·m) over the rows ``start < t_k ≤ end`` and
    the joints ``j`` of ``tau`` (rows × joints): (value, t_k, j); (0, nan, −1) when no row
    is inside."""
    steps = torque_steps(tau)  # row k − 1 holds the step dated t_k
    inside = (time[1:] > start + 1e-9) & (time[1:] <= end + 1e-9)
    if not inside.any():
        return 0.0, math.nan, -1
    window = np.where(inside[:, None], np.nan_to_num(steps, nan=0.0), -1.0)
    k, j = np.unravel_index(int(np.argmax(window)), window.shape)
    return float(window[k, j]), float(time[k + 1]), int(j)


def transition_window(
    windows: list[tuple[float, float]], lift: float, exclude: float, dt: float
) -> tuple[float, float]:
    """``(lift + exclude, end)``: ``end`` is that of the weight ramp that starts at the lift
    (within one control step ``dt``); a ValueError when none does."""
    for a, b in windows:
        if abs(a - lift) <= dt + 1e-9:
            return lift + exclude, b
    raise ValueError(f"no weight ramp starts at the lift ({lift:.3f} s): {windows}")


def _tau(trace: Trace) -> tuple[list[str], NDArray[np.float64]]:
    joints = [c[len("tau/") :] for c in trace.columns if c.startswith("tau/")]
    return joints, np.stack([trace.array(f"tau/{j}") for j in joints], axis=1)


def _lift(trace: Trace) -> float:
    lifts = [t for t, label in key_instants(trace) if label == "lift"]
    if not lifts:
        raise ValueError("no grasp (lift) in the trace")
    return lifts[0]


def measure(traces: dict[str, Trace], exclude: float | None = None) -> dict[str, Any]:
    """The transition window of the smooth run and each run's largest torque step in it
    (see the module docstring)."""
    smooth = traces["smooth"]
    dt = float(smooth.time[1] - smooth.time[0])
    skip = EVENT_WINDOW_STEPS * dt if exclude is None else exclude
    lift = _lift(smooth)
    start, end = transition_window(transition_windows(smooth), lift, skip, dt)
    out: dict[str, Any] = {
        "lift_s": lift,
        "window_s": [start, end],
        "excluded_after_lift_s": skip,
        "runs": {},
    }
    for name, trace in traces.items():
        lift_k = _lift(trace)
        if abs(lift_k - lift) > dt + 1e-9:
            raise ValueError(f"{name} lifts at {lift_k:.3f} s, the smooth run at {lift:.3f} s")
        joints, tau = _tau(trace)
        value, t, j = largest_step(trace.time, tau, start, end)
        out["runs"][name] = {
            "largest_torque_step_Nm": value,
            "time_s": t,
            "joint": joints[j] if j >= 0 else None,
        }
    base = out["runs"]["smooth"]["largest_torque_step_Nm"]
    ratios = {
        f"{name}/smooth": (
            out["runs"][name]["largest_torque_step_Nm"] / base if base > 0 else math.inf
        )
        for name in traces
        if name != "smooth"
    }
    out["ratios"] = ratios
    out["ratio_goal"] = RATIO_GOAL
    out["ok"] = bool(ratios and all(r >= RATIO_GOAL for r in ratios.values()))
    return out


def draw(traces: dict[str, Trace], out: Path, window: tuple[float, float] | None = None) -> Path:
    titles = {
        "smooth": "box.toml: weights slide",
        "switch": "box_switch.toml: weight step",
        "levels": "box_levels.toml: level switch",
    }
    n = len(traces)
    fig = Figure(figsize=(6.0 * n, 9.0), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, n, sharex=True, sharey="row", squeeze=False)
    for col, (name, trace) in enumerate(traces.items()):
        t = trace.time
        wins = transition_windows(trace)
        instants = key_instants(trace)
        for row, kind in enumerate(("tau", "v")):
            ax = axes[row, col]
            for j in TORSO:
                column = f"{kind}/{j}"
                if column in trace:
                    ax.plot(t, trace.array(column), linewidth=1.0, label=j)
            ax.set_ylabel("torque (N·m)" if kind == "tau" else "velocity (rad/s)")
        wax = axes[2, col]
        for c in trace.columns:
            if c.startswith("task/") and c.endswith("/weight"):
                w: NDArray[np.float64] = trace.array(c)
                if np.nanmax(np.abs(np.diff(w))) > 0 if len(w) > 1 else False:
                    wax.plot(t, w, linewidth=1.0, label=c.split("/")[1])
        wax.set_yscale("log")
        wax.set_ylabel("task weight")
        wax.set_xlabel("time (s)")
        for ax in axes[:, col]:
            for a, b in wins:
                ax.axvspan(a, max(b, a + 0.04), color="tab:orange", alpha=0.25, linewidth=0)
            if window is not None:
                ax.axvspan(*window, fill=False, edgecolor="tab:blue", linewidth=1.0)
            for ti in level_switches(trace):
                ax.axvline(ti, color="tab:purple", linestyle="--", linewidth=1.0)
            for ti, label in instants:
                ax.axvline(ti, color="tab:red", linewidth=1.0)
                ax.annotate(
                    label,
                    xy=(ti, 1.0),
                    xycoords=("data", "axes fraction"),
                    xytext=(2, -2),
                    textcoords="offset points",
                    fontsize=8,
                    va="top",
                    color="tab:red",
                )
            ax.grid(True, alpha=0.3)
        axes[0, col].set_title(titles.get(name, name))
        axes[0, col].legend(fontsize=8, loc="lower left")
        wax.legend(fontsize=8, loc="lower right")
    fig.suptitle(
        "Box experiment (paper Fig. 6): torso torques and velocities; red = lift / put down, "
        "shaded = weight transitions, dashed = level switches, outlined = compared window"
    )
    return save_png(fig, out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_smooth", type=Path, help="run directory of scenarios/box.toml")
    parser.add_argument("run_switch", type=Path, help="run of scenarios/box_switch.toml")
    parser.add_argument("run_levels", type=Path, help="run of scenarios/box_levels.toml")
    parser.add_argument("out", type=Path, help="PNG to write")
    parser.add_argument(
        "--exclude",
        type=float,
        default=None,
        help="time after the lift left out of the window (s); default "
        f"{EVENT_WINDOW_STEPS} control steps",
    )
    args = parser.parse_args(argv)
    paths = (args.run_smooth, args.run_switch, args.run_levels)
    traces = {name: Trace.load(p) for name, p in zip(RUNS, paths, strict=True)}
    try:
        result = measure(traces, args.exclude)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    result["figure"] = str(draw(traces, args.out, tuple(result["window_s"])))
    print(json.dumps(result, indent=2))
    return 0 if result["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
