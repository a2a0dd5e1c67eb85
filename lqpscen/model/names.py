"""Load the names a scenario may refer to (:class:`lqpscen.spec.robot_names.RobotNames`)
from a robot model.

The :class:`Robot` builds the Pinocchio model only (no meshes: collision shapes
are read from the URDF XML, and mesh files are only looked up), so this stays fast;
it is cached per URDF and package roots within the process. DART is never imported here.
"""

from __future__ import annotations

from pathlib import Path

from lqpscen.errors import ModelError
from lqpscen.model.packages import Packages
from lqpscen.spec.robot_names import RobotNames


def builtin_urdf(name: str) -> str:
    """Path of a built-in model's URDF (:mod:`lqpscen.model.profiles`)."""
    from lqpscen.model.profiles import robot_profile

    return str(robot_profile(name).urdf())


def robot_names(
    urdf: str,
    floating_base: bool = True,
    builtin: str | None = None,
    packages: Packages | None = None,
) -> RobotNames:
    """Load the names of the robot in ``urdf`` (cached); raises ModelError (a
    :class:`~lqpscen.model.packages.PackageError` for a mesh that cannot be found)."""
    pk = packages if packages is not None else Packages()
    key = (urdf, floating_base, builtin, pk.key)
    if key not in _CACHE:
        if len(_CACHE) >= _CACHE_SIZE:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = _load(urdf, floating_base, builtin, pk)
    return _CACHE[key]


_CACHE: dict[tuple[object, ...], RobotNames] = {}
_CACHE_SIZE = 8


def _load(urdf: str, floating_base: bool, builtin: str | None, pk: Packages) -> RobotNames:
    from lqpscen.model import Robot

    path = Path(urdf)
    if not path.is_file():
        raise ModelError(f"URDF not found: {urdf}")
    if builtin is not None:
        robot = Robot.builtin(builtin, floating_base=floating_base, packages=pk)
    else:
        robot = Robot.from_urdf(path, floating_base=floating_base, packages=pk)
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
