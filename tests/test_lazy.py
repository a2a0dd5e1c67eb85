"""lqpscen.lazy: a package's names imported on first use (PEP 562)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from lqpscen.lazy import lazy_exports


def test_a_name_is_imported_on_first_use_and_kept() -> None:
    namespace: dict[str, object] = {"__name__": "pkg"}
    getattr_, dir_ = lazy_exports(namespace, {"sqrt": "math", "nothing": "math"})
    assert "sqrt" not in namespace and "sqrt" in dir_()
    import math

    assert getattr_("sqrt") is math.sqrt and namespace["sqrt"] is math.sqrt
    with pytest.raises(AttributeError, match="module 'pkg' has no attribute 'cosh'"):
        getattr_("cosh")  # in math, but not listed
    with pytest.raises(AttributeError, match="nothing"):
        getattr_("nothing")  # listed, but its module has no such name


def test_the_packages_import_none_of_their_heavy_modules() -> None:
    code = (
        "import sys, lqpscen.model, lqpscen.trace, lqpscen.sim\n"
        "heavy = ['pinocchio', 'dartpy', 'lqpscen.trace.golden', 'lqpscen.sim.dartsim']\n"
        "print([m for m in heavy if m in sys.modules])\n"
        "from lqpscen.trace import Trace; from lqpscen.sim import DartSimulator\n"
        "print(Trace.__module__, DartSimulator.__module__)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split("\n")
    assert out[0] == "[]"
    assert out[1] == "lqpscen.trace.reader lqpscen.sim.dartsim"
