"""What a kind's builder gets from the compiler: :class:`BuildContext`.

A builder (``TaskKind.build`` in :mod:`lqpscen.spec.kinds`) turns a validated spec into a
runtime task or behaviour. It reads the robot's model — updated at the scenario's
initial state while the program is built, at the current state when an event
retargets — and resolves the names a reference may follow (robot frames, world
objects, object points) through ``point`` and ``rotation``, which read what the
simulator measured at the current step.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from lqpscen.model import ContactPointSet, Robot, State

FloatArray = NDArray[np.float64]
#: A point name ('l_hand', 'box', 'box.left_handle') → (position (3,) m, velocity (3,) m/s), now.
PointResolver = Callable[[str], tuple[FloatArray, FloatArray]]
#: A frame or object name → (rotation (3, 3), angular velocity (3,) rad/s), now.
RotationResolver = Callable[[str], tuple[FloatArray, FloatArray]]


@dataclass(frozen=True)
class BuildContext:
    """The compile-time surroundings of a task.

    ``robot``: the controller's model (updated at the state builders see);
    ``initial_state``: the scenario's state at t = 0; ``dt``: the control period (s);
    ``point`` / ``rotation``: resolvers of named points and orientations (world axes);
    ``contacts``: the scenario's contacts by name, as the controller's point sets (the
    frame their points are fixed in, and the points in it, m);
    ``continue_reference``: True when an event retargets a task that was active before
    it — a trajectory with ``start = "reference"`` then starts from the state of the
    reference it replaces (:func:`lqpscen.tasks.targets.vector_reference`'s
    ``previous``), not from the measured value."""

    robot: Robot
    initial_state: State
    dt: float
    point: PointResolver
    rotation: RotationResolver
    contacts: Mapping[str, ContactPointSet]
    continue_reference: bool = False
