"""ZMP from contact forces, support polygons and the ZMP-in-polygon margin.

ZMP of point forces. Contact points ``r_i`` (world, m) carry forces ``f_i`` (N).
The ZMP on the ground plane ``z = z0`` is the point about which the contact
wrench has no horizontal moment:

    p_x = sum_i (x_i f_zi - (z_i - z0) f_xi) / sum_i f_zi
    p_y = sum_i (y_i f_zi - (z_i - z0) f_yi) / sum_i f_zi

Equivalently, from the total force ``f`` and moment ``n`` about the world
origin (:func:`zmp_from_wrench`): ``p_x = (z0 f_x - n_y) / f_z``,
``p_y = (z0 f_y + n_x) / f_z``. Undefined when the total normal force is
(close to) zero: the robot is not supported.

Support polygon: the convex hull of the contact points of the feet in contact,
projected on the ground (:mod:`lqpscen.maths.hull`: counter-clockwise, no
repeated or collinear vertices). :func:`signed_distance` is the distance of a
point to the polygon's boundary, positive inside: the check "ZMP inside the
support polygon with a 5 mm margin" is ``signed_distance(p, hull) >= 0.005``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from lqpscen.errors import CompileError
from lqpscen.maths import hull
from lqpscen.walk.pose import FloatArray, FootPose


def _points(value: ArrayLike, what: str, dims: tuple[int, ...]) -> FloatArray:
    array = np.asarray(value, dtype=float)
    if array.ndim != 2 or array.shape[1] not in dims:
        expect = " or ".join(f"(n, {d})" for d in dims)
        raise CompileError(f"{what}: expected an array of shape {expect}, got {array.shape}")
    return array


def zmp_from_point_forces(
    points: ArrayLike,
    forces: ArrayLike,
    ground_height: float = 0.0,
    min_normal_force: float = 1e-6,
) -> FloatArray | None:
    """ZMP (x, y) in m of point forces ``forces`` (n, 3, N) at ``points`` (n, 3, m).

    ``ground_height`` is the plane ``z0`` the ZMP lies on. Returns ``None`` if the
    total normal force is below ``min_normal_force`` (N): no ZMP exists then.
    """
    r = _points(points, "contact points", (3,))
    f = _points(forces, "contact forces", (3,))
    if r.shape != f.shape:
        raise CompileError(
            f"contact points {r.shape} and contact forces {f.shape} must have the same shape"
        )
    return zmp_of_arrays(r, f, ground_height, min_normal_force)


def zmp_of_arrays(
    points: FloatArray,
    forces: FloatArray,
    ground_height: float = 0.0,
    min_normal_force: float = 1e-6,
) -> FloatArray | None:
    """:func:`zmp_from_point_forces` of float arrays already (n, 3) each, unchecked: the
    control loop's every-step call, on the simulator's contact arrays."""
    fz = float(forces[:, 2].sum())
    if not fz >= min_normal_force:
        return None
    # the moments' x and y terms as the two contiguous rows of one array: each row's
    # sum is then the sum of that 1-D array, in the same (pairwise) order
    lever = points[:, 2:3] - ground_height
    terms = np.ascontiguousarray((points[:, :2] * forces[:, 2:3] - lever * forces[:, :2]).T)
    return np.asarray(terms.sum(axis=1) / fz)


def zmp_from_wrench(
    force: ArrayLike,
    moment: ArrayLike,
    ground_height: float = 0.0,
    min_normal_force: float = 1e-6,
) -> FloatArray | None:
    """ZMP (x, y) in m of a contact wrench: ``force`` (N) and ``moment`` about the world origin (N m).

    Returns ``None`` if ``force[2]`` is below ``min_normal_force`` (N).
    """
    f = np.asarray(force, dtype=float).reshape(3)
    n = np.asarray(moment, dtype=float).reshape(3)
    if not f[2] >= min_normal_force:
        return None
    return np.array([(ground_height * f[0] - n[1]) / f[2], (ground_height * f[1] + n[0]) / f[2]])


def convex_hull(points: ArrayLike) -> FloatArray:
    """Convex hull of ``points`` (n, 2) or (n, 3) projected on x-y: (m, 2), counter-clockwise.

    Degenerate inputs give degenerate hulls: one point (1, 2), or the two ends
    of a segment (2, 2). Collinear and duplicate points are dropped.
    """
    xy = _points(points, "support points", (2, 3))
    if xy.shape[0] == 0:
        raise CompileError("support polygon: needs at least one contact point, got none")
    return hull.convex_hull(xy)


def _segment_distance(p: FloatArray, a: FloatArray, b: FloatArray) -> float:
    ab = b - a
    denom = float(ab @ ab)
    s = 0.0 if denom == 0.0 else min(max(float((p - a) @ ab) / denom, 0.0), 1.0)
    return float(np.linalg.norm(p - (a + s * ab)))


def signed_distance(point: ArrayLike, polygon: ArrayLike) -> float:
    """Distance (m) from ``point`` (x, y) to the boundary of a convex ``polygon``, positive inside.

    ``polygon`` is (m, 2), counter-clockwise as :func:`convex_hull` returns it.
    Inside, the value is the distance to the nearest edge line (the margin);
    outside, minus the Euclidean distance to the polygon. A degenerate polygon
    (a point or a segment) has no inside: the value is minus the distance to it.
    """
    p = np.asarray(point, dtype=float).reshape(-1)[:2]
    poly = _points(polygon, "polygon", (2,))
    m = poly.shape[0]
    if m == 0:
        raise CompileError("polygon: needs at least one vertex, got none")
    if m == 1:
        return -float(np.linalg.norm(p - poly[0]))
    if m == 2:
        return -_segment_distance(p, poly[0], poly[1])
    # Plain floats: a handful of vertices, called every control step.
    px, py = float(p[0]), float(p[1])
    verts: list[tuple[float, float]] = [(x, y) for x, y in poly.tolist()]
    margin = math.inf
    outside = False
    for i in range(m):
        ax, ay = verts[i]
        bx, by = verts[(i + 1) % m]
        ex, ey = bx - ax, by - ay
        # Left-hand normal of a counter-clockwise edge points inside.
        height = ((px - ax) * -ey + (py - ay) * ex) / math.hypot(ex, ey)
        outside = outside or height < 0.0
        margin = min(margin, height)
    if not outside:
        return margin
    return -min(_segment_distance(p, poly[i], poly[(i + 1) % m]) for i in range(m))


@dataclass(frozen=True)
class Footprint:
    """A rectangular sole: ``length`` along the foot's x, ``width`` along its y (m).

    ``offset`` is the rectangle's centre in the sole frame (m).
    """

    length: float
    width: float
    offset: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ("length", "width"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise CompileError(f"footprint {name}: must be > 0 m, got {value}")

    def corners(self, pose: FootPose) -> FloatArray:
        """World (x, y) of the four corners (4, 2), counter-clockwise, for a foot at ``pose``."""
        hx, hy = 0.5 * self.length, 0.5 * self.width
        ox, oy = self.offset
        local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]]) + [ox, oy]
        return pose.position[:2] + local @ pose.rotation[:2, :2].T
