"""``lqpscen golden SCENARIO... --dir DIR``: run scenarios and check them against
golden traces (``--update`` rewrites them, printing what changed)."""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path
from typing import Annotated

import typer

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
            help="simulated time to run (s); default: what the golden trace covers, "
            "or the whole scenario when there is none",
        ),
    ] = None,
    update: Annotated[
        bool, typer.Option("--update", help="(re)write the golden traces; prints what changed")
    ] = False,
) -> int:
    """One line per scenario, and a diff table for each that fails. Exit 0 when every
    scenario is within tolerance, 1 when any is beyond, 2 when any is incompatible or
    has no golden trace (create it with --update)."""
    from lqpscen import api
    from lqpscen.control.result import RunOptions
    from lqpscen.control.run import run_scenario
    from lqpscen.trace.golden import golden_path, run_golden
    from lqpscen.trace.reader import Trace

    if duration is not None and duration <= 0:
        print(f"error: --duration must be > 0 s, got {duration}", file=sys.stderr)
        return 2
    from lqpscen.errors import TraceError

    worst = 0
    for path in scenarios:
        scenario = api.validate(path)
        name = path.stem
        try:
            stored = _stored_duration(golden_path(directory, name))
        except TraceError as exc:
            if not update:  # an unreadable golden trace cannot be compared: exit 2
                print(f"{name}: UNREADABLE golden trace: {exc}")
                worst = 2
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
            if out.result.failure is not None:
                f = out.result.failure
                print(f"{name}: run {f.kind} at t={f.time:.3f} s: {f.message}")
                worst = max(worst, 1)
                if update:
                    print(f"{name}: not updated (the run failed)")
                    continue
            trace = Trace.load(out.trace)
            result, text = run_golden(trace, directory, name, update=update)
        print(text)
        if result is not None:
            worst = max(worst, result.exit_code)
    return worst
