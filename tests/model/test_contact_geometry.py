"""Contact points from every kind of collision geometry (lqpscen.model.geometry): a
mesh gives the support rectangle of its lowest vertices (checked against the mesh's
vertices, and against the box primitive it is a mesh of), a cylinder its cap's rim,
lowest line or lowest point; a sole or listed points override the geometry."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.maths.rotations import rpy_to_matrix
from lqpscen.model import Packages, Robot
from lqpscen.model.geometry import (
    MESH_SUPPORT_TOLERANCE,
    CollisionShape,
    Sole,
    lowest_points,
    read_mesh_vertices,
)

TALOS_FOOT = "package://example-robot-data/robots/talos_data/meshes/v2/ankle_X_collision.stl"


def _box_stl(path: Path, size: tuple[float, float, float]) -> Path:
    """An ASCII STL of a box centred at the origin (12 triangles)."""
    h = 0.5 * np.asarray(size)
    v = np.array(list(itertools.product(*[(-x, x) for x in h])))
    faces = []
    for axis in range(3):
        for sign in (-1, 1):
            idx = [i for i in range(8) if np.sign(v[i, axis]) == sign]
            a, b, c, d = sorted(idx, key=lambda i: tuple(v[i]))
            faces += [(a, b, d), (a, d, c)]
    lines = ["solid box"]
    for tri in faces:
        lines += ["facet normal 0 0 0", " outer loop"]
        lines += [f"  vertex {v[i, 0]} {v[i, 1]} {v[i, 2]}" for i in tri]
        lines += [" endloop", "endfacet"]
    path.write_text("\n".join([*lines, "endsolid box", ""]))
    return path


def _sorted(points: np.ndarray) -> np.ndarray:
    return points[np.lexsort(points.T[::-1])]


@pytest.mark.parametrize(
    "rpy", [(0.0, 0.0, 0.0), (0.0, 0.0, 0.7), (np.pi / 2, 0.0, 0.0), (0.1, -0.2, 0.3)]
)
def test_a_box_mesh_gives_the_box_primitive_points(tmp_path: Path, rpy: tuple[float, ...]) -> None:
    size = (0.2, 0.1, 0.04)
    stl = _box_stl(tmp_path / "box.stl", size)
    placement = pin.SE3(rpy_to_matrix(*rpy), np.array([0.01, -0.02, -0.05]))
    mesh = CollisionShape("foot", "mesh", (1.0, 1.0, 1.0), placement, mesh=str(stl))
    box = CollisionShape("foot", "box", size, placement)
    R = rpy_to_matrix(0.0, 0.0, 0.4)  # the link turned about the vertical
    from_mesh = lowest_points(mesh, R, lambda uri: Path(uri))
    if rpy == (0.1, -0.2, 0.3):  # tilted: one corner lowest (no other within 1 mm)
        assert from_mesh.shape == (1, 3)
        lowest_box = lowest_points(box, R)
        world = lowest_box @ R.T
        assert np.allclose(from_mesh[0], lowest_box[np.argmin(world[:, 2])], atol=1e-9)
        return
    assert np.allclose(_sorted(from_mesh), _sorted(lowest_points(box, R)), atol=1e-9)


def test_mesh_scale_mirrors() -> None:
    path = Packages().resolve(TALOS_FOOT, Path("/"))
    left = read_mesh_vertices(path, (1.0, 1.0, 1.0))
    right = read_mesh_vertices(path, (1.0, -1.0, 1.0))
    assert np.allclose(_sorted(right * [1, -1, 1]), _sorted(left))


def test_mesh_points_are_the_rectangle_of_its_lowest_vertices() -> None:
    """TALOS's ankle collision mesh (no rotation in its link): the four points lie at the
    lowest vertex's height and span exactly the vertices within the tolerance of it."""
    robot = Robot.from_urdf(Robot.builtin("talos").urdf_path)  # no profile: the mesh's own
    points = robot.contact_points("leg_left_6_link").points
    vertices = read_mesh_vertices(Packages().resolve(TALOS_FOOT, robot.urdf_path))
    low = vertices[vertices[:, 2] <= vertices[:, 2].min() + MESH_SUPPORT_TOLERANCE]
    assert points.shape == (4, 3)
    assert np.allclose(points[:, 2], vertices[:, 2].min())
    assert np.allclose(points[:, :2].min(axis=0), low[:, :2].min(axis=0))
    assert np.allclose(points[:, :2].max(axis=0), low[:, :2].max(axis=0))
    # every lowest vertex projects inside the rectangle, its corners are vertices' extremes
    assert len(low) > 4
    # the right foot's mesh is the left one mirrored (scale 1 -1 1)
    right = robot.contact_points("leg_right_6_link").points
    assert np.allclose(_sorted(right * [1, -1, 1]), _sorted(points))
    # the profile's soles are that rectangle, to the millimetre
    talos = Robot.builtin("talos")
    for body in ("leg_left_6_link", "leg_right_6_link"):
        sole = talos.contact_points(body).points
        mesh = robot.contact_points(body).points
        assert np.allclose(_sorted(sole), _sorted(mesh), atol=1e-3)


