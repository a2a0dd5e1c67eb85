"""The console entry point and the package imports a run pays for (docs/performance.md,
"The whole run")."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _python(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60
    )


def test_entry_returns_mains_code_raises_the_young_threshold_and_freezes() -> None:
    # in a process of its own: a frozen collector would stay frozen in the test session
    code = (
        "import gc, sys\n"
        "sys.argv = ['lqpscen', 'validate', 'scenarios/no-such-file.toml']\n"
        "from lqpscen.cli import YOUNG_GENERATION_THRESHOLD, entry\n"
        "before = gc.get_freeze_count()\n"
        "default = gc.get_threshold()\n"
        "code = entry()\n"
        "print(code, before, gc.get_freeze_count() > before,"
        " gc.get_threshold() == (YOUNG_GENERATION_THRESHOLD, *default[1:]),"
        " default[0] < YOUNG_GENERATION_THRESHOLD)\n"
    )
    proc = _python(code)
    assert proc.returncode == 0, proc.stderr
    exit_code, before, frozen, raised, larger = proc.stdout.splitlines()[-1].split()
    assert exit_code != "0"  # main's code for a missing file, handed back as is
    assert before == "0"
    assert frozen == "True"
    # the young generation's threshold is raised for the command, the older ones kept
    assert raised == "True" and larger == "True"


def test_trace_submodules_import_without_the_rest_of_the_package() -> None:
    code = (
        "import importlib, sys\n"
        "import lqpscen.trace.writer, lqpscen.trace.continuity\n"
        "print(sorted(m for m in ('lqpscen.trace.golden', 'lqpscen.trace.diff', 'rich')"
        " if m in sys.modules))\n"
        "import lqpscen.trace as t\n"
        "from lqpscen.trace import journal\n"
        "wrong = [n for n in t.__all__ if getattr(t, n) is not"
        " getattr(importlib.import_module('lqpscen.trace.' + t._WHERE[n]), n)]\n"
        "print(len(t.__all__), sorted(t._WHERE) == sorted(t.__all__), wrong, journal.__name__)\n"
    )
    proc = _python(code)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0] == "[]"  # a run's trace needs neither the golden checks nor the diff
    assert lines[1] == "23 True [] lqpscen.trace.journal"


def test_a_command_line_naming_a_command_imports_only_that_commands_module() -> None:
    code = (
        "import sys\n"
        "from lqpscen.cli import _register_commands, app, main\n"
        "rc = main(['validate', 'scenarios/stand.toml'])\n"
        "print(rc, sorted(m for m in sys.modules if m.startswith('lqpscen.commands.')),"
        " [c.name for c in app.registered_commands])\n"
        "_register_commands(['--help'])\n"
        "print(sorted((c.callback.__module__, c.name) for c in app.registered_commands))\n"
    )
    proc = _python(code)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[-2] == "0 ['lqpscen.commands.app', 'lqpscen.commands.validate'] ['validate']"
    # the convention it rests on: each command's module is named after the command
    registered = ast.literal_eval(lines[-1])
    assert {"validate", "run", "golden", "sweep", "version"} <= {n for _, n in registered}
    assert all(module == f"lqpscen.commands.{name}" for module, name in registered)


def test_a_mistyped_command_still_gets_every_command_as_suggestion() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "lqpscen", "valdate", "x.toml"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2
    assert "No such command 'valdate'. Did you mean 'validate'?" in proc.stderr
