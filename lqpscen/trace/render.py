"""Human-readable rendering of a :class:`~lqpscen.trace.diff.DiffReport` (rich tables).

Used by ``lqpscen diff``, golden checks' failure messages and the pytest plugin.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence

from rich.console import Console
from rich.table import Table

from lqpscen.trace.diff import DiffReport


def _num(x: float | None, fmt: str = ".3g") -> str:
    if x is None:
        return "-"
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf"
    return format(x, fmt)


def channel_table(report: DiffReport, top: int = 20) -> Table:
    """The ``top`` worst channels, worst first."""
    shown = report.channels[:top] if top > 0 else report.channels
    title = f"{len(report.beyond)} of {len(report.channels)} channels beyond tolerance"
    if len(shown) < len(report.channels):
        title += f" (worst {len(shown)} shown)"
    table = Table(title=title, title_justify="left")
    table.add_column("channel", no_wrap=True)
    for col in ("max abs", "rms", "max rel", "x tol", "first (s)", "atol/rtol"):
        table.add_column(col, justify="right", no_wrap=True)
    for c in shown:
        style = "red" if not c.within else None
        table.add_row(
            c.name,
            _num(c.max_abs),
            _num(c.rms),
            _num(c.max_rel),
            _num(c.score, ".2f"),
            _num(c.first_beyond, ".4f"),
            f"{c.atol:.0e}/{c.rtol:.0e}",
            style=style,
        )
    return table


def group_table(report: DiffReport) -> Table:
    table = Table(title="groups", title_justify="left")
    for col in ("group", "channels", "beyond", "max abs", "worst channel", "first (s)"):
        table.add_column(col, no_wrap=True)
    for g in report.groups:
        table.add_row(
            g.group,
            str(g.channels),
            str(g.beyond),
            _num(g.max_abs),
            g.worst,
            _num(g.first_beyond, ".4f"),
            style="red" if not g.within else None,
        )
    return table


def provenance_lines(report: DiffReport) -> list[str]:
    if not report.provenance:
        return ["provenance: identical (scenario, versions, PIQP build, threads)"]
    lines = ["provenance differs:"]
    for p in report.provenance:
        lines.append(f"  {p.key}: A {p.a!r}  B {p.b!r}")
    return lines


def event_lines(report: DiffReport) -> list[str]:
    if not report.events:
        return []
    return ["events differ:"] + [f"  {e.describe()}" for e in report.events]


def verdict(report: DiffReport) -> str:
    t0, t1, n = report.time
    span = f"{n} samples over [{t0:.6g}, {t1:.6g}] s" + (" (resampled)" if report.resampled else "")
    if report.within:
        return f"within tolerance: {len(report.channels)} channels, {span}"
    first = report.first_beyond
    return (
        f"beyond tolerance: {len(report.beyond)} of {len(report.channels)} channels, "
        f"first at t = {first:.4f} s; {span}"
    )


def print_report(
    report: DiffReport, console: Console, top: int = 20, extra: Sequence[str] = ()
) -> None:
    """The tables, provenance and events, then the ``extra`` lines (plain text), then
    the verdict."""
    console.print(channel_table(report, top))
    console.print(group_table(report))
    for line in [*provenance_lines(report), *event_lines(report), *extra]:
        console.print(line, highlight=False, markup=False)
    console.print(verdict(report), highlight=False, markup=False)


def report_text(report: DiffReport, top: int = 20, width: int = 120) -> str:
    """The same as :func:`print_report`, as plain text."""
    buf = io.StringIO()
    print_report(report, Console(file=buf, width=width, no_color=True, highlight=False), top)
    return buf.getvalue()
