"""``lqpscen.maths`` is the bottom layer of the package: it imports NumPy and
``lqpscen.errors`` only, so that every stage may use it without an import cycle."""

from __future__ import annotations

import ast
from pathlib import Path

import lqpscen.maths

# the standard library's pure functions (zlib: the seeding streams' name hash) and numpy
ALLOWED = {"__future__", "math", "zlib", "numpy", "numpy.typing", "lqpscen.errors"}


def test_maths_imports_numpy_and_errors_only() -> None:
    root = Path(lqpscen.maths.__file__).parent
    modules = sorted(root.glob("*.py"))
    assert len(modules) >= 3
    for path in modules:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                assert node.level == 0, f"{path.name}: relative import"
                names = [str(node.module)]
            else:
                continue
            for name in names:
                assert name in ALLOWED or name.startswith("lqpscen.maths."), f"{path.name}: {name}"
