"""``lqpscen diff A B``: compare two runs' traces channel by channel.

Exit codes: 0 within tolerance, 1 beyond, 2 when the inputs cannot be compared:
incompatible traces (the message on stderr says exactly what differs), a trace
that is missing, corrupt or truncated, or a bad tolerance file or option (a
tolerance is a finite number >= 0 everywhere: NaN would let any two traces pass).
So 1 always means "the motion changed", which is what CI scripts test for. Options
are checked before any trace is read or any file written.
Definitions: :mod:`lqpscen.trace.diff`.

Both runs' torque-continuity figures (:mod:`lqpscen.trace.continuity`) are printed
side by side after the tables (``--json``: under ``continuity``, ``a`` and ``b``); they
are for reading and never change the exit code.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from lqpscen.commands import options
from lqpscen.commands.app import app

if TYPE_CHECKING:
    from lqpscen.trace.diff import Tolerance


def _group_tolerances(specs: list[str]) -> dict[str, Tolerance]:
    """``tau=1e-3`` or ``tau=1e-3,1e-4`` (atol[,rtol]) → {group: Tolerance}."""
    from lqpscen.errors import TraceError, unknown_name
    from lqpscen.trace.columns import GROUPS
    from lqpscen.trace.diff import Tolerance

    out: dict[str, Tolerance] = {}
    for spec in specs:
        group, sep, values = spec.partition("=")
        group = group.strip()
        if not sep or not values:
            raise TraceError(
                f"--group-tol {spec!r}: expected GROUP=ATOL[,RTOL], e.g. tau=1e-3,1e-4"
            )
        if group not in GROUPS:
            raise TraceError(
                f"--group-tol {spec!r}: {unknown_name('channel group', group, GROUPS)}"
            )
        parts = values.split(",")
        try:
            nums = [float(p) if p.strip() else None for p in parts]
        except ValueError:
            raise TraceError(f"--group-tol {spec!r}: ATOL and RTOL must be numbers") from None
        if len(nums) > 2:
            raise TraceError(f"--group-tol {spec!r}: at most ATOL,RTOL")
        for name, num in zip(("ATOL", "RTOL"), nums, strict=False):
            options.tolerance(num, f"--group-tol {spec!r}: {name}")
        out[group] = Tolerance(nums[0], nums[1] if len(nums) == 2 else None)
    return out


@app.command("diff")
def diff_command(
    a: Annotated[Path, typer.Argument(help="Run directory or trace file (the new run).")],
    b: Annotated[Path, typer.Argument(help="Run directory or trace file (the reference).")],
    channels: Annotated[
        str,
        typer.Option(
            "--channels",
            "-c",
            help="Comma-separated groups (tau, q, v, base, com, zmp, forces, task, frame, "
            "object, contact, solver, all) or glob patterns over column names ('tau/l_*').",
        ),
    ] = "tau",
    atol: Annotated[
        float | None, typer.Option(help="Absolute tolerance for every channel (unit: its own).")
    ] = None,
    rtol: Annotated[
        float | None, typer.Option(help="Relative tolerance for every channel.")
    ] = None,
    group_tol: Annotated[
        list[str] | None,
        typer.Option("--group-tol", help="Per-group override GROUP=ATOL[,RTOL]; repeatable."),
    ] = None,
    tolerances: Annotated[
        Path | None,
        typer.Option(
            "--tolerances",
            help="Tolerance file (TOML: atol, rtol, tables groups.<group> and channels.<glob>).",
        ),
    ] = None,
    resample: Annotated[
        bool, typer.Option(help="Interpolate B onto A's times over the common interval.")
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the report as JSON.")] = False,
    top: Annotated[int, typer.Option(help="Channels shown in the table (0 = all).")] = 20,
    plot: Annotated[
        Path | None, typer.Option(help="Write a PNG overlaying the worst channels of A and B.")
    ] = None,
    recording: Annotated[
        Path | None, typer.Option(help="Write both runs into one rerun recording (.rrd).")
    ] = None,
) -> int:
    """Compare two runs' traces (torques by default); exit 0 within tolerance, 1 beyond, 2 incompatible."""
    from rich.console import Console

    from lqpscen import api
    from lqpscen.errors import TraceError
    from lqpscen.trace.continuity import continuity_of, side_by_side
    from lqpscen.trace.diff import DEFAULT_TOLERANCES, load_tolerances
    from lqpscen.trace.reader import Trace
    from lqpscen.trace.render import print_report

    options.tolerance(atol, "--atol")
    options.tolerance(rtol, "--rtol")
    options.count(top, "--top")
    try:
        groups = _group_tolerances(group_tol or [])
        tol = load_tolerances(tolerances) if tolerances is not None else DEFAULT_TOLERANCES
        tol = tol.overridden(atol=atol, rtol=rtol, groups=groups)
        ta, tb = Trace.load(a), Trace.load(b)
        report = api.diff(ta, tb, channels, tolerances=tol, resample=resample)
    except TraceError as exc:  # IncompatibleTracesError included
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if plot is not None:
        from lqpscen.viz.diffplot import write_diff_plot

        write_diff_plot(ta, tb, report, plot)
    if recording is not None:
        from lqpscen.viz.recording import write_diff_recording

        write_diff_recording(ta, tb, report, recording)
    # each run's own torque continuity, for reading only: it never changes the exit code
    ca, cb = continuity_of(ta), continuity_of(tb)
    if as_json:
        out = report.to_dict()
        out["continuity"] = {"a": ca.to_dict(), "b": cb.to_dict()}
        print(json.dumps(out, indent=2))
    else:
        # 80 columns (rich's default off a terminal) truncate channel names.
        console = Console() if sys.stdout.isatty() else Console(width=120)
        table = side_by_side([("A", ca), ("B", cb)]).splitlines()
        print_report(report, console, top, extra=table)
    return 0 if report.within else 1
