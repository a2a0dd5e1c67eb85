"""``lqpscen export RUN [--csv] [--out FILE]``: a run's trace as CSV (the default).

``--csv`` names the format explicitly; Parquet needs no export (the trace is one)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from lqpscen.commands.app import app


@app.command("export")
def export_command(
    run: Annotated[Path, typer.Argument(help="Run directory or trace file (.parquet).")],
    csv: Annotated[
        bool, typer.Option("--csv", help="Write CSV (the default, and the only format so far).")
    ] = True,
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="Output file (default: trace.csv beside the trace)."),
    ] = None,
) -> int:
    """Export a run's trace (CSV opens in PlotJuggler and spreadsheets)."""
    from lqpscen.trace.export import export_csv
    from lqpscen.trace.reader import Trace, resolve_trace_path

    source = resolve_trace_path(run)
    trace = Trace.load(source)
    target = out if out is not None else source.with_suffix(".csv")
    export_csv(trace, target)
    print(f"{target}: {len(trace)} rows, {len(trace.columns)} columns")
    return 0
