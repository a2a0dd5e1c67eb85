"""What a constraint kind's builder gets from the compiler: :class:`ConstraintContext`.

A constraint kind (:class:`lqpscen.spec.kinds.ConstraintKind`) turns a validated
``[constraints.<name>]`` spec into a :class:`~lqpscen.constraints.base.ConstraintTerm`
that the controller holds in every QP, beside the terms of the robot, its contacts and
its grasps."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from lqpscen.constraints.contacts import ContactSpec


@dataclass(frozen=True)
class ConstraintContext:
    """``robot`` the controller's model (updated at the initial state while the program
    is built); ``contacts`` the controller's contacts by name; ``dt`` the control
    period (s); ``horizon`` the joint limits' anticipation horizon (s, eq. 3);
    ``scenario`` the validated scenario (its world objects)."""

    robot: Any
    contacts: Mapping[str, ContactSpec]
    dt: float
    horizon: float
    scenario: Any
