"""The robot model: a URDF in Pinocchio, its state, limits and contact geometry."""

from lqpscen.model.geometry import ContactPointSet
from lqpscen.model.limits import JointLimits, LimitOverride
from lqpscen.model.packages import PackageError, Packages
from lqpscen.model.profiles import RobotProfile, robot_profile
from lqpscen.model.profiles.icub import ICUB_LIMITS, icub_urdf_path
from lqpscen.model.robot import FrameKinematics, PointsKinematics, Robot
from lqpscen.model.state import State

__all__ = [
    "ICUB_LIMITS",
    "ContactPointSet",
    "FrameKinematics",
    "JointLimits",
    "PointsKinematics",
    "LimitOverride",
    "PackageError",
    "Packages",
    "RobotProfile",
    "Robot",
    "State",
    "icub_urdf_path",
    "robot_profile",
]