@pytest.mark.parametrize(
    ("rpy", "expected"),
    [
        # standing on its lower cap: four rim points on the cap's axes
        (
            (0.0, 0.0, 0.0),
            [[0.03, 0, -0.05], [0, 0.03, -0.05], [-0.03, 0, -0.05], [0, -0.03, -0.05]],
        ),
        # upside down: the other cap is the lower one
        ((np.pi, 0.0, 0.0), [[0.03, 0, 0.05], [0, 0.03, 0.05], [-0.03, 0, 0.05], [0, -0.03, 0.05]]),
        # lying along the world x (its axis pitched by 90°): the lowest line's two ends
        ((0.0, np.pi / 2, 0.0), [[0.03, 0, 0.05], [0.03, 0, -0.05]]),
    ],
)
def test_cylinder_points(rpy: tuple[float, ...], expected: list[list[float]]) -> None:
    shape = CollisionShape(
        "wheel", "cylinder", (0.03, 0.1), pin.SE3(rpy_to_matrix(*rpy), np.zeros(3))
    )
    points = lowest_points(shape, np.eye(3))
    local = (points - shape.placement.translation) @ shape.placement.rotation  # shape frame
    assert np.allclose(_sorted(local), _sorted(np.array(expected, dtype=float)), atol=1e-12)
    world_z = points[:, 2]
    assert np.allclose(world_z, world_z.min())  # all at the lowest height


def test_tilted_cylinder_rests_on_one_rim_point() -> None:
    shape = CollisionShape(
        "wheel", "cylinder", (0.03, 0.1), pin.SE3(rpy_to_matrix(0.3, 0.0, 0.0), np.zeros(3))
    )
    (p,) = lowest_points(shape, np.eye(3))
    # the lowest point of a tilted cylinder: a point of its lower rim, lower than both ends
    # of the cap's diameter across the tilt
    R = shape.placement.rotation
    rim = [R @ [0.03 * np.cos(a), 0.03 * np.sin(a), -0.05] for a in np.linspace(0, 2 * np.pi, 721)]
    assert p[2] == pytest.approx(min(r[2] for r in rim), abs=1e-9)


def test_sole_and_points_override_the_geometry(icub: Robot) -> None:
    sole = Sole(0.2, 0.1, (0.01, 0.0, -0.02))
    cps = icub.contact_point_set("l_foot", sole=sole)
    assert np.allclose(
        _sorted(cps.points),
        _sorted(
            np.array(
                [
                    [0.11, 0.05, -0.02],
                    [0.11, -0.05, -0.02],
                    [-0.09, 0.05, -0.02],
                    [-0.09, -0.05, -0.02],
                ]
            )
        ),
    )
    listed = icub.contact_point_set("l_foot", points=[[0.0, 0.0, 0.0]], sole=sole)
    assert listed.points.shape == (1, 3) and not listed.points.any()
    assert icub.contact_point_set("l_foot").points.shape == (4, 3)  # the sole box


def test_mesh_bodies_are_contact_bodies(icub: Robot) -> None:
    seat = icub.contact_points("root_link").points  # a collision mesh
    assert seat.shape == (4, 3) and np.ptp(seat[:, 2]) == 0.0
