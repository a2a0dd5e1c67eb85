"""``lqpscen explain RUN [--at T] [--task NAME] [--json]``: why a QP of a run failed, or
why a task falls short of its reference (:mod:`lqpscen.control.explain`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from lqpscen.commands import options
from lqpscen.commands.app import app


@app.command("explain")
def explain_command(
    run: Annotated[Path, typer.Argument(help="run directory (lqpscen run --out)")],
    at: Annotated[
        float | None,
        typer.Option("--at", help="time (s) of the step; default the run's first failing step"),
    ] = None,
    task: Annotated[
        str | None,
        typer.Option("--task", help="on a solved step: why this task falls short"),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="machine-readable output")] = False,
) -> int:
    """Name the constraints a failing step's QP cannot meet (ranked, in the scenario's
    names and units), or, with --task, the constraints and tasks that hold a task back."""
    from lqpscen import api
    from lqpscen.control.explain import render, to_json

    if at is not None:
        options.time_point(at)
    result = api.explain(run, at, task)
    print(to_json(result) if as_json else render(result))
    return 0
