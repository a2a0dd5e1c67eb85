"""The names a scenario may refer to on its robot, from :class:`lqpscen.model.Robot`.

Semantic validation needs joint, frame and body names, the merged position
limits (URDF, then the built-in profile) and whether a body's contact points
can be taken from its collision geometry — not the dynamics. The Robot builds
the Pinocchio model only (no meshes: collision shapes are read from the URDF
XML), so this stays fast; it is cached per URDF within the process. DART is
never imported here.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lqpscen.errors import ModelError

#: Built-in models: name → icub-models model name.
BUILTIN_MODELS: dict[str, str] = {"icub": "iCubGazeboV2_5"}


@dataclass(frozen=True)
class RobotNames:
    """Names on a robot model.

    ``joints``: actuated joints in model order; ``frames``: every Pinocchio frame
    (links, joints, sensor frames); ``bodies``: links; ``limits``: joint → (lower,
    upper) position limits of the model and its built-in profile (rad); ``robot``:
    the :class:`lqpscen.model.Robot` they come from."""

    urdf: str
    joints: tuple[str, ...]
    frames: frozenset[str]
    bodies: frozenset[str]
    limits: dict[str, tuple[float, float]]
    robot: Any

    def contact_problem(self, body: str) -> str | None:
        """Why ``body``'s contact points cannot come from its collision geometry, or None."""
        try:
            self.robot.contact_points(body)
        except ModelError as exc:
            return str(exc)
        return None


def builtin_urdf(name: str) -> str:
    """Path of a built-in model's URDF."""
    from lqpscen.model import icub_urdf_path

    if name != "icub":  # the language's Literal allows only 'icub'; kept for new models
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
