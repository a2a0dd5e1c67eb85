"""The planar convex hull: against brute force and qhull, its order, degenerate sets."""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from lqpscen.errors import GeometryError
from lqpscen.maths.hull import convex_hull, convex_hull_indices


def _inside(p: np.ndarray, t: tuple[np.ndarray, ...]) -> bool:
    d = [
        (t[(k + 1) % 3][0] - t[k][0]) * (p[1] - t[k][1])
        - (t[(k + 1) % 3][1] - t[k][1]) * (p[0] - t[k][0])
        for k in range(3)
    ]
    return all(x > 0 for x in d) or all(x < 0 for x in d)


def test_hull_against_brute_force() -> None:
    rng = np.random.default_rng(1)
    for _ in range(30):
        pts = rng.normal(size=(int(rng.integers(3, 16)), 2))
        hull = convex_hull(pts)
        n = len(hull)
        # Counter-clockwise: every point lies left of (or on) every hull edge ...
        for i in range(n):
            a, b = hull[i], hull[(i + 1) % n]
            cross = (b[0] - a[0]) * (pts[:, 1] - a[1]) - (b[1] - a[1]) * (pts[:, 0] - a[0])
            assert np.all(cross >= -1e-12)
        # ... every vertex is an input point ...
        for v in hull:
            assert np.any(np.all(pts == v, axis=1))
        # ... and a point is a vertex iff it is not inside a triangle of others.
        extreme = [
            i
            for i, p in enumerate(pts)
            if not any(
                _inside(p, tuple(pts[list(c)]))
                for c in combinations([j for j in range(len(pts)) if j != i], 3)
            )
        ]
        assert n == len(extreme)


@pytest.mark.parametrize("seed", range(4))
def test_hull_matches_qhull_and_starts_at_the_smallest_point(seed: int) -> None:
    rng = np.random.default_rng(seed)
    points = rng.normal(size=(40, 3))  # 3-D points: the x-y projection's hull
    idx = convex_hull_indices(points)
    assert set(idx) == set(ConvexHull(points[:, :2]).vertices)
    hull = convex_hull(points)
    np.testing.assert_array_equal(hull, points[idx, :2])
    assert tuple(hull[0]) == min(map(tuple, points[:, :2].tolist()))
    area = 0.5 * np.sum(hull[:, 0] * np.roll(hull[:, 1], -1) - np.roll(hull[:, 0], -1) * hull[:, 1])
    assert area == pytest.approx(ConvexHull(points[:, :2]).volume)  # positive: counter-clockwise


def test_duplicates_and_collinear_points_are_dropped() -> None:
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    points = np.vstack([square, [[0.5, 0.0], [1.0, 0.5], [0.5, 0.5]], square])
    np.testing.assert_array_equal(convex_hull(points), square)
    assert convex_hull_indices(points) == [0, 1, 2, 3]  # the first of duplicates


def test_degenerate_sets() -> None:
    segment = convex_hull([[1.0, 0.0], [0.0, 0.0], [0.5, 0.0], [1.0, 0.0]])
    np.testing.assert_array_equal(segment, [[0.0, 0.0], [1.0, 0.0]])
    np.testing.assert_array_equal(convex_hull([[0.3, 0.4, 9.0]]), [[0.3, 0.4]])
    assert convex_hull(np.zeros((0, 2))).shape == (0, 2)
    assert convex_hull_indices(np.zeros((0, 3))) == []
    with pytest.raises(GeometryError, match=r"\(n, 2\) or \(n, 3\) array, got shape \(4,\)"):
        convex_hull(np.zeros(4))
