"""``lqpscen sweep FILE``: many variants of a scenario, with a results table;
``lqpscen sweep report DIR``: print a sweep's table and plot each metric.

FILE is a scenario (then ``--set`` gives the parameters) or a sweep file (a ``[sweep]``
table, :mod:`lqpscen.sweep.plan`). Exit codes: 0 every variant ran ``ok``, 1 an invalid
scenario, sweep file or path (nothing run), 2 a bad command line or an unusable
``--out``, 3 some variant failed or was invalid (its row says why), 130 interrupted
(the finished variants are kept: ``--resume``).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from pathlib import Path
from typing import Annotated, Any

import typer

from lqpscen.commands import options
from lqpscen.commands.app import app

EXIT_SOME_FAILED = 3


def _clock(seconds: float | None) -> str:
    if seconds is None or not math.isfinite(seconds):
        return "--:--"
    s = int(round(seconds))
    return (
        f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"
    )


@app.command("sweep")
def sweep_command(
    file: Annotated[
        Path,
        typer.Argument(help="scenario or sweep file; or 'report' followed by a sweep directory"),
    ],
    directory: Annotated[
        Path | None, typer.Argument(help="with 'report': the sweep directory")
    ] = None,
    sets: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            help="parameter PATH=V1,V2,… (TOML literals) or PATH=LO:HI:N (LO:HI with "
            "--random); repeatable: the grid of all combinations",
        ),
    ] = None,
    random: Annotated[
        int | None, typer.Option("--random", help="draw N random variants instead of the grid")
    ] = None,
    seed: Annotated[int | None, typer.Option("--seed", help="seed of --random")] = None,
    jobs: Annotated[
        int | None, typer.Option("--jobs", "-j", help="variants at a time (default: the cores)")
    ] = None,
    backend: Annotated[
        str, typer.Option("--backend", help="local (a process pool) or ray")
    ] = "local",
    address: Annotated[
        str | None, typer.Option("--address", help="Ray cluster address (default: a local Ray)")
    ] = None,
    out: Annotated[Path | None, typer.Option("--out", help="the sweep directory")] = None,
    resume: Annotated[
        bool, typer.Option("--resume", help="continue the sweep in --out: run what is not finished")
    ] = False,
    csv: Annotated[bool, typer.Option("--csv", help="also write results.csv")] = False,
    duration: Annotated[
        float | None, typer.Option("--duration", help="cut every run after this simulated time (s)")
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress bar")] = False,
) -> int:
    """Run many variants of a scenario into one directory with a results table."""
    from lqpscen import api
    from lqpscen.errors import UsageError

    if str(file) == "report":
        if directory is None:
            raise UsageError("lqpscen sweep report DIR: give the sweep directory")
        return report(directory)
    if directory is not None:
        raise UsageError(f"unexpected argument '{directory}' (only 'report' takes a directory)")
    if out is None:
        raise UsageError("--out DIR is required: the sweep directory")
    options.duration(duration)
    if random is not None and random < 1:
        raise UsageError(f"--random must be >= 1, got {random}")
    from lqpscen.sweep import parse_set

    params = [parse_set(s) for s in sets or []]
    live: AbstractContextManager[Any] = nullcontext()
    progress: Callable[[Any], None] | None = None
    if not quiet:
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn

        console = Console(stderr=True)
        bar = Progress(
            TextColumn("[bold]sweep"),
            BarColumn(),
            TextColumn(
                "{task.fields[done]} done, {task.fields[failed]} failed, "
                "{task.fields[running]} running of {task.total:.0f} · "
                "left {task.fields[left]}"
            ),
            console=console,
            transient=False,
        )
        task = bar.add_task("sweep", total=1, done=0, failed=0, running=0, left="--:--")

        def show(state: Any) -> None:
            bar.update(
                task,
                total=max(1, state.total),
                completed=state.done + state.failed,
                done=state.done,
                failed=state.failed,
                running=state.running,
                left=_clock(state.time_left()),
            )

        live, progress = bar, show
    with live:
        result = api.sweep(
            file,
            params,
            out,
            mode="random" if random is not None else None,
            samples=random,
            seed=seed,
            duration=duration,
            jobs=jobs,
            backend=backend,
            address=address,
            resume=resume,
            csv=csv,
            progress=progress,
        )
    plots = api.sweep_plots(out)
    ok = sum(1 for r in result.rows if r.get("status") == "ok")
    print(
        f"{len(result.rows)} variants: {ok} ok, {len(result.rows) - ok} not; "
        f"table {out / 'results.parquet'}, {len(plots)} plots in {out / 'plots'}"
    )
    for r in result.failed:
        print(
            f"{r['variant']}: {r.get('status')} ({r.get('failure_kind')}): "
            f"{r.get('failure_message')}",
            file=sys.stderr,
        )
    return 0 if ok == len(result.rows) else EXIT_SOME_FAILED


#: The columns ``sweep report`` prints (besides the parameters and metrics of the file).
SHOWN = ("variant", "status", "failure_kind", "wall_time", "real_time_factor")


def report(directory: Path) -> int:
    """Print the table of ``directory`` and write its plots."""
    from rich.console import Console
    from rich.table import Table

    from lqpscen import api
    from lqpscen.sweep import results

    table = api.sweep_results(directory)
    params = results.parameters_of(directory)
    metrics = [
        m
        for m in results.metric_columns(table, params)
        if not m.startswith(("error_final/", "error_rms/"))
    ]
    cols = [*SHOWN[:1], *params, *SHOWN[1:], *metrics]
    out = Table(show_lines=False)
    for c in cols:
        out.add_column(c, overflow="fold")
    rows = table.to_pylist()
    for r in rows:
        cells = []
        for c in cols:
            v = r.get(c)
            cells.append(f"{v:.4g}" if isinstance(v, float) else "" if v is None else str(v))
        out.add_row(*cells)
    console = Console() if sys.stdout.isatty() else Console(width=200)
    console.print(out)
    plots = api.sweep_plots(directory)
    print(f"{len(plots)} plots in {directory / results.PLOTS}")
    return 0
