"""What the program hands the controller and the loop at each control step: one
immutable :class:`StepCommand`.

The controller reads its levels, contacts and closures; the loop executes its
simulator actions, checks the contacts that must carry load, and records its tasks.
Nothing in it is shared or mutated afterwards: the program builds a new one every step.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from lqpscen.constraints.closure import ClosureState
from lqpscen.constraints.contacts import ContactState
from lqpscen.spec.models import Push
from lqpscen.tasks import ContactCommand, TaskTerm

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SimAction:
    """What the simulator must do for a fired event (the program cannot reach it; the
    loop executes these): ``kind`` 'grasp' — attach ``object`` to the robot link that
    carries frame ``frame``, with ball joints at ``points`` (world, m) or a weld when
    ``points`` is None —, 'release' — detach ``object`` — or 'push' — apply the external
    wrench ``push`` (named ``object``) to the link that carries frame ``frame``, from
    ``time`` (s) on (:mod:`lqpscen.sim.push`)."""

    kind: str
    object: str
    frame: str = ""
    points: tuple[tuple[float, float, float], ...] | None = None
    push: Push | None = None
    time: float = 0.0


@dataclass(frozen=True)
class FiredEvent:
    """An event that fired: when, its label, a text per action applied, and what the
    simulator must do for it (grasps, releases and pushes, in order)."""

    time: float
    name: str
    actions: tuple[str, ...]
    sim_actions: tuple[SimAction, ...] = ()


class TaskStatus(NamedTuple):
    """A task at one step: its ``level``, its ``weight`` (0 while inactive) and its
    evaluated ``term`` (``None`` when inactive, i.e. not evaluated). A named tuple: the
    program makes one per task per step."""

    level: int
    weight: float
    term: TaskTerm | None


@dataclass(frozen=True)
class StepCommand:
    """The program's answer for the control step at ``time`` (s).

    ``levels``: the QP levels, each a tuple of (task term, weight) — one level in
    weighted mode; ``level_names``: the task names of each level, in the same order;
    ``tasks``: every task's status by name, in the program's order (the trace);
    ``contacts``: every contact's command; ``closures``: every grasp's closure state
    (held or not, and the hand-frame offset of the held point fixed at the grasp);
    ``events``: the events that fired at this step, with their simulator actions."""

    time: float
    levels: tuple[tuple[tuple[TaskTerm, float], ...], ...]
    level_names: tuple[tuple[str, ...], ...]
    tasks: Mapping[str, TaskStatus]
    contacts: Mapping[str, ContactCommand]
    closures: Mapping[str, ClosureState]
    events: tuple[FiredEvent, ...] = ()

    @property
    def contact_states(self) -> dict[str, ContactState]:
        """The contacts as the controller takes them (activation and force weight)."""
        return {n: ContactState(c.active, c.weight) for n, c in self.contacts.items()}

    @property
    def sim_actions(self) -> tuple[SimAction, ...]:
        """The simulator actions of the fired events, in order."""
        return tuple(a for ev in self.events for a in ev.sim_actions)
