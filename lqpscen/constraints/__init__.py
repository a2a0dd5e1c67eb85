"""The physical constraints of the LQP, one module per kind (paper eqs. 1–8),
each a :class:`ConstraintTerm` (:mod:`lqpscen.constraints.base`): eq. 1
(:mod:`.dynamics`), eq. 2 (:mod:`.torque_limits`), eqs. 3–4
(:mod:`.joint_limits`), eqs. 5–6 (:mod:`.contacts`), eq. 8 (:mod:`.closure`).

To add a constraint kind: write one module with a subclass of
:class:`ConstraintTerm` — ``declare`` its rows and force variables, ``fill``
them into the views it is given each step (``constants`` for parts that never
change), ``read`` its forces back — and pass an instance to
``Controller(..., terms=[...])``; nothing else changes. Registered as a kind
(:class:`lqpscen.spec.kinds.ConstraintKind`), a term is a ``[constraints.<name>]`` of
the language: ``com_support`` (:mod:`.com_support`), ``collision`` (:mod:`.collision`).
A contact is point forces (:mod:`.contacts`) or one wrench (:mod:`.wrench_contact`).
"""

from lqpscen.constraints.base import (
    NOTHING,
    ConstraintTerm,
    Declaration,
    Reading,
    Step,
    TermRows,
    Workspace,
    tighten,
)
from lqpscen.constraints.closure import (
    ClosureRows,
    ClosureSpec,
    ClosureState,
    ClosureTerm,
    LoopClosure,
)
from lqpscen.constraints.contacts import (
    ContactRows,
    ContactSpec,
    ContactState,
    ContactTerm,
    PointContact,
    friction_pyramid,
)
from lqpscen.constraints.context import ConstraintContext
from lqpscen.constraints.dynamics import DynamicsTerm, EquationOfMotion, TorqueMap
from lqpscen.constraints.joint_limits import (
    AccelerationError,
    Bounds,
    JointLimitTerm,
    JointPositionLimits,
    JointVelocityLimits,
    combine,
)
from lqpscen.constraints.torque_limits import InequalityRows, TorqueBounds, TorqueLimitTerm

__all__ = [
    "NOTHING",
    "AccelerationError",
    "Bounds",
    "ClosureRows",
    "ClosureSpec",
    "ClosureState",
    "ClosureTerm",
    "ConstraintContext",
    "ConstraintTerm",
    "ContactRows",
    "ContactSpec",
    "ContactState",
    "ContactTerm",
    "Declaration",
    "DynamicsTerm",
    "EquationOfMotion",
    "InequalityRows",
    "JointLimitTerm",
    "JointPositionLimits",
    "JointVelocityLimits",
    "LoopClosure",
    "PointContact",
    "Reading",
    "Step",
    "TermRows",
    "TorqueBounds",
    "TorqueLimitTerm",
    "TorqueMap",
    "Workspace",
    "combine",
    "friction_pyramid",
    "tighten",
]
