"""``lqpscen golden SCENARIO... --dir DIR``: run scenarios and check them against
golden traces (``--update`` rewrites them, printing what changed)."""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path
from typing import Annotated

import typer

from lqpscen.commands import options
from lqpscen.commands.app import app


def _stored_duration(golden: Path) -> float | None:
    """The simulated duration a stored golden trace covers (rows × dt), if any."""
    from lqpscen.trace.reader import Trace

    if not golden.exists():
        return None
    trace = Trace.load(golden)
    t = trace.time
    if len(t) < 2:
        return None
    dt = float(t[1] - t[0])
    return float(round((t[-1] + dt) / dt) * dt)


def _check_directory(directory: Path, update: bool) -> None:
    """The golden directory exists (``--update`` creates it); else a UsageError."""
    from lqpscen.errors import UsageError

    if directory.is_dir() or (update and not directory.exists()):
        return
    if directory.exists():
        raise UsageError(f"--dir {directory}: not a directory")
    raise UsageError(
        f"--dir {directory}: no such directory; create the golden traces with --update"
    )


@app.command("golden")
def golden_command(
    scenarios: Annotated[list[Path], typer.Argument(help="scenario files")],
    directory: Annotated[
        Path, typer.Option("--dir", help="golden directory (<name>.parquet, tolerances.toml)")
    ] = Path("tests/golden"),
    duration: Annotated[
        float | None,
        typer.Option(
            "--duration",
            help="simulated time to run (s), a finite number of at least one control "
            "period; default: what the golden trace covers, or the whole scenario when "
            "there is none",
        ),
    ] = None,
    update: Annotated[
        bool, typer.Option("--update", help="(re)write the golden traces; prints what changed")
    ] = False,
) -> int:
    """One line per scenario, and a diff table for each that fails. Exit 0 when every
    scenario is within tolerance, 1 when any is beyond, its run failed or it has no
    golden trace yet (create it with --update), 2 when any is incompatible or
    unreadable or the command line is wrong (a missing --dir, a bad --duration), 130
    when interrupted. The options and every scenario are checked before anything runs,
    so a refused command leaves every golden trace as it was."""
    from lqpscen import api
    from lqpscen.control.result import RunOptions
    from lqpscen.control.run import run_scenario
    from lqpscen.errors import TraceError
    from lqpscen.trace.golden import golden_path, run_golden
    from lqpscen.trace.reader import Trace

    options.duration(duration)
    _check_directory(directory, update)
    checked = [(path, api.validate(path)) for path in scenarios]
    for _, scenario in checked:
        options.at_least_one_period(duration, scenario.controller.dt)

    worst = 0
    done = 0
    try:
        for path, scenario in checked:
            name = path.stem
            try:
                stored = _stored_duration(golden_path(directory, name))
            except TraceError as exc:
                if not update:  # an unreadable golden trace cannot be compared: exit 2
                    print(f"{name}: UNREADABLE golden trace: {exc}")
                    worst = 2
                    done += 1
                    continue
                stored = None  # --update replaces it
            t_run = duration if duration is not None else stored
            with tempfile.TemporaryDirectory(prefix="lqpscen-golden-") as tmp:
                out = run_scenario(
                    scenario,
                    Path(tmp) / name,
                    options=RunOptions(duration=t_run),
                    recording=False,
                    plots=False,
                )
                f = out.result.failure
                if f is not None and f.kind == "interrupted":
                    # a partial trace says nothing about the motion: neither compare
                    # nor store it
                    what = "not updated" if update else "not checked"
                    print(f"{name}: interrupted at t={f.time:.3f} s; golden trace {what}")
                    return 130
                if f is not None:
                    print(f"{name}: run {f.kind} at t={f.time:.3f} s: {f.message}")
                    worst = max(worst, 1)
                    if update:
                        print(f"{name}: not updated (the run failed)")
                        done += 1
                        continue
                trace = Trace.load(out.trace)
                result, text = run_golden(trace, directory, name, update=update)
            print(text)
            if result is not None:
                worst = max(worst, result.exit_code)
            done += 1
    except KeyboardInterrupt:
        print(f"golden: interrupted after {done} of {len(checked)} scenarios", file=sys.stderr)
        return 130
    return worst
