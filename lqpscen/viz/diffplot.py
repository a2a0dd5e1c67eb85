"""``lqpscen diff --plot``: the worst channels of two runs overlaid, first divergence marked."""

from __future__ import annotations

import os
from pathlib import Path

from lqpscen.trace.diff import DiffReport
from lqpscen.trace.reader import Trace
from lqpscen.viz._figures import new_figure, save_png


def write_diff_plot(
    a: Trace, b: Trace, report: DiffReport, path: str | os.PathLike[str], n: int = 4
) -> Path:
    """A PNG with the ``n`` worst differing channels of ``report``: A and B against time,
    and below each the difference A − B; a red line at the first time beyond tolerance."""
    # Channels that do not differ at all say nothing; show them only if nothing differs.
    worst = [c for c in report.channels if c.max_abs > 0][:n] or report.channels[:1]
    fig, axes = new_figure(max(2 * len(worst), 1), width=11, row_height=2.0)
    if not worst:
        axes[0].text(0.5, 0.5, "no channels compared", ha="center", transform=axes[0].transAxes)
    for k, c in enumerate(worst):
        ax, ax_d = axes[2 * k], axes[2 * k + 1]
        va, vb = a.array(c.name), b.array(c.name)
        ax.plot(a.time, va, label="A", linewidth=1.0)
        ax.plot(b.time, vb, label="B", linewidth=1.0, linestyle="--")
        status = "beyond tolerance" if not c.within else "within tolerance"
        ax.set_title(f"{c.name}: max abs {c.max_abs:.3g}, {status}", fontsize=9)
        ax.legend(fontsize=7, loc="best")
        if len(a.time) == len(b.time):
            ax_d.plot(a.time, va - vb, color="C3", linewidth=0.8)
            ax_d.set_ylabel("A − B", fontsize=8)
        for axis in (ax, ax_d):
            axis.grid(True, alpha=0.3)
            if c.first_beyond is not None:
                axis.axvline(c.first_beyond, color="red", linewidth=1.0)
        if c.first_beyond is not None:
            ax.annotate(
                f"first beyond: {c.first_beyond:.4f} s",
                xy=(c.first_beyond, 1.0),
                xycoords=("data", "axes fraction"),
                xytext=(3, -3),
                textcoords="offset points",
                fontsize=7,
                va="top",
                color="red",
            )
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"A = {report.a}   B = {report.b}", fontsize=9)
    return save_png(fig, Path(path))
