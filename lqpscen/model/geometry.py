"""Collision geometry read from the URDF, and contact point sets derived from it.

The simulator collides with the URDF's ``<collision>`` shapes, so the
controller's contact points are taken from the very same shapes, at the neutral
upright posture ("down" is the world's −z seen from the link there):

- a box: the four corners of its face that points down;
- a sphere: its lowest point;
- a cylinder: standing on a cap, four points of the cap's rim (on the link's
  axes); lying on its side, the two ends of its lowest line; tilted, the lowest
  point of its rim;
- a mesh: the support rectangle of its lowest vertices — those within
  :data:`MESH_SUPPORT_TOLERANCE` of the lowest — in the plane normal to "down"
  through the lowest vertex, its sides along the mesh's axes: the four corners
  (a mesh whose lowest vertices lie on a line or at a point gives two or one).

A :class:`Sole` (a contact's ``sole``, or a robot profile's) replaces the geometry
by an explicit rectangle.
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from lqpscen.errors import ModelError
from lqpscen.maths.rotations import rpy_to_matrix

if TYPE_CHECKING:
    import pinocchio as pin


@dataclass(frozen=True)
class ContactPointSet:
    """Contact points of one body: ``points`` (k, 3) in m, expressed in frame ``frame``.

    ``body`` is the URDF link whose collision geometry the points come from;
    ``frame`` is the Pinocchio frame (the link's body frame) they are fixed in.
    """

    body: str
    frame: str
    points: NDArray[np.float64]


@dataclass(frozen=True)
class Sole:
    """A rectangular sole in a body's frame: ``length`` along the body's x axis,
    ``width`` along its y (m), centred at ``offset`` (m, body frame), in the plane
    normal to the body's z axis through ``offset``. Its contact points are the four
    corners."""

    length: float
    width: float
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ("length", "width"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise ModelError(f"sole {name} must be > 0 m, got {value}")

    def points(self) -> NDArray[np.float64]:
        """The four corners (4, 3), m, body frame: (+x +y), (+x −y), (−x +y), (−x −y)."""
        hx, hy = 0.5 * self.length, 0.5 * self.width
        corners = [(sx * hx, sy * hy, 0.0) for sx in (1.0, -1.0) for sy in (1.0, -1.0)]
        return np.asarray(corners, dtype=float) + np.asarray(self.offset, dtype=float)


@dataclass(frozen=True)
class CollisionShape:
    """One ``<collision>`` element of a link.

    ``kind`` is ``box`` | ``sphere`` | ``cylinder`` | ``mesh``; ``size`` holds
    the box's full side lengths (m, 3), the radius (sphere), radius and length
    (cylinder) or the mesh's scale factors (3); ``placement`` is the shape's pose in
    the link frame; ``mesh`` the mesh's URI as the URDF writes it.
    """

    link: str
    kind: str
    size: tuple[float, ...]
    placement: pin.SE3
    mesh: str | None = None


def _floats(text: str | None, n: int, default: float = 0.0) -> list[float]:
    if text is None:
        return [default] * n
    values = [float(x) for x in text.split()]
    if len(values) != n:
        raise ModelError(f"URDF: expected {n} numbers, got '{text}'")
    return values


def read_collision_shapes(urdf: Path) -> dict[str, list[CollisionShape]]:
    """Map each link name to its collision shapes, parsed from the URDF XML.

    Parsing the XML (rather than building a Pinocchio GeometryModel) avoids
    loading meshes, which validation does not need and which costs seconds.
    """
    try:
        root = ET.parse(urdf).getroot()
    except (OSError, ET.ParseError) as e:
        raise ModelError(f"cannot read URDF '{urdf}': {e}") from e
    shapes: dict[str, list[CollisionShape]] = {}
    for link in root.findall("link"):
        name = link.get("name", "")
        for col in link.findall("collision"):
            origin = col.find("origin")
            xyz = _floats(origin.get("xyz") if origin is not None else None, 3)
            rpy = _floats(origin.get("rpy") if origin is not None else None, 3)
            import pinocchio as pin  # lazily: validate reads names without Pinocchio

            placement = pin.SE3(rpy_to_matrix(*rpy), np.array(xyz))
            geometry = col.find("geometry")
            if geometry is None or len(geometry) == 0:
                continue
            g = geometry[0]
            size: tuple[float, ...]
            if g.tag == "box":
                size = tuple(_floats(g.get("size"), 3))
            elif g.tag == "sphere":
                size = (float(g.get("radius", "0")),)
            elif g.tag == "cylinder":
                size = (float(g.get("radius", "0")), float(g.get("length", "0")))
            elif g.tag == "mesh":
                size = tuple(_floats(g.get("scale"), 3, 1.0))
            else:
                size = ()
            mesh = g.get("filename") if g.tag == "mesh" else None
            shapes.setdefault(name, []).append(CollisionShape(name, g.tag, size, placement, mesh))
    return shapes


#: Vertices of a mesh at most this far above its lowest one (m, along "down") make
#: its support rectangle: a sole's bottom is rarely flat to the micrometre (TALOS's
#: collision mesh rises by ~0.5 mm over its flat part, ~2 mm at its rounded corners).
MESH_SUPPORT_TOLERANCE = 1e-3

#: A cylinder whose axis is within this angle (rad) of "down" stands on a cap; within
#: this angle of horizontal, it lies on its side.
CYLINDER_ALIGNMENT = 1e-3

#: Reads a mesh file's vertices (n, 3) in the mesh's own frame, scale applied.
MeshReader = Callable[[Path, tuple[float, ...]], NDArray[np.float64]]


def read_mesh_vertices(
    path: Path, scale: tuple[float, ...] = (1.0, 1.0, 1.0)
) -> NDArray[np.float64]:
    """The vertices (n, 3) of a mesh file (STL, DAE, OBJ, ... — what assimp reads), in m
    after ``scale``; read with coal (hpp-fcl), which Pinocchio ships. Cached."""
    return _mesh_vertices(str(path), tuple(float(x) for x in scale)).copy()


@functools.lru_cache(maxsize=64)
def _mesh_vertices(path: str, scale: tuple[float, ...]) -> NDArray[np.float64]:
    import coal

    try:
        bvh = coal.MeshLoader().load(path, np.asarray(scale, dtype=float))
    except Exception as exc:  # coal raises plain ValueError / RuntimeError from C++
        raise ModelError(f"cannot read mesh '{path}': {exc}") from exc
    vertices = np.asarray(bvh.vertices(), dtype=float).reshape(-1, 3)
    if vertices.shape[0] == 0:
        raise ModelError(f"mesh '{path}' has no vertices")
    return vertices


def _plane_basis(down: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Two unit vectors spanning the plane normal to ``down`` (unit, link frame): the two
    link axes least aligned with it, made orthogonal to it and to each other."""
    order = np.argsort(np.abs(down))  # least aligned first
    e1 = np.eye(3)[order[0]] - down * down[order[0]]
    e1 /= np.linalg.norm(e1)
    e2 = np.eye(3)[order[1]] - down * down[order[1]] - e1 * e1[order[1]]
    e2 /= np.linalg.norm(e2)
    return e1, e2


def support_rectangle(
    vertices: NDArray[np.float64], down: NDArray[np.float64], tolerance: float
) -> NDArray[np.float64]:
    """Support points (k ≤ 4, 3) of ``vertices`` (n, 3) resting on a plane normal to
    ``down`` (unit): the corners of the bounding rectangle, along :func:`_plane_basis`,
    of the vertices within ``tolerance`` (m) of the lowest, at the lowest one's height;
    duplicate corners (a line, a point) are merged."""
    heights = vertices @ down
    lowest = float(heights.max())
    near = vertices[heights >= lowest - tolerance]
    e1, e2 = _plane_basis(down)
    u, w = near @ e1, near @ e2
    corners: list[NDArray[np.float64]] = []
    for a in (float(u.max()), float(u.min())):
        for b in (float(w.max()), float(w.min())):
            p = a * e1 + b * e2 + lowest * down
            if not any(np.allclose(p, c, atol=1e-9) for c in corners):
                corners.append(p)
    return np.asarray(corners, dtype=float)


def lowest_points(
    shape: CollisionShape,
    R_world_link: NDArray[np.float64],
    mesh_file: Callable[[str], Path] | None = None,
    read_mesh: MeshReader = read_mesh_vertices,
) -> NDArray[np.float64]:
    """Contact points of one shape in its link frame (k, 3), m (module docstring).

    ``R_world_link`` is the link's orientation in the world at the reference
    posture; it decides which side is the bottom. ``mesh_file`` turns a mesh URI into
    its file (:meth:`lqpscen.model.packages.Packages.resolve`).
    """
    R = R_world_link @ shape.placement.rotation
    down_shape = R.T @ np.array([0.0, 0.0, -1.0])  # "down", in the shape's frame
    if shape.kind == "box":
        half = 0.5 * np.asarray(shape.size)
        # The face whose outward normal points most downwards in the world.
        # Normal of face (axis a, sign s) in the world: s * R[:, a]; its z is s * R[2, a].
        axis = int(np.argmax(np.abs(R[2, :])))
        sign = -float(np.sign(R[2, axis]))
        others = [i for i in range(3) if i != axis]
        corners = []
        for s1 in (1.0, -1.0):
            for s2 in (1.0, -1.0):
                c = np.zeros(3)
                c[axis] = sign * half[axis]
                c[others[0]] = s1 * half[others[0]]
                c[others[1]] = s2 * half[others[1]]
                corners.append(c)
        local = np.array(corners)
    elif shape.kind == "sphere":
        # Lowest point of the sphere: the world's -z direction, expressed in the shape frame.
        local = (down_shape * shape.size[0])[None, :]
    elif shape.kind == "cylinder":
        local = _cylinder_points(shape.size[0], shape.size[1], down_shape)
    elif shape.kind == "mesh":
        if mesh_file is None or shape.mesh is None:
            raise ModelError(f"body '{shape.link}': the mesh of its collision shape is unknown")
        vertices = read_mesh(mesh_file(shape.mesh), shape.size)
        local = support_rectangle(vertices, down_shape, MESH_SUPPORT_TOLERANCE)
    else:
        raise ModelError(
            f"body '{shape.link}': contact points cannot be derived from a {shape.kind} "
            "collision shape (box, sphere, cylinder or mesh); list the points in the scenario"
        )
    placement = shape.placement
    return np.asarray([placement.act(p) for p in local], dtype=float)


def _cylinder_points(
    radius: float, length: float, down: NDArray[np.float64]
) -> NDArray[np.float64]:
    """A cylinder's support points in its frame (axis z): see the module docstring."""
    dz = float(down[2])
    cap = np.array([0.0, 0.0, 0.5 * length * (1.0 if dz >= 0 else -1.0)])
    if abs(dz) >= np.cos(CYLINDER_ALIGNMENT):  # on a cap: its rim, on the frame's axes
        rim = [(radius, 0.0), (0.0, radius), (-radius, 0.0), (0.0, -radius)]
        return np.array([cap + [x, y, 0.0] for x, y in rim])
    radial = np.array([down[0], down[1], 0.0])
    radial *= radius / np.linalg.norm(radial)
    if abs(dz) <= np.sin(CYLINDER_ALIGNMENT):  # on its side: the lowest line's two ends
        half = 0.5 * length
        return np.array([radial + [0.0, 0.0, half], radial + [0.0, 0.0, -half]])
    return (cap + radial)[None, :]  # tilted: the lowest point of the lower rim
