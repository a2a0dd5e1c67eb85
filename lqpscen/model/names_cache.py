"""A robot's names on disk, so that a warm ``validate`` builds no Pinocchio model.

:func:`lqpscen.model.names.robot_names` keeps here, per robot, what semantic
validation reads (:class:`lqpscen.spec.robot_names.RobotNames`): the actuated
joints, frames, bodies, merged position limits, the SRDF's states and the contact
points' answers (whether a body's contact points can be taken from its geometry).

Where: ``$XDG_CACHE_HOME/lqpscen/names/`` (``~/.cache/lqpscen/names/`` when
``XDG_CACHE_HOME`` is unset), one JSON file per key; ``LQPSCEN_NO_CACHE=1`` disables
it. The key is a SHA-256 of the URDF file's bytes, the base, the built-in profile's
name and its SRDF's bytes, the package roots (:attr:`Packages.key`), lqpscen's
version and the size and modification time of every module of ``lqpscen.model``
(so an edited profile or loader invalidates it). A file is written to a temporary
name and renamed (atomic); a file that cannot be read or parsed, or does not have
the expected fields, is ignored (and rewritten). The record also keeps the URDF's mesh
URIs (a function of its bytes), but the mesh files are not part of the key: they are
resolved again at every validation (:meth:`Packages.check_urdf`), so a missing one is
still reported.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from lqpscen.errors import ModelError
from lqpscen.model.packages import Packages, mesh_uris

#: bumped when the record's fields change
FORMAT = 2


def cache_dir() -> Path | None:
    """The names cache's directory, or None when ``LQPSCEN_NO_CACHE=1``."""
    if os.environ.get("LQPSCEN_NO_CACHE", "") == "1":
        return None
    base = os.environ.get("XDG_CACHE_HOME") or ""
    root = Path(base) if base and Path(base).is_absolute() else Path.home() / ".cache"
    return root / "lqpscen" / "names"


def _code_stamp() -> list[object]:
    here = Path(__file__).resolve().parent
    out: list[object] = []
    for p in sorted(here.rglob("*.py")):
        st = p.stat()
        out.append([str(p.relative_to(here)), st.st_size, st.st_mtime_ns])
    return out


def cache_key(
    urdf: Path, floating_base: bool, builtin: str | None, packages: Packages, srdf: Path | None
) -> str:
    """The record's key (hex SHA-256; see the module docstring)."""
    from lqpscen import __version__

    h = hashlib.sha256()
    h.update(urdf.read_bytes())
    meta = [FORMAT, __version__, floating_base, builtin, repr(packages.key), _code_stamp()]
    h.update(json.dumps(meta, default=str).encode())
    if srdf is not None and srdf.is_file():
        h.update(srdf.read_bytes())
    return h.hexdigest()


def read_record(path: Path) -> dict[str, Any] | None:
    """The record in ``path``, or None when it is missing, unreadable or malformed."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        return None

    def strings(value: object) -> bool:
        return isinstance(value, list) and all(isinstance(x, str) for x in value)

    try:
        srdf = data["srdf"]
        ok = (
            strings(data["joints"])
            and strings(data["frames"])
            and strings(data["bodies"])
            and isinstance(data["limits"], dict)
            and all(
                isinstance(v, list) and len(v) == 2 and all(isinstance(x, float) for x in v)
                for v in data["limits"].values()
            )
            and isinstance(data["meshes"], list)
            and all(isinstance(m, list) and len(m) == 3 and strings(m) for m in data["meshes"])
            and isinstance(data["contacts"], dict)
            and all(v is None or isinstance(v, str) for v in data["contacts"].values())
            and (
                srdf is None
                or isinstance(srdf, dict)
                and isinstance(srdf["file"], str)
                and isinstance(srdf["states"], dict)
                and all(isinstance(v, dict) for v in srdf["states"].values())
            )
        )
    except (KeyError, TypeError):
        return None
    return data if ok else None


def write_record(path: Path, record: dict[str, Any]) -> None:
    """Write ``record`` to ``path`` atomically; a cache that cannot be written is skipped."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".json")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                json.dump(record, f)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    except OSError:
        pass


class CachedSrdf:
    """The SRDF's named states as recorded (what ``Srdf.states`` / ``posture`` answer)."""

    def __init__(self, states: dict[str, dict[str, float]], file: str) -> None:
        self.states = states
        self._file = file

    def posture(self, state: str, joints: tuple[str, ...] | list[str]) -> dict[str, float]:
        if state not in self.states:
            from lqpscen.errors import unknown_name

            valid = ", ".join(self.states) or "none"
            raise ModelError(
                f"{unknown_name('SRDF state', state, self.states)} in {self._file}; valid: {valid}"
            )
        known = set(joints)
        return {j: q for j, q in self.states[state].items() if j in known}


class CachedModel:
    """What validation reads of a robot beyond its names (``RobotNames.robot``):
    ``profile``, ``srdf`` and :meth:`contact_points`' success or error. A body not in
    the record is answered by the real model (built by ``load`` when needed) and
    added to the record."""

    def __init__(
        self,
        record: dict[str, Any],
        path: Path | None,
        builtin: str | None,
        load: Callable[[], Any],
        robot: Any = None,
    ) -> None:
        self._record = record
        self._path = path
        self._load = load
        self._robot = robot
        self.profile: Any = None
        if builtin is not None:
            from lqpscen.model.profiles import robot_profile

            self.profile = robot_profile(builtin)
        srdf = record["srdf"]
        self.srdf: CachedSrdf | None = (
            None if srdf is None else CachedSrdf(srdf["states"], srdf["file"])
        )

    def contact_points(self, body: str) -> None:
        """Raise :class:`ModelError` as the model's ``contact_points(body)`` does."""
        contacts: dict[str, str | None] = self._record["contacts"]
        if body not in contacts:
            if self._robot is None:
                self._robot = self._load()
            try:
                self._robot.contact_points(body)
                contacts[body] = None
            except ModelError as exc:
                contacts[body] = str(exc)
            if self._path is not None:
                write_record(self._path, self._record)
        problem = contacts[body]
        if problem is not None:
            raise ModelError(problem)


def record_of(robot: Any) -> dict[str, Any]:
    """A fresh record of ``robot`` (an :class:`lqpscen.model.Robot`; no contact answers
    yet); ``meshes`` are its URDF's mesh URIs (:func:`mesh_uris`), which a hit resolves
    again without parsing the URDF."""
    lim = robot.limits
    srdf = robot.srdf
    joints = list(robot.joint_names)
    return {
        "format": FORMAT,
        "joints": joints,
        "frames": sorted(robot.frame_names),
        "bodies": sorted(robot.body_names),
        "limits": {
            n: [float(lo), float(hi)]
            for n, lo, hi in zip(lim.names, lim.q_min, lim.q_max, strict=True)
        },
        "meshes": [list(m) for m in mesh_uris(robot.urdf_path)],
        "contacts": {},
        "srdf": None
        if srdf is None
        else {
            "file": srdf.path.name,
            "states": {name: srdf.posture(name, joints) for name in srdf.states},
        },
    }
