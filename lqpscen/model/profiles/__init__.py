"""The built-in robot profiles (``robot.model``): ``icub``, ``talos``, ``g1``, ``panda``.

Importing this package registers each profile in the language's registry
(:mod:`lqpscen.spec.robots`), which makes ``robot.model``'s choices. To add a robot,
see ``docs/robots.md``: a module here with its :class:`RobotProfile`, one line below.
"""

from __future__ import annotations

from lqpscen.errors import ModelError
from lqpscen.model.profiles import g1, icub, panda, talos
from lqpscen.model.profiles.base import FootProfile, RobotProfile, Side, installed_file
from lqpscen.spec.robots import RobotModel, register_robot_model, robot_model

for _profile in (icub.PROFILE, talos.PROFILE, g1.PROFILE, panda.PROFILE):
    register_robot_model(RobotModel(_profile.name, _profile.summary, _profile))


def robot_profile(name: str) -> RobotProfile:
    """The registered profile ``name``; an unknown one is a ModelError listing the valid."""
    profile = robot_model(name).profile
    if not isinstance(profile, RobotProfile):
        raise ModelError(f"robot model '{name}' is registered without a RobotProfile")
    return profile


__all__ = ["FootProfile", "RobotProfile", "Side", "installed_file", "robot_profile"]
