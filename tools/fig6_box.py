"""The paper's Fig. 6 from two box runs: torso joint torques and velocities over time.

    uv run python tools/fig6_box.py RUN_A RUN_SWITCH OUT.png

Left column ``RUN_A`` (``scenarios/box.toml``, weights interpolated), right column
``RUN_SWITCH`` (``scenarios/box_switch.toml``, level switch / weight steps); top row the
torso joints' torques (N·m), middle row their velocities (rad/s), bottom row the task
weights. The lift and put-down instants (the events that grasp and release) are solid
red lines; the windows where some task weight is changing (the §4.3 transitions, read
from the traces' ``task/<name>/weight`` columns) are shaded. Everything is read from
the traces.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import NDArray

from lqpscen.trace.reader import Trace
from lqpscen.viz._figures import save_png

TORSO = ("torso_pitch", "torso_roll", "torso_yaw")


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


def draw(run_a: Path, run_s: Path, out: Path) -> Path:
    traces = [Trace.load(run_a), Trace.load(run_s)]
    titles = [f"{run_a.name}: weights interpolated", f"{run_s.name}: level switch / steps"]
    fig = Figure(figsize=(13.0, 9.0), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 2, sharex=True, sharey="row", squeeze=False)
    for col, (trace, title) in enumerate(zip(traces, titles, strict=True)):
        t = trace.time
        wins = transition_windows(trace)
        instants = key_instants(trace)
        for row, kind in enumerate(("tau", "v")):
            ax = axes[row, col]
            for j in TORSO:
                name = f"{kind}/{j}"
                if name in trace:
                    ax.plot(t, trace.array(name), linewidth=1.0, label=j)
            ax.set_ylabel("torque (N·m)" if kind == "tau" else "velocity (rad/s)")
        wax = axes[2, col]
        for c in trace.columns:
            if c.startswith("task/") and c.endswith("/weight"):
                w: NDArray[np.float64] = trace.array(c)
                if np.nanmax(np.abs(np.diff(w))) > 0 if len(w) > 1 else False:
                    wax.plot(t, w, linewidth=1.0, label=c.split("/")[1])
        wax.set_ylabel("task weight")
        wax.set_xlabel("time (s)")
        for ax in axes[:, col]:
            for a, b in wins:
                ax.axvspan(a, max(b, a + 0.04), color="tab:orange", alpha=0.25, linewidth=0)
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
        axes[0, col].set_title(title)
        axes[0, col].legend(fontsize=8, loc="lower left")
        wax.legend(fontsize=8, loc="center right")
    fig.suptitle(
        "Box experiment (paper Fig. 6): torso torques and velocities; red = lift / put down, "
        "shaded = weight transitions"
    )
    return save_png(fig, out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_a", type=Path, help="run directory of scenarios/box.toml")
    parser.add_argument("run_switch", type=Path, help="run directory of scenarios/box_switch.toml")
    parser.add_argument("out", type=Path, help="PNG to write")
    args = parser.parse_args(argv)
    print(draw(args.run_a, args.run_switch, args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
