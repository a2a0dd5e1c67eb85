"""The program's runtime state of each task, contact and grasp (its own; nothing here is
shared with the controller or the loop, which read :class:`~lqpscen.compile.command.StepCommand`).

Weights, stiffnesses and force weights are :class:`~lqpscen.compile.schedule.ScalarSchedule`
values: a pure function of time and of the events fired so far.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lqpscen.compile.schedule import ScalarSchedule
from lqpscen.constraints.closure import ClosureSpec
from lqpscen.constraints.contacts import ContactSpec
from lqpscen.tasks import Behaviour, Task

FloatArray = NDArray[np.float64]


@dataclass
class TaskSlot:
    """One task of the program: its runtime object, level, schedules and state.

    ``kind`` is the language's kind; ``behaviour`` the behaviour whose own task this is
    (``None`` for a plain task); ``owner`` the behaviour that drives this task's weight
    and activation when it is one of a behaviour's further tasks."""

    name: str
    kind: str
    task: Task
    level: int
    weight: ScalarSchedule
    stiffness: ScalarSchedule
    active: bool
    nominal_weight: float
    frames: tuple[str, ...] = ()
    deactivate_at: float | None = None
    behaviour: Behaviour | None = None
    owner: Behaviour | None = None

    def is_active(self, t: float) -> bool:
        """Active at ``t``: a ramped deactivation completes at its end."""
        if self.deactivate_at is not None and t >= self.deactivate_at:
            self.active = False
            self.deactivate_at = None
        return self.active


@dataclass
class ContactSlot:
    """A contact's runtime state: the controller's spec (constant), activation and force
    weight schedule; ``body`` the URDF link the simulator reports its forces on."""

    name: str
    spec: ContactSpec
    body: str
    active: bool
    weight: ScalarSchedule
    deactivate_at: float | None = None

    def settle(self, t: float) -> None:
        """A ramped deactivation completes at its end."""
        if self.deactivate_at is not None and t >= self.deactivate_at:
            self.active, self.deactivate_at = False, None


@dataclass
class ClosureSlot:
    """A grasp of the scenario: the loop closure (eq. 8) between ``hand`` (a robot
    frame) and ``point`` (``object.point``, a frame of the object in the model).

    ``spec`` (constant) names the frames and ``dofs`` 3 (ball) or 6 (weld). While held,
    ``offset_a`` is the handle's position in the hand frame *at the instant of the
    grasp* (the hand is within the trigger's distance of the handle, not exactly on it:
    the closure keeps the points where they are, like the simulator's ball joint or
    weld, rather than snapping them together)."""

    name: str
    spec: ClosureSpec
    hand: str
    object: str
    point: str
    active: bool = False
    offset_a: FloatArray | None = None


def closure_name(hand: str, point: str) -> str:
    """The name of the closure of a grasp (trace columns ``closure/<name>/x|y|z``)."""
    return f"{hand}-{point}"
