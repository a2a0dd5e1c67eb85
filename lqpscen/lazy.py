"""Names of a package imported on first use (PEP 562).

A package's ``__init__`` lists where each of its public names lives and gets the
module-level ``__getattr__`` and ``__dir__`` from :func:`lazy_exports`: importing the
package then imports none of those modules, and the first use of a name imports its
module and keeps the value in the package's namespace (later uses are plain lookups).
``lqpscen.model`` uses it so that a warm names cache needs no Pinocchio
(``docs/performance.md``), ``lqpscen.trace`` so that a run writing its trace does not
import the golden checks and the diff, ``lqpscen.sim`` so that the world values do not
load DART.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any


def lazy_exports(
    namespace: dict[str, Any], where: Mapping[str, str]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for the package whose ``globals()`` is ``namespace``;
    ``where`` maps each lazily imported name to the absolute name of its module. An
    unknown name is an ``AttributeError``, as for any module."""
    package = namespace["__name__"]

    def __getattr__(name: str) -> Any:
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(where))

    return __getattr__, __dir__
