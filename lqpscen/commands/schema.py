"""``lqpscen schema [--out DIR] [--check]``: write or check the scenario JSON Schema."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from lqpscen.commands.app import EXIT_FAILURE, EXIT_OK, app


@app.command("schema")
def schema_command(
    out: Annotated[Path, typer.Option("--out", help="directory of the schema files")] = Path(
        "schemas"
    ),
    check: Annotated[
        bool,
        typer.Option("--check", help="exit 1 if the file on disk differs from the models"),
    ] = False,
) -> int:
    """Write schemas/scenario.schema.json from the language's models (or --check it)."""
    from lqpscen.spec.schema import SCHEMA_FILE, schema_text

    target = out / SCHEMA_FILE
    text = schema_text()
    if check:
        try:
            current = target.read_text(encoding="utf-8")
        except OSError:
            typer.echo(f"{target}: missing; run 'lqpscen schema' to write it", err=True)
            return EXIT_FAILURE
        if current != text:
            typer.echo(f"{target}: stale; run 'lqpscen schema' and commit the result", err=True)
            return EXIT_FAILURE
        typer.echo(f"{target}: up to date")
        return EXIT_OK
    out.mkdir(parents=True, exist_ok=True)
    tmp = target.with_suffix(".json.tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(target)  # atomic: an editor never reads half a schema
    typer.echo(f"wrote {target}")
    return EXIT_OK
