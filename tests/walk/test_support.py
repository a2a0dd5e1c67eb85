"""ZMP from contact forces and support polygons, against constructed answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from lqpscen.errors import CompileError
from lqpscen.walk import (
    FootPose,
    Footprint,
    convex_hull,
    signed_distance,
    zmp_from_point_forces,
    zmp_from_wrench,
)


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


@pytest.mark.parametrize("seed", range(5))
def test_point_forces_of_a_known_wrench_give_its_zmp(seed: int) -> None:
    """Build point forces whose wrench about a chosen ZMP has no horizontal moment."""
    rng = np.random.default_rng(seed)
    z0 = 0.02
    zmp = np.array([*rng.uniform(-0.1, 0.1, 2), z0])
    force = np.array([*rng.uniform(-30, 30, 2), rng.uniform(100, 400)])
    moment_about_zmp = np.array([0.0, 0.0, rng.uniform(-5, 5)])
    points = np.column_stack(
        [rng.uniform(-0.15, 0.15, 8), rng.uniform(-0.1, 0.1, 8), z0 + rng.uniform(-0.01, 0.01, 8)]
    )
    # sum f_i = force, sum (r_i - zmp) x f_i = moment: minimum-norm point forces.
    a = np.vstack([np.hstack([np.eye(3)] * 8), np.hstack([_skew(r - zmp) for r in points])])
    forces = np.linalg.lstsq(a, np.concatenate([force, moment_about_zmp]), rcond=None)[0]
    forces = forces.reshape(8, 3)
    np.testing.assert_allclose(forces.sum(axis=0), force, atol=1e-9)
    got = zmp_from_point_forces(points, forces, ground_height=z0)
    assert got is not None
    np.testing.assert_allclose(got, zmp[:2], atol=1e-12)
    moment_about_origin = moment_about_zmp + np.cross(zmp, force)
    from_wrench = zmp_from_wrench(force, moment_about_origin, ground_height=z0)
    assert from_wrench is not None
    np.testing.assert_allclose(from_wrench, zmp[:2], atol=1e-12)


def test_vertical_forces_give_their_weighted_mean_and_no_load_gives_none() -> None:
    points = np.array([[0.0, 0.1, 0.0], [0.3, -0.1, 0.0]])
    forces = np.array([[0.0, 0.0, 100.0], [0.0, 0.0, 300.0]])
    mean = zmp_from_point_forces(points, forces)
    assert mean is not None
    np.testing.assert_allclose(mean, [0.225, -0.05])
    # A tangential force above the ground moves the ZMP against it.
    lifted = points + [0.0, 0.0, 0.1]
    pushed = forces + [[10.0, 0.0, 0.0], [10.0, 0.0, 0.0]]
    moved = zmp_from_point_forces(lifted, pushed)
    assert moved is not None
    np.testing.assert_allclose(moved, [0.225 - 0.1 * 20 / 400, -0.05])
    assert zmp_from_point_forces(points, np.zeros((2, 3))) is None
    assert zmp_from_wrench([1.0, 0.0, 0.0], [0.0, 0.0, 0.0]) is None
    with pytest.raises(CompileError, match="same shape"):
        zmp_from_point_forces(points, forces[:1])


SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


@pytest.mark.parametrize(
    ("point", "expected"),
    [
        ((0.5, 0.5), 0.5),
        ((0.1, 0.5), 0.1),
        ((0.5, 0.97), 0.03),
        ((1.0, 0.3), 0.0),
        ((1.5, 0.5), -0.5),
        ((-0.25, 0.5), -0.25),
        ((2.0, 2.0), -math.sqrt(2.0)),
        ((-0.3, -0.4), -0.5),
    ],
)
def test_signed_distance_on_a_square(point: tuple[float, float], expected: float) -> None:
    assert signed_distance(point, SQUARE) == pytest.approx(expected, abs=1e-15)


def test_hull_of_a_square_with_inner_and_collinear_points() -> None:
    points = np.vstack([SQUARE, [[0.5, 0.0], [0.5, 0.5], [1.0, 0.5], [0.2, 0.7]], SQUARE])
    hull = convex_hull(points)
    assert hull.shape == (4, 2)
    assert {tuple(p) for p in hull} == {tuple(p) for p in SQUARE}
    area = 0.5 * np.sum(hull[:, 0] * np.roll(hull[:, 1], -1) - np.roll(hull[:, 0], -1) * hull[:, 1])
    assert area == pytest.approx(1.0)  # counter-clockwise
    np.testing.assert_allclose(convex_hull(np.c_[points, np.ones(len(points))]), hull)


@pytest.mark.parametrize("seed", range(4))
def test_hull_matches_qhull_and_distances_are_consistent(seed: int) -> None:
    rng = np.random.default_rng(seed)
    points = rng.normal(size=(40, 2))
    hull = convex_hull(points)
    qhull = points[ConvexHull(points).vertices]
    assert {tuple(p) for p in hull} == {tuple(p) for p in qhull}
    for p in rng.normal(scale=1.5, size=(50, 2)):
        d = signed_distance(p, hull)
        edges = [(hull[i], hull[(i + 1) % len(hull)]) for i in range(len(hull))]
        nearest = min(_segment(p, a, b) for a, b in edges)
        inside = ConvexHull(np.vstack([hull, p])).volume == pytest.approx(ConvexHull(hull).volume)
        assert abs(d) == pytest.approx(nearest, abs=1e-12)
        assert (d > 0) == inside or abs(d) < 1e-12


def _segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    s = np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + s * (b - a))))


def test_degenerate_polygons_have_no_inside() -> None:
    segment = convex_hull([[0.0, 0.0], [1.0, 0.0], [0.5, 0.0]])
    assert segment.shape == (2, 2)
    assert signed_distance((0.5, 0.0), segment) == 0.0
    assert signed_distance((0.5, 0.2), segment) == pytest.approx(-0.2)
    point = convex_hull([[0.3, 0.4]])
    assert signed_distance((0.0, 0.0), point) == pytest.approx(-0.5)
    with pytest.raises(CompileError, match="at least one"):
        convex_hull(np.zeros((0, 2)))


def test_footprint_corners_rotate_with_the_foot() -> None:
    sole = Footprint(0.16, 0.072, offset=(0.01, 0.0))
    pose = FootPose([1.0, 2.0, 0.0], math.pi / 2)
    corners = sole.corners(pose)
    np.testing.assert_allclose(corners.mean(axis=0), [1.0, 2.01])
    np.testing.assert_allclose(np.ptp(corners, axis=0), [0.072, 0.16])
    assert signed_distance([1.0, 2.01], convex_hull(corners)) == pytest.approx(0.036)
    with pytest.raises(CompileError, match="width"):
        Footprint(0.16, 0.0)
