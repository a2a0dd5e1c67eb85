"""``package://`` URIs of robot descriptions, resolved in one place.

A stock ROS URDF names its meshes ``package://<name>/<rest>``. The controller's model,
the simulator and the recording all find them here, in this order (the first root
that holds the file wins):

1. the scenario's ``robot.packages`` (``name → the package's directory``, relative to
   the scenario file): the user's word is final, so a package named there is looked
   for nowhere else;
2. ``ROS_PACKAGE_PATH`` (``:``-separated): each entry is a package directory named
   ``<name>``, or a directory holding ``<name>/``;
3. ``AMENT_PREFIX_PATH`` (``:``-separated install prefixes): ``<prefix>/share/<name>``;
4. the robot-description distributions installed beside lqpscen
   (:data:`INSTALLED_DESCRIPTIONS`: icub-models, example-robot-data): their
   ``<prefix>/share/<name>``;
5. the URDF's own package: an ancestor directory of the URDF named ``<name>``, or
   holding ``<name>/``.

``file://`` URIs and plain paths are taken relative to the URDF's directory.
:meth:`Packages.check_urdf` resolves every mesh of a URDF at once, so that a missing
one is reported when the scenario is validated, never first when it runs.
"""

from __future__ import annotations

import csv
import functools
import os
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from lqpscen.errors import ModelError, did_you_mean

if TYPE_CHECKING:
    from importlib.metadata import Distribution

#: Installed distributions that ship robot descriptions under ``<prefix>/share``.
INSTALLED_DESCRIPTIONS: tuple[str, ...] = ("icub-models", "example-robot-data")


class PackageError(ModelError):
    """A ``package://`` URI (or a mesh path) of a URDF cannot be resolved.

    ``package`` is the package's name (``None`` for a plain path); ``explicit`` is
    whether the scenario's ``robot.packages`` names it (the error is then at that key);
    ``searched`` the roots looked in, in order."""

    def __init__(
        self,
        message: str,
        *,
        package: str | None = None,
        explicit: bool = False,
        searched: tuple[str, ...] = (),
    ) -> None:
        super().__init__(message)
        self.package = package
        self.explicit = explicit
        self.searched = searched


@dataclass(frozen=True)
class PackageRoot:
    """One place packages are looked for: ``path``, where it comes from (``origin``,
    e.g. ``ROS_PACKAGE_PATH``) and, for ``robot.packages``, the one package it is."""

    origin: str
    path: Path
    package: str | None = None

    def candidates(self, name: str) -> list[Path]:
        """The directories package ``name`` may be in, under this root."""
        if self.package is not None:
            return [self.path] if self.package == name else []
        out = [self.path / name]
        if self.path.name == name:
            out.append(self.path)
        return out

    def describe(self) -> str:
        what = f"{self.package} = " if self.package is not None else ""
        return f"{what}{self.path} ({self.origin})"


def _split_path(value: str | None) -> list[Path]:
    return [Path(p) for p in (value or "").split(os.pathsep) if p]


@functools.lru_cache(maxsize=1)
def installed_share_dirs() -> tuple[tuple[str, Path], ...]:
    """``(distribution, <prefix>/share)`` of each installed robot-description
    distribution of :data:`INSTALLED_DESCRIPTIONS` (read from its file list)."""
    from importlib.metadata import PackageNotFoundError, distribution

    out: list[tuple[str, Path]] = []
    for dist_name in INSTALLED_DESCRIPTIONS:
        try:
            dist = distribution(dist_name)
        except PackageNotFoundError:
            continue
        for parts in _installed_parts(dist):
            if "share" in parts:
                i = parts.index("share")
                share = Path(str(dist.locate_file(Path(*parts[: i + 1]))))
                if share.is_dir():
                    out.append((dist_name, share.resolve()))
                    break
    return tuple(out)


def _installed_parts(dist: Distribution) -> Iterator[tuple[str, ...]]:
    """The path parts of each file ``dist`` installed, in its list's order, read from the
    wheel's ``RECORD`` as text (its paths are ``/``-separated): ``dist.files`` makes a
    path object of each of a description's thousand files before the first is looked
    at. A distribution without a ``RECORD`` falls back to ``dist.files``."""
    text = dist.read_text("RECORD")
    if text is None:
        yield from (f.parts for f in dist.files or ())
        return
    for row in csv.reader(text.splitlines()):
        if row:
            yield tuple(row[0].split("/"))


