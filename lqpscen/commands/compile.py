"""``lqpscen compile FILE --at T``: show the QP levels the compiler builds at time T."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from lqpscen.commands import options
from lqpscen.commands.app import app


@app.command("compile")
def compile_command(
    file: Annotated[Path, typer.Argument(help="scenario file (.toml, .yaml)")],
    at: Annotated[
        float,
        typer.Option("--at", help="time (s) at which to evaluate, from 0 to the duration"),
    ] = 0.0,
    save: Annotated[
        Path | None, typer.Option("--save", help="write each level's QP to DIR/level<k>.npz")
    ] = None,
    from_run: Annotated[
        Path | None,
        typer.Option(
            "--from",
            help="a run directory of FILE: evaluate at the state the run recorded at T "
            "(the step replayed: events, contacts, grasps, weights as they were)",
        ),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="machine-readable output")] = False,
) -> int:
    """Print each level at the initial state (or, with --from, at the run's state) and
    time T: its tasks with their current weights and errors, the active contacts and
    constraints, the QP's size and status."""
    from rich.console import Console
    from rich.table import Table

    from lqpscen import api
    from lqpscen.compile.inspect import save_qps, snapshot
    from lqpscen.control.run import compile_scenario

    options.time_point(at)
    scenario = api.validate(file)
    options.time_point(at, scenario.scenario.duration)
    if from_run is not None:
        from lqpscen.compile.inspect import describe
        from lqpscen.errors import SolverError

        rp = api.replay(from_run, at, file)
        if rp.solution is None:
            raise SolverError(
                f"{from_run}: the step at t = {rp.time:g} s was not solved: {rp.error} "
                f"(lqpscen explain {from_run} --at {rp.time:g})",
                status="replayed",
            )
        snap = describe(rp.program, rp.time, rp.command, rp.solution, rp.events)
        at = rp.time
    else:
        snap = snapshot(compile_scenario(scenario), at)
    saved = save_qps(snap, save) if save is not None else []
    if as_json:
        out = snap.as_dict()
        out["saved"] = [str(p) for p in saved]
        print(json.dumps(out, indent=2))
        return 0
    console = Console()
    console.print(f"[bold]{scenario.scenario.name}[/] at t = {at:g} s — mode {snap.mode}")
    for e in snap.events:
        console.print(f"  event {e.name} fired at {e.time:g} s: {'; '.join(e.actions)}")
    console.print("constraints: " + "; ".join(snap.constraints))
    if snap.inactive_contacts:
        console.print("inactive contacts: " + ", ".join(snap.inactive_contacts))
    for k, (level, report) in enumerate(zip(snap.levels, snap.solution.levels, strict=False)):
        table = Table(
            title=f"level {k}: QP {report.n} variables, {report.n_eq} equalities, "
            f"{report.n_in} inequalities — {report.status}, {report.iterations} iterations, "
            f"{report.solve_ms:.2f} ms",
            title_justify="left",
        )
        for col in ("task", "kind", "weight", "stiffness (1/s²)", "rows", "error"):
            table.add_column(col, justify="left" if col in ("task", "kind") else "right")
        for line in level:
            table.add_row(
                line.name,
                line.kind,
                f"{line.weight:.4g}",
                f"{line.stiffness:.4g}",
                str(line.rows),
                f"{line.error:.3e}",
            )
        console.print(table)
    if snap.inactive_tasks:
        console.print("inactive tasks: " + ", ".join(snap.inactive_tasks))
    for p in saved:
        console.print(f"saved {p}")
    return 0
