"""The robot model: a URDF in Pinocchio, its state, limits and contact geometry."""

from lqpscen.model.geometry import ContactPointSet
from lqpscen.model.icub import ICUB_LIMITS, icub_urdf_path
from lqpscen.model.limits import JointLimits, LimitOverride
from lqpscen.model.robot import Robot
from lqpscen.model.state import State

__all__ = [
    "ICUB_LIMITS",
    "ContactPointSet",
    "JointLimits",
    "LimitOverride",
    "Robot",
    "State",
    "icub_urdf_path",
]
