"""Loading the modules that register the language's extensions (task kinds, robot
profiles): the built-in ones by package name, then every entry point of a group, the
way plugins are found (:mod:`lqpscen.spec.kinds`, :mod:`lqpscen.spec.robots`)."""

from __future__ import annotations

import importlib
from collections.abc import Iterable

from lqpscen.errors import LqpscenError


def import_plugins(builtin: Iterable[str], group: str) -> None:
    """Import the ``builtin`` modules, then load every entry point of ``group``; a
    plugin that fails to load is an error naming it."""
    for name in builtin:
        importlib.import_module(name)
    from importlib.metadata import entry_points

    for ep in entry_points(group=group):
        try:
            ep.load()
        except Exception as exc:  # a broken plugin must say which one it is
            raise LqpscenError(
                f"entry point '{ep.name}' ({ep.value}) of group '{group}' failed to load: {exc}"
            ) from exc
