"""``lqpscen run FILE``: validate, compile, simulate, write a run directory."""

from __future__ import annotations

import json
import sys
from functools import partial
from pathlib import Path
from typing import Annotated

import typer

from lqpscen.commands import options
from lqpscen.commands.app import app

#: The line written to stderr, when it is not a terminal and progress is on, once the
#: control loop runs (from then on, Ctrl-C ends the run with its trace: README, "run").
STARTED = "{name}: simulation started"


@app.command("run")
def run_command(
    file: Annotated[Path, typer.Argument(help="scenario file (.toml, .yaml)")],
    out: Annotated[
        Path | None,
        typer.Option("--out", help="run directory (default a fresh runs/<name>-<time>-<random>)"),
    ] = None,
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="clear a non-empty --out directory and reuse it")
    ] = False,
    duration: Annotated[
        float | None,
        typer.Option(
            "--duration",
            help="stop after this simulated time (s): a finite number of at least one "
            "control period",
        ),
    ] = None,
    no_recording: Annotated[
        bool, typer.Option("--no-recording", help="do not write recording.rrd")
    ] = False,
    no_plots: Annotated[bool, typer.Option("--no-plots", help="do not write plots/*.png")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress bar")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="print summary.json to stdout")] = False,
) -> int:
    """Simulate a scenario. Exit codes: 0 ok, 1 invalid scenario, 2 bad command line or
    unusable --out, 3 the robot fell or lost a contact, 4 a QP was not solved, 5
    non-finite numbers, 6 internal error, 7 an output (plots, recording) could not be
    written, 130 interrupted."""
    from lqpscen import api

    options.duration(duration)
    scenario = api.validate(file)
    options.at_least_one_period(duration, scenario.controller.dt)
    total = (
        scenario.scenario.duration
        if duration is None
        else min(duration, scenario.scenario.duration)
    )
    show = not (quiet or as_json)
    # the same run with or without a progress bar: only ``progress`` differs
    simulate = partial(
        api.run,
        scenario,
        out,
        overwrite=overwrite,
        duration=duration,
        recording=not no_recording,
        plots=not no_plots,
    )

    if show:
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        console = Console(stderr=True)
        bar = Progress(
            TextColumn(f"[bold]{scenario.scenario.name}"),
            BarColumn(),
            TextColumn("{task.completed:.2f}/{task.total:.2f} s"),
            TextColumn("rtf {task.fields[rtf]:.2f}"),
            TimeElapsedColumn(),
            console=console,
            transient=False,
        )
        task = bar.add_task("sim", total=total, rtf=0.0)
        started = console.is_terminal  # a terminal sees the live bar instead

        def progress(sim_t: float, wall: float) -> None:
            nonlocal started
            if not started:
                # Off a terminal rich draws the bar once, at the end: this line tells a
                # log (or a supervising process) that start-up is over and the loop runs.
                print(STARTED.format(name=scenario.scenario.name), file=sys.stderr, flush=True)
                started = True
            bar.update(task, completed=sim_t, rtf=sim_t / wall if wall > 0 else 0.0)

        with bar:
            output = simulate(progress=progress)
            bar.update(task, completed=output.summary["sim_time"])
    else:
        output = simulate()
    summary = output.summary
    failure = output.failure
    if as_json:
        print(json.dumps(summary, indent=2))
    else:
        print(
            f"{scenario.scenario.name}: {output.status} — {summary['sim_time']:.3f} s simulated "
            f"in {summary['wall_time']:.2f} s (real-time factor "
            f"{summary['real_time_factor']:.2f}), run directory {output.directory}"
        )
    if failure is not None:
        print(
            f"{file}: {failure['kind']} at t={failure['time']:.3f} s: {failure['message']}",
            file=sys.stderr,
        )
        if failure.get("culprits"):
            print(
                f"{file}: at t={failure['culprits_time']:.3f} s, the first unsolved step, the "
                f"constraints that must give first: {'; '.join(failure['culprits'])} "
                f"(lqpscen explain {output.directory})",
                file=sys.stderr,
            )
    for name, what in output.failed_outputs.items():
        print(f"{file}: {name} {what}; the trace and summary.json are kept", file=sys.stderr)
    return output.exit_code
