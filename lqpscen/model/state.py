"""The robot's state: generalised positions and velocities in Pinocchio's convention."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass
class State:
    """Generalised position ``q`` (nq,) and velocity ``v`` (nv,), Pinocchio convention.

    With a free-flyer base: ``q = [p_world (m, 3), quaternion x y z w (4), joints (rad)]``
    and ``v = [linear velocity of the base origin in the base frame (m/s, 3),
    angular velocity in the base frame (rad/s, 3), joint rates (rad/s)]``.
    With a fixed base both are the joint vectors only.
    """

    q: NDArray[np.float64]
    v: NDArray[np.float64]

    def copy(self) -> State:
        return State(self.q.copy(), self.v.copy())
