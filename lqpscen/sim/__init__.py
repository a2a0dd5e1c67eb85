"""The simulator side: a :class:`Simulator` protocol, world values, and the DART backend.

``DartSimulator`` is imported lazily so that importing the protocol and the world
values does not load DART (validation and compilation never need it).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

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


def __getattr__(name: str) -> Any:
    if name == "DartSimulator":
        from lqpscen.sim.dartsim import DartSimulator

        return DartSimulator
    raise AttributeError(f"module 'lqpscen.sim' has no attribute '{name}'")
