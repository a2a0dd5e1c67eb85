"""The robot model: a URDF in Pinocchio, its state, limits and contact geometry.

The names are imported on first use (PEP 562), so that a module of this package that
needs no Pinocchio (:mod:`lqpscen.model.names` with a warm cache, ``docs/performance.md``)
does not import it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from lqpscen.lazy import lazy_exports

if TYPE_CHECKING:
    from lqpscen.model.geometry import ContactPointSet
    from lqpscen.model.limits import JointLimits, LimitOverride
    from lqpscen.model.packages import PackageError, Packages
    from lqpscen.model.profiles import RobotProfile, robot_profile
    from lqpscen.model.profiles.icub import ICUB_LIMITS, icub_urdf_path
    from lqpscen.model.robot import FrameKinematics, PointsKinematics, Robot
    from lqpscen.model.state import State

_WHERE = {
    "ContactPointSet": "lqpscen.model.geometry",
    "JointLimits": "lqpscen.model.limits",
    "LimitOverride": "lqpscen.model.limits",
    "PackageError": "lqpscen.model.packages",
    "Packages": "lqpscen.model.packages",
    "RobotProfile": "lqpscen.model.profiles",
    "robot_profile": "lqpscen.model.profiles",
    "ICUB_LIMITS": "lqpscen.model.profiles.icub",
    "icub_urdf_path": "lqpscen.model.profiles.icub",
    "FrameKinematics": "lqpscen.model.robot",
    "PointsKinematics": "lqpscen.model.robot",
    "Robot": "lqpscen.model.robot",
    "State": "lqpscen.model.state",
}


__getattr__, __dir__ = lazy_exports(globals(), _WHERE)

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
