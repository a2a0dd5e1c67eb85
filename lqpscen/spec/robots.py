"""The registry of built-in robot models: the names ``robot.model`` accepts.

A built-in model is a *robot profile* (:mod:`lqpscen.model.profiles`): a URDF found
in an installed package, its SRDF, realistic limits where the URDF has placeholders,
its feet. The language only needs each profile's name and one-line summary — they
make the ``Literal`` of ``robot.model``, its JSON Schema enum and its did-you-mean —
so the language keeps this registry, and the profiles register into it when their
package is imported, the way task kinds do (:mod:`lqpscen.spec.kinds`): the built-in
profiles live in :data:`BUILTIN_ROBOT_PACKAGE`, imported by name on first use, and an
installed package may add profiles through the entry-point group ``lqpscen.robots``.
No module of the language imports a profile in code.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from lqpscen.errors import LqpscenError, ModelError, unknown_name
from lqpscen.spec.plugins import import_plugins

#: The package whose import registers the built-in robot profiles.
BUILTIN_ROBOT_PACKAGE = "lqpscen.model.profiles"
#: Entry-point group through which other packages add robot profiles.
ROBOT_ENTRY_POINT_GROUP = "lqpscen.robots"
#: The model used when a scenario names neither ``robot.model`` nor ``robot.urdf``.
DEFAULT_ROBOT_MODEL = "icub"


@dataclass(frozen=True)
class RobotModel:
    """A built-in robot model: ``name`` (the value of ``robot.model``), a one-line
    ``summary`` (schema and docs) and its ``profile``
    (:class:`lqpscen.model.profiles.RobotProfile`)."""

    name: str
    summary: str
    profile: Any


_MODELS: dict[str, RobotModel] = {}
_lock = threading.RLock()
_loaded = False


def register_robot_model(model: RobotModel) -> RobotModel:
    """Add ``model`` to the registry (once per name); returns it."""
    with _lock:
        old = _MODELS.get(model.name)
        if old is not None and old is not model:
            raise LqpscenError(f"robot model '{model.name}' is registered twice")
        _MODELS[model.name] = model
    return model


def _load() -> None:
    global _loaded
    with _lock:
        if _loaded:
            return
        _loaded = True
        import_plugins([BUILTIN_ROBOT_PACKAGE], ROBOT_ENTRY_POINT_GROUP)


def robot_models() -> Mapping[str, RobotModel]:
    """Every registered model by name (the built-in ones first, in registration order)."""
    _load()
    return dict(_MODELS)


def robot_model(name: str) -> RobotModel:
    """The model called ``name``; an unknown one is a ModelError listing the valid ones."""
    models = robot_models()
    if name not in models:
        raise ModelError(f"{unknown_name('robot model', name, models)}; valid: {', '.join(models)}")
    return models[name]
