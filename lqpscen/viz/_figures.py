"""Small matplotlib helpers: figures without pyplot's global state, saved atomically."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from lqpscen.trace.durable import write_atomically


def new_figure(
    rows: int = 1, width: float = 10.0, row_height: float = 3.0
) -> tuple[Figure, list[Axes]]:
    """A figure with an Agg canvas (no GUI backend, no pyplot) and ``rows`` stacked axes."""
    fig = Figure(figsize=(width, row_height * rows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    return fig, list(axes)


def save_png(fig: Figure, path: Path, dpi: int = 110) -> Path:
    """Save ``fig`` as PNG durably (:mod:`lqpscen.trace.durable`: a temporary name unique
    to the process, fsync, rename, directory fsync)."""
    return write_atomically(path, lambda f: fig.savefig(f, format="png", dpi=dpi))


def mark_events(ax: Axes, events: Iterable[Mapping[str, Any]], label: bool = True) -> None:
    """Dashed vertical lines at the events' times, labelled with their names at the top."""
    for e in events:
        t = float(e["time"])
        ax.axvline(t, color="0.4", linestyle="--", linewidth=0.8)
        if label:
            ax.annotate(
                str(e.get("event", "")),
                xy=(t, 1.0),
                xycoords=("data", "axes fraction"),
                xytext=(2, -2),
                textcoords="offset points",
                fontsize=7,
                va="top",
                color="0.3",
            )
