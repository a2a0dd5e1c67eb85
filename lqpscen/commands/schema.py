"""``lqpscen schema [--out DIR] [--docs DIR] [--check]``: write or check the generated
parts of the language — the scenario JSON Schema and the reference of the task kinds."""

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
    docs: Annotated[
        Path, typer.Option("--docs", help="directory of the generated language docs")
    ] = Path("docs"),
    check: Annotated[
        bool,
        typer.Option("--check", help="exit 1 if a file on disk differs from the models"),
    ] = False,
) -> int:
    """Write schemas/scenario.schema.json and docs/kinds.md from the language (or --check)."""
    from lqpscen.spec.reference import KINDS_FILE, kinds_markdown
    from lqpscen.spec.schema import SCHEMA_FILE, schema_text

    files = [(out / SCHEMA_FILE, schema_text()), (docs / KINDS_FILE, kinds_markdown())]
    if check:
        code = EXIT_OK
        for target, text in files:
            try:
                current = target.read_text(encoding="utf-8")
            except OSError:
                typer.echo(f"{target}: missing; run 'lqpscen schema' to write it", err=True)
                code = EXIT_FAILURE
                continue
            if current != text:
                typer.echo(f"{target}: stale; run 'lqpscen schema' and commit the result", err=True)
                code = EXIT_FAILURE
            else:
                typer.echo(f"{target}: up to date")
        return code
    from lqpscen.trace.durable import write_bytes_atomically

    for target, text in files:
        write_bytes_atomically(target, text.encode("utf-8"))  # an editor never reads half
        typer.echo(f"wrote {target}")
    return EXIT_OK
