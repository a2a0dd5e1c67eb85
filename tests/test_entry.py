"""The console entry point and the package imports a run pays for (docs/performance.md,
"The whole run")."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _python(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60
    )


def test_entry_returns_mains_code_and_freezes_the_collector() -> None:
    # in a process of its own: a frozen collector would stay frozen in the test session
    code = (
        "import gc, sys\n"
        "sys.argv = ['lqpscen', 'validate', 'scenarios/no-such-file.toml']\n"
        "from lqpscen.cli import entry\n"
        "before = gc.get_freeze_count()\n"
        "print(entry(), before, gc.get_freeze_count() > before)\n"
    )
    proc = _python(code)
    assert proc.returncode == 0, proc.stderr
    exit_code, before, frozen = proc.stdout.splitlines()[-1].split()
    assert exit_code != "0"  # main's code for a missing file, handed back as is
    assert before == "0"
    assert frozen == "True"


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
