"""``lqpscen export RUN [--csv] [--out FILE] [--overwrite]``: a run's trace as CSV (the default).

``--csv`` names the format explicitly; Parquet needs no export (the trace is one).
The output is never one of the run's sources (``trace.parquet``, ``trace.journal``,
``summary.json``, by whatever path: symlinks, ``..``, hard links) and never replaces
an existing file without ``--overwrite`` (:mod:`lqpscen.trace.export`).

Exit codes: 0 written; 2 the trace is missing, unreadable or corrupt, or the output
is refused (a source, a directory, an existing file); the message names the file.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from lqpscen.commands.app import EXIT_OK, EXIT_USAGE, app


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
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="Replace the output file if it exists.")
    ] = False,
) -> int:
    """Export a run's trace (CSV opens in PlotJuggler and spreadsheets). Exit 0 written,
    2 unreadable trace or refused output."""
    from lqpscen.errors import TraceError
    from lqpscen.trace.export import check_target, export_csv, run_sources
    from lqpscen.trace.reader import Trace, resolve_trace_path

    try:
        source = resolve_trace_path(run)
        target = out if out is not None else source.with_suffix(".csv")
        check_target(target, run_sources(source))  # before the work of loading
        trace = Trace.load(source)
        export_csv(trace, target, overwrite=overwrite)
    except TraceError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    print(f"{target}: {len(trace)} rows, {len(trace.columns)} columns")
    return EXIT_OK
