"""PNG plots of a run: torques of chosen joints, task errors and task weights over time,
and, when the run was pushed, the pushes' forces beside the CoM's horizontal motion.

Each plot marks the times of the events that fired (dashed lines, named).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from lqpscen.errors import TraceError, unknown_name
from lqpscen.trace.columns import names_with
from lqpscen.trace.reader import Trace
from lqpscen.viz._figures import mark_events, new_figure, save_png

#: More lines than this in one axes get no legend entry each (a legend would hide the plot).
_LEGEND_MAX = 16


def _check_names(kind: str, wanted: Sequence[str], available: Sequence[str]) -> None:
    for name in wanted:
        if name not in available:
            raise TraceError(unknown_name(kind, name, available) + " in the trace")


def _line_plot(
    trace: Trace,
    series: dict[str, np.ndarray],
    ylabel: str,
    title: str,
    path: Path,
    log: bool = False,
) -> Path:
    fig, (ax,) = new_figure(1, width=11, row_height=4.5)
    t = trace.time
    for name, values in series.items():
        ax.plot(t, values, linewidth=1.0, label=name)
    if log and all(np.all(v[np.isfinite(v)] > 0) for v in series.values()):
        ax.set_yscale("log")
    mark_events(ax, trace.events)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    if len(series) <= _LEGEND_MAX:
        ax.legend(fontsize=7, ncols=2 if len(series) > 8 else 1, loc="best")
    return save_png(fig, path)


def write_plots(
    trace: Trace,
    out_dir: str | os.PathLike[str],
    joints: list[str] | None = None,
    tasks: list[str] | None = None,
) -> list[Path]:
    """Write ``torques.png``, ``task_errors.png``, ``task_weights.png`` and, for a trace
    with pushes, ``pushes.png`` into ``out_dir``.

    ``joints``: joints whose torques to plot (default: every joint with a
    ``tau/`` column); ``tasks``: tasks to plot (default: every task in the
    trace). A plot with nothing to show is not written. Returns the files written.
    """
    out = Path(out_dir)
    written: list[Path] = []
    torques = trace.group("tau")
    if joints is None:
        joints = list(torques)
    _check_names("joint", joints, list(torques))
    if joints:
        written.append(
            _line_plot(
                trace,
                {j: torques[j] for j in joints},
                "torque (N·m)",
                "joint torques",
                out / "torques.png",
            )
        )
    all_tasks = names_with(trace.columns, "task", "error")
    if tasks is None:
        tasks = all_tasks
    _check_names("task", tasks, all_tasks)
    if tasks:
        errors = {t: trace.array(f"task/{t}/error") for t in tasks}
        written.append(
            _line_plot(
                trace, errors, "error norm", "task errors", out / "task_errors.png", log=True
            )
        )
        weights = {t: trace.array(f"task/{t}/weight") for t in tasks if f"task/{t}/weight" in trace}
        if weights:
            written.append(
                _line_plot(trace, weights, "weight", "task weights", out / "task_weights.png")
            )
    pushes = names_with(trace.columns, "push", "force_x")
    if pushes and "com/x" in trace:
        written.append(_push_plot(trace, pushes, out / "pushes.png"))
    return written


def _push_plot(trace: Trace, pushes: list[str], path: Path) -> Path:
    """Top: each push's force components (N, world); bottom: the CoM's horizontal
    displacement from its first recorded position (mm)."""
    fig, (top, bottom) = new_figure(2, width=11, row_height=3.5)
    t = trace.time
    for name in pushes:
        for a in "xyz":
            f = trace.array(f"push/{name}/force_{a}")
            if np.any(f != 0.0):
                top.plot(t, f, linewidth=1.0, label=f"{name} f{a}")
    for a in "xy":
        c = trace.array(f"com/{a}")
        bottom.plot(t, 1e3 * (c - c[0]), linewidth=1.0, label=f"com {a}")
    for ax, label in ((top, "push force (N, world)"), (bottom, "CoM displacement (mm)")):
        mark_events(ax, trace.events, label=ax is top)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        if ax.lines:
            ax.legend(fontsize=7, loc="best")
    bottom.set_xlabel("time (s)")
    top.set_title("pushes and the CoM's response")
    return save_png(fig, path)
