"""``lqpscen validate FILE... [--json]``: schema and semantic checks of scenario files.

Prints ``path: ok`` or one ``path:line:col: message`` line per problem; exit 0
when every file is valid, 1 when any is not, 2 for usage errors (no files).
Never imports the simulator: only pydantic, the parsers and Pinocchio.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer

from lqpscen.commands.app import EXIT_FAILURE, EXIT_OK, app
from lqpscen.errors import Diagnostic, SpecError


def validate_files(files: list[str]) -> list[tuple[str, list[Diagnostic]]]:
    """(path, diagnostics) per file; an empty list means valid."""
    from lqpscen.api import validate

    results: list[tuple[str, list[Diagnostic]]] = []
    for f in files:
        try:
            validate(f)
        except SpecError as exc:
            results.append((f, exc.diagnostics))
        else:
            results.append((f, []))
    return results


@app.command("validate")
def validate_command(
    files: Annotated[list[Path], typer.Argument(help="scenario files (.toml, .yaml, .yml)")],
    as_json: Annotated[bool, typer.Option("--json", help="print a machine-readable list")] = False,
) -> int:
    """Check scenario files: syntax, types, names against the robot, times, events."""
    results = validate_files([str(f) for f in files])
    if as_json:
        out: list[dict[str, Any]] = [
            {
                "path": path,
                "valid": not diags,
                "errors": [
                    {"line": d.line, "col": d.col, "key": d.key, "message": d.message}
                    for d in diags
                ],
            }
            for path, diags in results
        ]
        typer.echo(json.dumps(out, indent=2, ensure_ascii=False))
    else:
        for path, diags in results:
            if not diags:
                typer.echo(f"{path}: ok")
            for d in diags:
                typer.echo(str(d))
    return EXIT_FAILURE if any(diags for _, diags in results) else EXIT_OK
