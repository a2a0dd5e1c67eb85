"""Load the names a scenario may refer to (:class:`lqpscen.spec.robot_names.RobotNames`)
from a robot model.

The :class:`Robot` builds the Pinocchio model only (no meshes: collision shapes
are read from the URDF XML, and mesh files are only looked up), so this stays fast;
it is cached per URDF and package roots within the process, and on disk between
processes (:mod:`lqpscen.model.names_cache`: a warm validation imports no Pinocchio).
DART is never imported here.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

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
    from lqpscen.model import names_cache as nc

    path = Path(urdf)
    if not path.is_file():
        raise ModelError(f"URDF not found: {urdf}")

    def build() -> Any:
        from lqpscen.model.robot import Robot

        if builtin is not None:
            return Robot.builtin(builtin, floating_base=floating_base, packages=pk)
        return Robot.from_urdf(path, floating_base=floating_base, packages=pk)

    where = nc.cache_dir()
    file: Path | None = None
    record: dict[str, Any] | None = None
    robot: Any = None
    if where is not None:
        srdf = None
        if builtin is not None:
            from lqpscen.model.profiles import robot_profile

            getter = robot_profile(builtin).srdf
            srdf = getter() if getter is not None else None
        file = where / f"{nc.cache_key(path, floating_base, builtin, pk, srdf)}.json"
        record = nc.read_record(file)
        if record is not None:
            # the mesh files are no part of the key: resolved every time
            pk.check_urdf(path, [(m[0], m[1], m[2]) for m in record["meshes"]])
    if record is None:
        robot = build()
        record = nc.record_of(robot)
        if file is not None:
            nc.write_record(file, record)
    limits = {n: (float(v[0]), float(v[1])) for n, v in record["limits"].items()}
    return RobotNames(
        urdf=str(path),
        joints=tuple(record["joints"]),
        frames=frozenset(record["frames"]),
        bodies=frozenset(record["bodies"]),
        limits=limits,
        robot=nc.CachedModel(record, file, builtin, build, robot),
    )
