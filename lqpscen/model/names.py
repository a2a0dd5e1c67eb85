"""Load the names a scenario may refer to (:class:`lqpscen.spec.robot_names.RobotNames`)
from a robot model.

The :class:`Robot` builds the Pinocchio model only (no meshes: collision shapes
are read from the URDF XML), so this stays fast; it is cached per URDF within the
process. DART is never imported here.
"""

from __future__ import annotations

import functools
from pathlib import Path

from lqpscen.errors import ModelError
from lqpscen.spec.robot_names import RobotNames

#: Built-in models: name → icub-models model name.
BUILTIN_MODELS: dict[str, str] = {"icub": "iCubGazeboV2_5"}


def builtin_urdf(name: str) -> str:
    """Path of a built-in model's URDF."""
    from lqpscen.model import icub_urdf_path

    if name not in BUILTIN_MODELS:
        raise ModelError(f"unknown built-in model '{name}' (valid: {', '.join(BUILTIN_MODELS)})")
    return str(icub_urdf_path())


@functools.lru_cache(maxsize=8)
def robot_names(urdf: str, floating_base: bool = True, builtin: str | None = None) -> RobotNames:
    """Load the names of the robot in ``urdf`` (cached); raises ModelError."""
    from lqpscen.model import Robot

    path = Path(urdf)
    if not path.is_file():
        raise ModelError(f"URDF not found: {urdf}")
    if builtin == "icub":
        robot = Robot.icub(floating_base=floating_base)
    else:
        robot = Robot.from_urdf(path, floating_base=floating_base)
    lim = robot.limits
    limits = {
        n: (float(lo), float(hi)) for n, lo, hi in zip(lim.names, lim.q_min, lim.q_max, strict=True)
    }
    return RobotNames(
        urdf=str(path),
        joints=tuple(robot.joint_names),
        frames=frozenset(robot.frame_names),
        bodies=frozenset(robot.body_names),
        limits=limits,
        robot=robot,
    )
