"""The simulator interface the control loop talks to.

Everything crossing this boundary is in the controller's conventions: robot states in
Pinocchio coordinates (:class:`lqpscen.model.state.State`), quaternions ``x y z w``,
points and forces in world coordinates, SI units.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from lqpscen.model.state import State
from lqpscen.sim.push import ExternalWrench
from lqpscen.sim.world import ContactSet

Vector = NDArray[np.float64]


@runtime_checkable
class Simulator(Protocol):
    """A physics simulation of one robot and its world, advanced by the control loop only."""

    @property
    def time(self) -> float:
        """Simulated time (s) since the last :meth:`reset`."""
        ...

    @property
    def time_step(self) -> float:
        """Integration step (s); :meth:`step` advances by whole multiples of it."""
        ...

    def reset(self, state: State) -> None:
        """Restart at time 0: the robot at ``state``, objects at their initial poses and at
        rest, torques zero, every grasp released, no push."""
        ...

    def set_torques(self, tau: Vector) -> None:
        """Joint torques (N·m, one per actuated joint, the controller's joint order), held
        constant by every following :meth:`step` until changed."""
        ...

    def step(self, n: int = 1) -> None:
        """Advance ``n`` integration steps (the control loop passes control period / step)."""
        ...

    def state(self) -> State:
        """The robot's current state in Pinocchio coordinates."""
        ...

    def contacts(self) -> ContactSet:
        """The contact points of the last step: robot–ground, robot–object, object–ground
        and object–object, one sample per simulator contact point, as arrays
        (:class:`~lqpscen.sim.world.ContactSet`, also a sequence of samples)."""
        ...

    def object_pose(self, name: str) -> tuple[Vector, Vector]:
        """(position (m, world, 3), quaternion x y z w (4)) of a world object's centre."""
        ...

    def object_velocity(self, name: str) -> Vector:
        """(6,) velocity of a world object in Pinocchio's free-flyer convention: linear
        velocity of its centre then angular velocity, both in the object's own frame."""
        ...

    def grasp(
        self, robot_body: str, object_name: str, points: Sequence[Vector] | None = None
    ) -> None:
        """Attach ``object_name`` to the robot link ``robot_body`` where they are now.

        Without ``points``: a weld (6 constraints, relative pose frozen). With ``points``
        (world coordinates, m): one ball joint per point (3 constraints each), matching
        the controller's point loop closures (paper eq. 8)."""
        ...

    def release(self, object_name: str) -> None:
        """Remove every attachment of ``object_name`` to the robot."""
        ...

    def push(self, wrench: ExternalWrench) -> None:
        """Apply ``wrench`` to its robot link at every integration step whose midpoint
        lies in ``[wrench.start, wrench.end)`` (:mod:`lqpscen.sim.push`); several
        wrenches on one link add up."""
        ...

    def close(self) -> None:
        """Free the simulator's resources; the instance is unusable afterwards."""
        ...
