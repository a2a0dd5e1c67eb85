"""The physical constraints of the LQP, one module per kind (paper eqs. 1–8)."""

from lqpscen.constraints.closure import ClosureRows, ClosureSpec, LoopClosure
from lqpscen.constraints.contacts import (
    ContactRows,
    ContactSpec,
    InactiveContact,
    PointContact,
    friction_pyramid,
)
from lqpscen.constraints.dynamics import EquationOfMotion, TorqueMap
from lqpscen.constraints.joint_limits import (
    Bounds,
    JointPositionLimits,
    JointVelocityLimits,
    combine,
)
from lqpscen.constraints.torque_limits import InequalityRows, TorqueBounds

__all__ = [
    "Bounds",
    "ClosureRows",
    "ClosureSpec",
    "ContactRows",
    "ContactSpec",
    "EquationOfMotion",
    "InactiveContact",
    "InequalityRows",
    "JointPositionLimits",
    "JointVelocityLimits",
    "LoopClosure",
    "PointContact",
    "TorqueBounds",
    "TorqueMap",
    "combine",
    "friction_pyramid",
]
