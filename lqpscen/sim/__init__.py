"""The simulator side: a :class:`Simulator` protocol, world values, and the DART backend.

``DartSimulator`` is imported lazily so that importing the protocol and the world
values does not load DART (validation and compilation never need it).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from lqpscen.lazy import lazy_exports
from lqpscen.sim.protocol import Simulator
from lqpscen.sim.world import (
    GROUND_NAME,
    Box,
    ContactSample,
    ContactSet,
    Cylinder,
    Shape,
    SimSettings,
    Sphere,
    WorldObject,
)

if TYPE_CHECKING:
    from lqpscen.sim.dartsim import DartSimulator

__all__ = [
    "GROUND_NAME",
    "Box",
    "ContactSample",
    "ContactSet",
    "Cylinder",
    "DartSimulator",
    "Shape",
    "SimSettings",
    "Simulator",
    "Sphere",
    "WorldObject",
]


__getattr__, __dir__ = lazy_exports(globals(), {"DartSimulator": "lqpscen.sim.dartsim"})
