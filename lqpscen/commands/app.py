"""The typer application every command registers on, and the exit codes they share.

Each command lives in its own module of this package, named after the command, and
registers itself on :data:`app` (``@app.command(...)``); :mod:`lqpscen.cli` imports
the one the command line names (all of them otherwise) and maps the library's
exceptions to exit codes in one place.
"""

from __future__ import annotations

import typer

app = typer.Typer(
    name="lqpscen",
    help="Scenario language and tool for whole-body LQP control of humanoid robots.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@app.callback()
def _root() -> None:
    """Scenario language and tool for whole-body LQP control of humanoid robots."""


#: Exit codes shared by every command (documented in the README).
EXIT_OK = 0
EXIT_FAILURE = 1  # invalid input, or a comparison beyond tolerance
EXIT_USAGE = 2  # bad command line, incompatible inputs
