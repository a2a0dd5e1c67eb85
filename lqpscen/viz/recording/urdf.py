"""The robot's looks from its URDF: every link's ``<visual>`` elements, meshes found on disk.

The URDF is parsed here (ElementTree) rather than through ``rr.log_file_from_path``,
which resolves ``package://`` only through ``ROS_PACKAGE_PATH``, and rather than
Pinocchio's geometry loader, which builds collision structures for every mesh
(2.6 s for the iCub) that a recording does not need. ``package://<pkg>/<rest>`` is
resolved by :class:`lqpscen.model.packages.Packages`, as the controller and the
simulator resolve it: the packages given by name (``packages``), then the given
package directories (each named ``<pkg>`` or holding ``<pkg>/``), ``ROS_PACKAGE_PATH``,
``AMENT_PREFIX_PATH``, the installed robot descriptions and the URDF's ancestors.
Malformed numeric attributes fall back to URDF's defaults: a recording draws what it can.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from lqpscen.errors import ModelError
from lqpscen.maths.rotations import rpy_to_matrix
from lqpscen.model.packages import Packages


@dataclass(frozen=True)
class Visual:
    """One ``<visual>`` of a link: pose in the link frame, and a mesh file or a primitive."""

    link: str
    origin: NDArray[np.float64]  # 4×4 homogeneous transform, link frame → visual frame
    mesh: Path | None
    scale: tuple[float, ...]  # 3 factors
    primitive: tuple[str, tuple[float, ...]] | None  # box (size), cylinder (r, l), sphere (r,)
    color: tuple[float, ...] | None  # rgba in [0, 1]


def _floats(text: str | None, n: int, default: float) -> tuple[float, ...]:
    """``n`` floats from a URDF attribute, or ``default`` n times when absent or malformed."""
    if not text:
        return (default,) * n
    values = tuple(float(x) for x in text.split())
    return values if len(values) == n else (default,) * n


def resolve_uri(
    uri: str,
    urdf_path: Path,
    package_dirs: Sequence[Path],
    packages: Mapping[str, Path] | None = None,
) -> Path:
    """A mesh file of the URDF as a path (see the module docstring for the search order)."""
    resolver = Packages(dict(packages or {}), tuple(Path(d) for d in package_dirs))
    try:
        return resolver.resolve(uri, urdf_path)
    except ModelError as exc:
        raise ModelError(f"{urdf_path}: mesh {exc}") from None


def parse_visuals(
    urdf_path: Path,
    package_dirs: Sequence[Path] = (),
    packages: Mapping[str, Path] | None = None,
) -> list[Visual]:
    """Every ``<visual>`` of every link of ``urdf_path``, meshes resolved to files
    (``packages``: directories by package name, searched first)."""
    try:
        root = ET.parse(urdf_path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ModelError(f"{urdf_path}: cannot read the URDF: {exc}") from exc
    materials: dict[str, tuple[float, ...]] = {}
    for material in root.findall("material"):
        rgba = material.find("color")
        if rgba is not None and material.get("name"):
            materials[str(material.get("name"))] = _floats(rgba.get("rgba"), 4, 1.0)
    out: list[Visual] = []
    for link in root.findall("link"):
        name = str(link.get("name"))
        for vis in link.findall("visual"):
            origin = np.eye(4)
            o = vis.find("origin")
            if o is not None:
                origin[:3, :3] = rpy_to_matrix(*_floats(o.get("rpy"), 3, 0.0))
                origin[:3, 3] = _floats(o.get("xyz"), 3, 0.0)
            color: tuple[float, ...] | None = None
            mat = vis.find("material")
            if mat is not None:
                c = mat.find("color")
                if c is not None:
                    color = _floats(c.get("rgba"), 4, 1.0)
                elif mat.get("name") in materials:
                    color = materials[str(mat.get("name"))]
            geom = vis.find("geometry")
            if geom is None:
                continue
            mesh_el, box, cyl, sph = (
                geom.find("mesh"),
                geom.find("box"),
                geom.find("cylinder"),
                geom.find("sphere"),
            )
            mesh: Path | None = None
            scale: tuple[float, ...] = (1.0, 1.0, 1.0)
            primitive: tuple[str, tuple[float, ...]] | None = None
            if mesh_el is not None:
                mesh = resolve_uri(str(mesh_el.get("filename")), urdf_path, package_dirs, packages)
                scale = _floats(mesh_el.get("scale"), 3, 1.0)
            elif box is not None:
                primitive = ("box", _floats(box.get("size"), 3, 0.0))
            elif cyl is not None:
                primitive = ("cylinder", (float(cyl.get("radius", 0)), float(cyl.get("length", 0))))
            elif sph is not None:
                primitive = ("sphere", (float(sph.get("radius", 0)),))
            else:
                continue
            out.append(Visual(name, origin, mesh, scale, primitive, color))
    return out
