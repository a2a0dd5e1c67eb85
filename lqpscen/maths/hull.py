"""The convex hull of points in the plane (Andrew's monotone chain).

Points are an (n, k) array with k ≥ 2; only the first two columns (x, y) are
used, so 3-D points are projected on the x-y plane. The hull's vertices are
counter-clockwise, starting at the smallest point in (x, then y) order;
duplicate and collinear points are dropped. Fewer than three distinct points
give a degenerate hull: the distinct points in (x, y) order — one point, or the
two ends of a segment — and no points give none.

It computes on Python floats: the point sets are small (a few contact points)
and NumPy's per-call overhead would dominate.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lqpscen.errors import GeometryError


def _xy(points: ArrayLike) -> list[tuple[float, float]]:
    array = np.asarray(points, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] < 2:
        raise GeometryError(f"points must be an (n, 2) or (n, 3) array, got shape {array.shape}")
    return [(x, y) for x, y in array[:, :2].tolist()]


def convex_hull_indices(points: ArrayLike) -> list[int]:
    """Indices into ``points`` of the convex hull's vertices, counter-clockwise.

    Of duplicate points, the first one's index is kept.
    """
    xy = _xy(points)
    order = sorted(range(len(xy)), key=lambda i: xy[i])
    unique: list[int] = []
    for i in order:
        if not unique or xy[unique[-1]] != xy[i]:
            unique.append(i)
    if len(unique) < 3:
        return unique

    def chain(seq: list[int]) -> list[int]:
        """One half of the hull: keep only left turns (positive cross products)."""
        out: list[int] = []
        for i in seq:
            qx, qy = xy[i]
            while len(out) >= 2:
                (ox, oy), (ax, ay) = xy[out[-2]], xy[out[-1]]
                if (ax - ox) * (qy - oy) - (ay - oy) * (qx - ox) > 0.0:
                    break
                out.pop()
            out.append(i)
        return out

    lower, upper = chain(unique), chain(unique[::-1])
    return lower[:-1] + upper[:-1]


def convex_hull(points: ArrayLike) -> NDArray[np.float64]:
    """The convex hull's vertices (m, 2), counter-clockwise (see the module docstring)."""
    xy = np.asarray(points, dtype=np.float64)
    return xy[convex_hull_indices(xy)][:, :2].reshape(-1, 2)
