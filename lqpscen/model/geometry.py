"""Collision geometry read from the URDF, and contact point sets derived from it.

The simulator collides with the URDF's ``<collision>`` shapes, so the
controller's contact points are taken from the very same shapes: for a box,
the four corners of its face that points down (lowest in the world at the
neutral upright posture); for a sphere, its lowest point. Meshes have no
well-defined contact points and are refused.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from lqpscen.errors import ModelError
from lqpscen.maths.rotations import rpy_to_matrix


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
    (cylinder) or is empty (mesh); ``placement`` is the shape's pose in the link frame.
    """

    link: str
    kind: str
    size: tuple[float, ...]
    placement: pin.SE3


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
            else:
                size = ()
            shapes.setdefault(name, []).append(CollisionShape(name, g.tag, size, placement))
    return shapes


def lowest_points(shape: CollisionShape, R_world_link: NDArray[np.float64]) -> NDArray[np.float64]:
    """Contact points of one shape in its link frame (k, 3).

    ``R_world_link`` is the link's orientation in the world at the reference
    posture; it decides which face of a box is the bottom one.
    """
    R = R_world_link @ shape.placement.rotation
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
        local = (R.T @ np.array([0.0, 0.0, -shape.size[0]]))[None, :]
    else:
        raise ModelError(
            f"body '{shape.link}': contact points cannot be derived from a {shape.kind} "
            "collision shape (only box and sphere); list the points in the scenario"
        )
    placement = shape.placement
    return np.asarray([placement.act(p) for p in local], dtype=float)
