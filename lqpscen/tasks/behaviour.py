"""Behaviours: things that drive several tasks and contacts over time.

A behaviour is what a task kind builds when one spec stands for a coordinated set of
tasks and contact switches — the walk (:mod:`lqpscen.walk.behaviour`: the CoM from ZMP
preview control, two swing-foot tasks, the feet's contacts and force shares) is one.
The compiler knows no particular behaviour; it only speaks this protocol (modelled on
mc_rtc's meta tasks and FSM states: configure, start, run, teardown):

- built by its kind's builder from the spec and the :class:`BuildContext`
  (configure); :attr:`Behaviour.task` is the task of its own slot — the one the
  scenario names, whose level, weight and stiffness the spec and events set —
  and :meth:`Behaviour.tasks` the further tasks it owns, named ``<behaviour>/<part>``;
- :meth:`Behaviour.start` when its slot becomes active (its timeline starts there),
  :meth:`Behaviour.stop` when it becomes inactive;
- :meth:`Behaviour.step` once per control step while active, after the robot's
  model is updated and the world observed: the weights of its own tasks at ``t``
  (``None``: inactive, not evaluated) and the commands of the contacts it drives.

Contact force weights: a contact's weight ``W`` multiplies the force regularisation
``αf ‖f‖²`` of its forces (eq. 12); ``W = 1`` is nominal, and a contact about to be
released is ramped to :data:`RELEASE_FORCE_WEIGHT`, which makes the QP move its load
elsewhere so that switching it off does not make the torques jump (§4.3).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from lqpscen.tasks.base import Task

FloatArray = NDArray[np.float64]

#: Force weight a contact is ramped to before it is deactivated (and from which an
#: activated one starts): αf·W on its forces makes the QP move the load elsewhere.
RELEASE_FORCE_WEIGHT = 1e4


@dataclass(frozen=True)
class Observation:
    """What the simulator measured at this control step that tasks, behaviours and
    event conditions read (the robot's own state is in the model).

    ``objects``: name → (position (3,) m, rotation (3, 3), linear velocity (3,) m/s,
    angular velocity (3,) rad/s), world axes; ``contact_fz``: contact name → total
    normal force the simulator applies on that contact's body (N)."""

    objects: Mapping[str, tuple[FloatArray, FloatArray, FloatArray, FloatArray]] = field(
        default_factory=dict
    )
    contact_fz: Mapping[str, float] = field(default_factory=dict)


class ContactCommand(NamedTuple):
    """A contact's state for one control step.

    ``active``: its points are held (eq. 5) and carry forces in their cones (eq. 6);
    ``weight``: its force weight W (see the module docstring); ``carries_load``: the
    scenario expects it to carry the robot's weight now — neither released nor being
    released — so the loop reads a contact that carries nothing as the robot tipping."""

    active: bool
    weight: float = 1.0
    carries_load: bool = True


class BehaviourTask(NamedTuple):
    """A task a behaviour owns besides its own slot's: its ``name``
    (``<behaviour>/<part>``), ``kind`` (the language's name of what it is, e.g.
    'frame'), the runtime ``task``, its priority ``level`` and nominal ``weight``."""

    name: str
    kind: str
    task: Task
    level: int
    weight: float


class BehaviourStep(NamedTuple):
    """A behaviour's answer for one control step: ``tasks`` — the weight of each task
    it owns at ``t`` by name (``None``: inactive, not evaluated) — and ``contacts`` —
    the commands of the contacts it drives, by contact name."""

    tasks: Mapping[str, float | None]
    contacts: Mapping[str, ContactCommand]


class Behaviour(ABC):
    """Base of the behaviours (see the module docstring for the protocol)."""

    #: the name of the behaviour's slot (the scenario's task name)
    name: str
    #: frames the behaviour moves, recorded in the trace (``frame/<f>`` columns)
    frames: tuple[str, ...] = ()

    @property
    @abstractmethod
    def task(self) -> Task:
        """The task of the behaviour's own slot (level, weight and stiffness from its spec
        and events)."""

    def tasks(self) -> Sequence[BehaviourTask]:
        """The further tasks the behaviour owns (none by default)."""
        return ()

    @abstractmethod
    def start(self, t: float) -> None:
        """The behaviour's slot becomes active at ``t`` (robot's model updated)."""

    def stop(self, t: float) -> None:  # noqa: B027 - optional hook, nothing to undo by default
        """The behaviour's slot becomes inactive at ``t``."""

    @abstractmethod
    def step(self, t: float, observation: Observation) -> BehaviourStep:
        """Advance to control time ``t`` (once per step while active)."""


__all__ = [
    "RELEASE_FORCE_WEIGHT",
    "Behaviour",
    "BehaviourStep",
    "BehaviourTask",
    "ContactCommand",
    "Observation",
]
