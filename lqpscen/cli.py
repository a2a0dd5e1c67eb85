"""The ``lqpscen`` command line: thin.

Each command lives in its own module under :mod:`lqpscen.commands` and registers
itself on :data:`lqpscen.commands.app.app`; this module only collects them and maps
the library's exceptions to exit codes in one place (:func:`main`).
"""

from __future__ import annotations

import gc
import importlib
import os
import pkgutil
import signal
import sys
from collections.abc import Sequence
from types import FrameType
from typing import Any

# Runs must be bit-identical on one machine: one BLAS/OpenMP thread, set before
# numpy (or anything linking BLAS) is imported by a command.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from lqpscen.commands.app import EXIT_FAILURE, EXIT_OK, EXIT_USAGE, app  # noqa: E402
from lqpscen.errors import LqpscenError, OutputError, UsageError  # noqa: E402

__all__ = ["EXIT_FAILURE", "EXIT_OK", "EXIT_USAGE", "app", "entry", "main"]


def _register_commands(args: Sequence[str] = ()) -> None:
    """Import the command modules, each registering its command on the app.

    When the command line starts with a command's name, only that command's module
    (``lqpscen.commands.<name>``, which registers ``<name>``) is imported: typer builds
    the command-line interface of every registered command on each call, and the
    others' modules and interfaces are start-up time a ``validate`` does not need
    (``docs/performance.md``, start-up). Anything else — no arguments, an option such
    as ``--help`` first, a mistyped name — registers every command, so that the help
    lists them all and an unknown name gets its suggestions."""
    import lqpscen.commands as commands

    names = sorted(info.name for info in pkgutil.iter_modules(commands.__path__))
    first = args[0] if args else ""
    if first in names:
        importlib.import_module(f"lqpscen.commands.{first}")
        if any(command.name == first for command in app.registered_commands):
            return
    for name in names:
        importlib.import_module(f"lqpscen.commands.{name}")


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit code (also used by tests)."""
    _register_commands(sys.argv[1:] if argv is None else argv)
    previous = _sigterm_as_interrupt()
    try:
        result = app(args=argv, standalone_mode=False)
    # an option or environment variable out of its range, or an unusable place to
    # write: like a bad command line, nothing was done
    except (UsageError, OutputError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except LqpscenError as exc:  # the library's errors carry their own message
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        return 130
    except Exception as exc:  # typer/click usage errors
        from typer._click.exceptions import ClickException, NoArgsIsHelpError
        from typer.exceptions import Exit

        if isinstance(exc, Exit):
            return int(exc.exit_code)
        if isinstance(exc, NoArgsIsHelpError):
            exc.show(file=sys.stderr)
            return EXIT_USAGE
        if isinstance(exc, ClickException):
            exc.show(file=sys.stderr)
            return EXIT_USAGE
        raise
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    return int(result or 0)


def entry() -> int:
    """The ``lqpscen`` command and ``python -m lqpscen``: :func:`main`, after which the
    process exits.

    The interpreter's shutdown runs the cyclic garbage collector over every object still
    alive — after a run, its program, models and simulator, about 90 000 objects —
    which took 0.15–0.8 s at the end of a run on a loaded machine (docs/performance.md,
    "The whole run"). Frozen objects are left out of those collections (their memory
    goes back with the process). Every file a command writes is closed by then (written through a
    temporary name and renamed), so no finalizer is waited for; the standard streams are
    flushed by the shutdown itself.

    Before the command, the collector's youngest generation is given a threshold of
    :data:`YOUNG_GENERATION_THRESHOLD` allocations instead of 700: a command's start-up
    (its modules, the language's models and validators) allocates tens of thousands of
    objects that live as long as the process, and the default threshold traversed them
    about a hundred times — 40–70 ms of a ``validate``'s 0.3 s (docs/performance.md,
    "Start-up"). Short-lived objects are freed by their reference counts as before; only
    cycles wait longer for their collection.
    """
    gc.set_threshold(YOUNG_GENERATION_THRESHOLD, *gc.get_threshold()[1:])
    code = main()
    gc.freeze()
    return code


#: The collector's threshold for its youngest generation in the ``lqpscen`` process
#: (allocations less deallocations of tracked objects between two collections; CPython's
#: default is 700): above what a ``validate`` allocates, so its start-up runs no collection.
YOUNG_GENERATION_THRESHOLD = 100_000


def _sigterm_as_interrupt() -> Any:
    """SIGTERM ends a command as Ctrl-C does (exit 130, outputs kept), not by the default
    kill (143); returns the previous handler, or None off the main thread."""

    def handler(signum: int, frame: FrameType | None) -> None:
        raise KeyboardInterrupt(signal.Signals(signum).name)

    try:
        return signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread: the caller's signals are its own
        return None