def mesh_uris(urdf: Path) -> list[tuple[str, str, str]]:
    """``(link, "visual" | "collision", uri)`` of every mesh of the URDF, in order."""
    try:
        root = ET.parse(urdf).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ModelError(f"cannot read URDF '{urdf}': {exc}") from exc
    out = []
    for link in root.iter("link"):
        for part in ("visual", "collision"):
            for element in link.findall(part):
                mesh = element.find("geometry/mesh")
                if mesh is not None and mesh.get("filename"):
                    out.append((link.get("name", "?"), part, str(mesh.get("filename"))))
    return out


@dataclass(frozen=True)
class Packages:
    """Where ``package://`` URIs are looked for (see the module docstring for the order).

    ``explicit``: the scenario's ``robot.packages`` (name → directory, already made
    absolute); ``search``: directories searched like ``ROS_PACKAGE_PATH`` entries, before
    the environment's (a recording's ``--package-dir``); ``env``: the environment
    (default: ``os.environ`` when a root is looked up)."""

    explicit: Mapping[str, Path] = field(default_factory=dict)
    search: tuple[Path, ...] = ()
    env: Mapping[str, str] | None = None

    @classmethod
    def from_spec(cls, packages: Mapping[str, str], base_dir: Path | None) -> Packages:
        """From the scenario's ``robot.packages``: paths relative to ``base_dir`` (the
        scenario file's directory), ``~`` expanded, made absolute (DART reads a relative
        package directory as a URI's host and finds no mesh)."""
        explicit: dict[str, Path] = {}
        for name, d in packages.items():
            p = Path(d).expanduser()
            if not p.is_absolute() and base_dir is not None:
                p = base_dir / p
            explicit[name] = p.absolute()
        return cls(explicit)

    @property
    def key(self) -> tuple[object, ...]:
        """A hashable summary of every root (for caches)."""
        env = os.environ if self.env is None else self.env
        return (
            tuple(sorted((k, str(v)) for k, v in self.explicit.items())),
            tuple(map(str, self.search)),
            env.get("ROS_PACKAGE_PATH", ""),
            env.get("AMENT_PREFIX_PATH", ""),
        )

    def roots(self, urdf: Path | None = None) -> list[PackageRoot]:
        """Every root, in search order (the URDF's ancestors last, when ``urdf`` is given)."""
        env = os.environ if self.env is None else self.env
        out = [PackageRoot("robot.packages", p, name) for name, p in self.explicit.items()]
        out += [PackageRoot("package directory", p) for p in self.search]
        out += [
            PackageRoot("ROS_PACKAGE_PATH", p) for p in _split_path(env.get("ROS_PACKAGE_PATH"))
        ]
        out += [
            PackageRoot("AMENT_PREFIX_PATH", p / "share")
            for p in _split_path(env.get("AMENT_PREFIX_PATH"))
        ]
        out += [PackageRoot(f"installed {d}", share) for d, share in installed_share_dirs()]
        if urdf is not None:
            out += [
                PackageRoot("the URDF's ancestors", p) for p in Path(urdf).resolve().parent.parents
            ]
        return out

    def _roots_for(self, name: str, urdf: Path | None) -> list[PackageRoot]:
        if name in self.explicit:
            return [PackageRoot("robot.packages", self.explicit[name], name)]
        return [r for r in self.roots(urdf) if r.package is None]

    def check_explicit(self) -> None:
        """Every ``robot.packages`` entry must be a directory."""
        for name, p in self.explicit.items():
            if not p.is_dir():
                raise PackageError(
                    f"package '{name}': '{p}' is not a directory",
                    package=name,
                    explicit=True,
                    searched=(str(p),),
                )

    def package_dir(self, name: str, rest: str = "", urdf: Path | None = None) -> Path:
        """The directory of package ``name`` (the first root that holds it, and ``rest``
        under it when given); raises :class:`PackageError` listing the roots searched."""
        return self._package_dir(name, rest, urdf, self._roots_for(name, urdf))

    def _package_dir(
        self, name: str, rest: str, urdf: Path | None, roots: list[PackageRoot]
    ) -> Path:
        for root in roots:
            for d in root.candidates(name):
                if (d / rest).is_file() if rest else d.is_dir():
                    return d
        raise self._not_found(name, f"package://{name}/{rest}" if rest else None, roots, urdf)

    def _not_found(
        self, name: str, uri: str | None, roots: list[PackageRoot], urdf: Path | None
    ) -> PackageError:
        explicit = name in self.explicit
        searched = tuple(r.describe() for r in roots if r.origin != "the URDF's ancestors")
        if urdf is not None and not explicit:
            searched += (f"the ancestors of {Path(urdf).resolve().parent}",)
        what = f"'{uri}'" if uri is not None else f"package '{name}'"
        known = sorted(self.known_packages(urdf))
        hint = did_you_mean(name, known) if name not in known else ""
        if explicit:
            where = f"robot.packages.{name} = '{self.explicit[name]}' does not hold it"
        else:
            where = f"package '{name}'{hint} is not in any root searched: " + "; ".join(searched)
            where += f"; give its directory in robot.packages.{name}"
        return PackageError(
            f"{what} not found: {where}", package=name, explicit=explicit, searched=searched
        )

    def known_packages(self, urdf: Path | None = None) -> set[str]:
        """Names of the packages visible in the searched roots (for did-you-mean)."""
        names = set(self.explicit)
        for root in self.roots(None):
            if root.package is None and root.path.is_dir():
                try:
                    names.update(p.name for p in root.path.iterdir() if p.is_dir())
                except OSError:
                    continue
        return names

    def resolve(self, uri: str, urdf: Path) -> Path:
        """The file a mesh URI of ``urdf`` names; raises :class:`PackageError`."""
        return self._resolve(uri, urdf)[0]

    def _resolve(
        self, uri: str, urdf: Path, roots: dict[str, list[PackageRoot]] | None = None
    ) -> tuple[Path, str | None, Path | None]:
        """``(file, package name, package directory)`` of ``uri``; ``roots`` keeps each
        package's roots between the calls for the meshes of one URDF (they depend only
        on the package, the URDF and the environment)."""
        if uri.startswith("package://"):
            name, _, rest = uri[len("package://") :].partition("/")
            if roots is None:
                d = self.package_dir(name, rest, urdf)
            else:
                if name not in roots:
                    roots[name] = self._roots_for(name, urdf)
                d = self._package_dir(name, rest, urdf, roots[name])
            return d / rest, name, d
        path = Path(uri[len("file://") :] if uri.startswith("file://") else uri)
        if not path.is_absolute():
            path = Path(urdf).parent / path
        if not path.is_file():
            raise PackageError(f"'{uri}' not found: '{path}' is not a file")
        return path, None, None

    def check_urdf(
        self, urdf: Path, meshes: Iterable[tuple[str, str, str]] | None = None
    ) -> dict[str, Path]:
        """Resolve every mesh of ``urdf``: the directory of each package it uses (what
        DART's loader is given), or :class:`PackageError` for the first that fails,
        naming the link. ``meshes``: the URDF's :func:`mesh_uris` when the caller has
        them already (the names cache keeps them with the URDF's hash)."""
        self.check_explicit()
        dirs: dict[str, Path] = {}
        roots: dict[str, list[PackageRoot]] = {}
        for link, part, uri in mesh_uris(urdf) if meshes is None else meshes:
            try:
                _, name, d = self._resolve(uri, urdf, roots)
            except PackageError as exc:
                raise PackageError(
                    f"link '{link}': {part} mesh {exc}",
                    package=exc.package,
                    explicit=exc.explicit,
                    searched=exc.searched,
                ) from None
            if name is not None and d is not None:
                dirs.setdefault(name, d)
        return dirs

    def dirs(self, names: Iterable[str], urdf: Path | None = None) -> dict[str, Path]:
        """The directory of each package of ``names``."""
        return {n: self.package_dir(n, urdf=urdf) for n in names}
