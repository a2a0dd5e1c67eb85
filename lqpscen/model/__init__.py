"""The robot model: a URDF in Pinocchio, its state, limits and contact geometry."""

from lqpscen.model.geometry import ContactPointSet
from lqpscen.model.icub import ICUB_LIMITS, icub_urdf_path
from lqpscen.model.limits import JointLimits, LimitOverride
from lqpscen.model.robot import FrameKinematics, PointsKinematics, Robot
from lqpscen.model.state import State

__all__ = [
    "ICUB_LIMITS",
    "ContactPointSet",
    "FrameKinematics",
    "JointLimits",
    "PointsKinematics",
    "LimitOverride",
    "Robot",
    "State",
    "icub_urdf_path",
]
