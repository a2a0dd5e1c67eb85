"""World objects collide with the robot's body: every link with collision geometry
touches objects, a sphere, a box and a cylinder dropped on the iCub are stopped by it,
and what rests on a link pushes on it.

The body's surface is computed here without any collision detector, from the URDF's
collision meshes themselves: the highest triangle straight under a point. The robot is
fixed-base, lifted clear of everything (no ground), with its joints locked, so the
checks are about collisions only.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator, Sequence
from functools import cache
from pathlib import Path
from typing import Any, get_args

import numpy as np
import pytest

from lqpscen.api import loads
from lqpscen.errors import SimulationError, SpecError
from lqpscen.maths.rotations import quat_to_matrix
from lqpscen.model import Robot, State
from lqpscen.sim import Box, Cylinder, DartSimulator, SimSettings, Sphere, WorldObject
from lqpscen.sim.world import COLLISION_DETECTORS
from lqpscen.spec.models import SimulationSpec

from .conftest import (  # type: ignore[import-not-found]
    check_contact_set,
    darts_contacts_one_by_one,
)

ARMS_FORWARD = {  # rad: both forearms horizontal, pointing forward
    "l_shoulder_roll": 0.35,
    "r_shoulder_roll": 0.35,
    "l_elbow": 1.5708,
    "r_elbow": 1.5708,
}
LIFT = 1.0  # m, height of the fixed root
HALF = 0.04  # m, half height of each dropped object
MASS = 3.0  # kg
GAP = 0.02  # m, between an object and the body under it at release
SINK = 0.003  # m, deepest an object may get into the body
G = 9.81

# What is dropped where: each object over the middle of a link.
DROPS = {
    "ball": (Sphere(HALF), "head"),
    "brick": (Box([2 * HALF, 2 * HALF, 2 * HALF]), "l_forearm"),
    "can": (Cylinder(HALF, 2 * HALF), "r_forearm"),
}


# ------------------------------------------------------------------ the body's surface
@cache
def _stl_triangles(path: str) -> np.ndarray:
    """Triangles (n, 3, 3) of a binary STL file (the iCub's collision meshes)."""
    data = Path(path).read_bytes()
    count = struct.unpack("<I", data[80:84])[0]
    record = np.dtype([("normal", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    return np.frombuffer(data, dtype=record, count=count, offset=84)["v"].astype(np.float64)


def _box_triangles(size: np.ndarray) -> np.ndarray:
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * size / 2
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1)]
    faces += [(2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    return corners[np.array(faces)]


def link_triangles(sim: DartSimulator) -> dict[str, np.ndarray]:
    """Each robot link's collision triangles in the world, where the link is now."""
    import dartpy as dart

    out: dict[str, np.ndarray] = {}
    for body in sim.robot_skeleton.getBodyNodes():
        for node in body.getShapeNodes():
            if not node.hasCollisionAspect():
                continue
            shape = node.getShape()
            if isinstance(shape, dart.dynamics.MeshShape):
                local = _stl_triangles(shape.getMeshPath()) * np.asarray(shape.getScale())
            elif isinstance(shape, dart.dynamics.BoxShape):
                local = _box_triangles(np.asarray(shape.getSize()))
            else:
                raise AssertionError(f"{body.getName()}: unexpected {shape.getType()}")
            transform = node.getWorldTransform()
            world = local @ np.asarray(transform.rotation()).T + transform.translation()
            out[body.getName()] = np.concatenate([out.get(body.getName(), world[:0]), world])
    return out


def surface_under(triangles: np.ndarray, x: float, y: float) -> float:
    """Height of the highest triangle crossing the vertical line through (x, y); -inf
    where the line misses them all."""
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    e1, e2, w = b[:, :2] - a[:, :2], c[:, :2] - a[:, :2], np.array([x, y]) - a[:, :2]
    det = e1[:, 0] * e2[:, 1] - e2[:, 0] * e1[:, 1]
    flat = np.abs(det) < 1e-15  # vertical triangles: the line runs along them
    det = np.where(flat, 1.0, det)
    u = (w[:, 0] * e2[:, 1] - e2[:, 0] * w[:, 1]) / det
    v = (e1[:, 0] * w[:, 1] - w[:, 0] * e1[:, 1]) / det
    hit = ~flat & (u >= 0) & (v >= 0) & (u + v <= 1)
    if not hit.any():
        return -np.inf
    return float((a[:, 2] + u * (b[:, 2] - a[:, 2]) + v * (c[:, 2] - a[:, 2]))[hit].max())


def footprint_top(triangles: np.ndarray, x: float, y: float, half: float) -> float:
    """Highest point of the body under a square of side 2·half centred at (x, y)."""
    offsets = np.linspace(-half, half, 7)
    return max(surface_under(triangles, x + dx, y + dy) for dx in offsets for dy in offsets)


# ------------------------------------------------------------------ the welded robot
class Welded:
    """Simulators of a fixed-base iCub at ``LIFT`` with its arms forward and every joint
    locked (DART's locked actuators): a rigid body, so that only collisions are tested."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.q0 = robot.state_from_posture(ARMS_FORWARD).q
        self.created: list[DartSimulator] = []

    def simulator(self, objects: Sequence[WorldObject] = ()) -> DartSimulator:
        import dartpy as dart

        sim = DartSimulator(
            self.robot.urdf_path,
            floating_base=False,
            objects=objects,
            settings=SimSettings(ground=False),
            joint_names=self.robot.joint_names,
        )
        self.created.append(sim)
        skel = sim.robot_skeleton
        lifted = dart.math.Isometry3()
        lifted.set_translation([0.0, 0.0, LIFT])
        skel.getRootJoint().setTransformFromParentBodyNode(lifted)
        for i in range(skel.getNumJoints()):
            if skel.getJoint(i).getNumDofs():
                skel.getJoint(i).setActuatorType(dart.dynamics.ActuatorType.LOCKED)
        sim.reset(State(self.q0, np.zeros(self.robot.nv)))
        return sim


@pytest.fixture(scope="module")
def welded(icub_fixed: Robot) -> Iterator[Welded]:
    w = Welded(icub_fixed)
    yield w
    for sim in w.created:
        sim.close()


@pytest.fixture(scope="module")
def dropped(welded: Welded) -> dict[str, Any]:
    """The three objects released 2 cm above their links and simulated for 0.25 s (they
    land after ~65 ms); every 5 ms each object's sinking into the body is measured."""
    sim = welded.simulator()
    links = link_triangles(sim)  # the welded robot does not move: once for all
    body = np.concatenate(list(links.values()))
    objects, columns = [], {}
    for name, (shape, link) in DROPS.items():
        low, high = links[link].reshape(-1, 3).min(axis=0), links[link].reshape(-1, 3).max(axis=0)
        x, y = 0.5 * (low[:2] + high[:2])
        # the body's triangles within 10 cm of the object's vertical: all it can land on
        near = np.abs(body[:, :, :2] - [x, y]).max(axis=2).min(axis=1) < 0.1
        columns[name] = body[near]
        top = footprint_top(columns[name], x, y, HALF)
        objects.append(WorldObject(name, shape, MASS, [x, y, top + GAP + HALF]))
    sim = welded.simulator(objects)
    sink = dict.fromkeys(DROPS, -np.inf)
    pushes: dict[str, list[float]] = {name: [] for name in DROPS}
    steps = 250
    for k in range(steps):
        sim.step(1)
        if k % 5 == 4:
            for name in DROPS:
                x, y, z = sim.object_pose(name)[0]
                surface = surface_under(columns[name], x, y)
                if np.isfinite(surface):  # the body is under the object's centre
                    sink[name] = max(sink[name], surface - (z - HALF))
        if k >= steps - 50:  # resting: the vertical force each object puts on the robot
            contacts = sim.contacts()
            for name in DROPS:
                pushes[name].append(sum(c.force[2] for c in contacts if c.other == name))
    return {
        "sim": sim,
        "sink": sink,
        "pushes": pushes,
        "start": {o.name: o.position for o in objects},
    }


@pytest.mark.parametrize("name", list(DROPS))
def test_a_dropped_object_is_stopped_by_the_body(dropped: dict[str, Any], name: str) -> None:
    """The object never gets more than 3 mm into the collision meshes under it; 0.25 s
    after its release (it landed after ~65 ms) it lies on its link — above the link's
    surface, touching it, no longer falling — though a ball may roll on the round head
    and a brick rock on the round forearm."""
    sim: DartSimulator = dropped["sim"]
    assert dropped["sink"][name] < SINK
    link = DROPS[name][1]
    x, y, z = sim.object_pose(name)[0]
    surface = surface_under(link_triangles(sim)[link], x, y)
    np.testing.assert_allclose([x, y], dropped["start"][name][:2], atol=0.03)
    assert surface - SINK < z - HALF < surface + 0.02
    assert link in {c.body for c in sim.contacts() if c.other == name}
    # world-frame vertical speed; a free fall would be at 2.5 m/s by now
    rotation = quat_to_matrix(sim.object_pose(name)[1])
    assert abs((rotation @ sim.object_velocity(name)[:3])[2]) < 0.1


@pytest.mark.parametrize(("name", "rel"), [("brick", 0.1), ("can", 0.01)])
def test_an_object_resting_on_a_link_pushes_on_it(
    dropped: dict[str, Any], name: str, rel: float
) -> None:
    """Over the last 50 ms every step reports contacts between the object and robot links
    with forces pushing the links down, which carry the object's weight on average:
    exactly for the can, which rests still; within 10% for the brick, which rocks on the
    round forearm."""
    sim: DartSimulator = dropped["sim"]
    on_links = [c for c in sim.contacts() if c.other == name]
    assert on_links and all(c.body in sim.link_names for c in on_links)
    assert max(np.linalg.norm(c.force) for c in on_links) > 0.1
    pushes = np.array(dropped["pushes"][name])
    assert np.all(pushes < 0.0)
    assert pushes.mean() == pytest.approx(-MASS * G, rel=rel)


def test_every_link_with_collision_geometry_collides_with_an_object(welded: Welded) -> None:
    """A 5 mm cube centred on the topmost point of each link's collision geometry touches
    that link within one step: no link is left out of the robot–object collisions."""
    sim = welded.simulator([WorldObject("probe", Box([0.005] * 3), 0.01, [0.0, 0.0, 0.0])])
    probe = sim.world.getSkeleton("probe")
    links = link_triangles(sim)  # the welded robot does not move: once for all
    assert len(links) == 39  # every iCub link that has collision geometry
    missed = []
    for link, triangles in links.items():
        points = triangles.reshape(-1, 3)
        probe.setPositions(np.concatenate([np.zeros(3), points[np.argmax(points[:, 2])]]))
        probe.setVelocities(np.zeros(6))
        sim.step(1)
        if link not in {c.body for c in sim.contacts() if c.other == "probe"}:
            missed.append(link)
    assert missed == []


def test_the_collision_detector_is_one_of_the_documented_choices() -> None:
    """The language offers exactly the simulator's detectors, ODE by default, and an
    unknown one is refused with the valid choices, by the language and the simulator."""
    choices = get_args(SimulationSpec.model_fields["collision_detector"].annotation)
    assert list(choices) == list(COLLISION_DETECTORS)
    assert SimulationSpec().collision_detector == SimSettings().collision_detector == "ode"
    scenario = '[scenario]\nname = "c"\nduration = 1.0\n\n[simulation]\ncollision_detector = '
    assert loads(scenario + '"fcl"\n', "case.toml").simulation.collision_detector == "fcl"
    with pytest.raises(SpecError) as info:
        loads(scenario + '"bullet"\n', "case.toml")
    assert str(info.value) == (
        "case.toml:6:22: simulation.collision_detector: unknown value 'bullet'; valid: ode, fcl"
    )
    with pytest.raises(
        SimulationError, match=r"unknown collision detector 'bullet' \(valid: ode, fcl\)"
    ):
        SimSettings(collision_detector="bullet")


def test_the_contact_set_holds_darts_contacts_in_order(dropped: dict[str, Any]) -> None:
    """The contact set (arrays, read once) is DART's list of contacts read one by one,
    in its order: the robot's link reported as ``body`` and the force acting on it —
    minus DART's, the link being DART's second collision object here — bit for bit
    (objects on the ground, DART's order kept: tests/sim/test_objects.py)."""
    sim: DartSimulator = dropped["sim"]
    flipped = check_contact_set(sim.contacts(), darts_contacts_one_by_one(sim))
    assert flipped > 0
