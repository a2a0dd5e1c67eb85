"""Scenario → the controller's robot model, its initial state and the world's objects.

- :func:`load_robot`: the URDF (or a built-in model) in Pinocchio, with the scenario's
  limit overrides and the free objects that events grasp appended as free-flyers
  (their mass then enters eq. 1 once held);
- :func:`initial_state`: the posture at t = 0, the base stood on its active contacts;
- :func:`object_shape`: a world object's shape as the simulator's value.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from lqpscen.errors import CompileError
from lqpscen.maths.rotations import (
    matrix_to_quat,
    normalize_quat,
    quat_to_matrix,
    rotation_z,
    rpy_to_matrix,
)
from lqpscen.model import ContactPointSet, LimitOverride, Packages, Robot, State
from lqpscen.model.geometry import Sole
from lqpscen.model.objects import ObjectBody
from lqpscen.spec import models as sm
from lqpscen.spec.robots import DEFAULT_ROBOT_MODEL

if TYPE_CHECKING:
    from lqpscen.sim.world import Box, Cylinder, Sphere

FloatArray = NDArray[np.float64]

#: Depth (m) by which ``on_ground`` starts the lowest contact points inside the ground,
#: so that every standing contact touches from the first step whatever the rounding.
INITIAL_PENETRATION = 1e-4


def object_shape(o: sm.WorldObject) -> Box | Sphere | Cylinder:
    """A world object's shape (spec) as the simulator's shape value (m)."""
    from lqpscen.sim.world import Box, Cylinder, Sphere

    if o.shape.box is not None:
        return Box(size=o.shape.box)  # type: ignore[arg-type]
    if o.shape.sphere is not None:
        return Sphere(radius=o.shape.sphere)
    if o.shape.cylinder is not None:
        return Cylinder(radius=o.shape.cylinder.radius, length=o.shape.cylinder.length)
    # the language requires exactly one shape, so a validated spec never gets here
    raise CompileError(f"object '{o.name}' has no shape")  # pragma: no cover


def held_objects(scenario: sm.Scenario) -> list[ObjectBody]:
    """The free objects some event grasps, as bodies of the controller's model.

    Only those join the model: an object nobody holds never acts on the robot, so
    leaving it out keeps every other scenario's model (and trace) exactly as it was.
    Inertia: the uniform-density inertia of the shape, the same as the simulator's."""
    names = {g.point.split(".", 1)[0] for ev in scenario.events for g in (ev.grasp or [])} | {
        name for ev in scenario.events for name in (ev.release or [])
    }
    out: list[ObjectBody] = []
    for o in scenario.world.objects:
        if o.name not in names or o.fixed or o.mass is None:
            continue
        shape = object_shape(o)
        out.append(
            ObjectBody(
                o.name,
                float(o.mass),
                shape.inertia(float(o.mass)),
                points={k: np.asarray(v, dtype=float) for k, v in o.points.items()},
                position=np.asarray(o.pose.position, dtype=float),
                rotation=rpy_to_matrix(*o.pose.rpy),
            )
        )
    return out


def load_robot(scenario: sm.Scenario, base_dir: Path | None = None) -> Robot:
    """The scenario's robot in Pinocchio, with its limit overrides applied and the
    objects it may hold appended (:func:`held_objects`)."""
    spec = scenario.robot
    objects = held_objects(scenario)
    overrides = {
        joint: LimitOverride(
            q_min=None if lim.position is None else lim.position[0],
            q_max=None if lim.position is None else lim.position[1],
            v_max=lim.velocity,
            tau_max=lim.torque,
        )
        for joint, lim in spec.limits.items()
    }
    floating = spec.base == "floating"
    packages = Packages.from_spec(spec.packages, base_dir)
    if spec.urdf is not None:
        path = Path(spec.urdf).expanduser()
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        robot = Robot.from_urdf(
            path,
            floating_base=floating,
            limit_overrides=overrides,
            objects=objects,
            packages=packages,
        )
    else:
        robot = Robot.builtin(
            spec.builtin or DEFAULT_ROBOT_MODEL,
            floating_base=floating,
            limit_overrides=overrides,
            objects=objects,
            packages=packages,
        )
    if not floating and spec.initial_base != sm.InitialBase():
        # a fixed base is welded where initial_base says (on_ground does not apply)
        robot.place_fixed_base(spec.initial_base.position, rpy_to_matrix(*spec.initial_base.rpy))
    return robot


def contact_point_set(robot: Robot, contact: sm.Contact) -> ContactPointSet:
    """A contact's points on its body: listed, the corners of its sole, or from the robot
    (its profile's sole or the body's collision geometry, :meth:`Robot.contact_points`)."""
    sole = contact.sole
    return robot.contact_point_set(
        contact.body,
        contact.points,
        None if sole is None else Sole(sole.length, sole.width, tuple(sole.offset)),  # type: ignore[arg-type]
    )


def quat_xyzw(R: FloatArray) -> FloatArray:
    """The unit quaternion (x, y, z, w) of a rotation matrix."""
    return normalize_quat(matrix_to_quat(R))


def initial_state(scenario: sm.Scenario, robot: Robot) -> State:
    """The state at t = 0: the posture, and the base as ``robot.initial_base`` says (a
    fixed base was placed there by :func:`load_robot`).

    ``on_ground``: the posture is stood on the bodies of the initially active
    contacts (soles made flat), turned by ``rpy`` about the world z axis through
    the origin (only the yaw is used), moved to ``position``'s x, y, and lowered
    until the lowest active contact point is :data:`INITIAL_PENETRATION` below the
    ground height.
    """
    spec = scenario.robot
    base = spec.initial_base
    posture = robot.posture(spec.initial_posture)
    if not robot.floating_base:
        return robot.state_from_posture(posture)
    R_cmd = rpy_to_matrix(*base.rpy)
    if not base.on_ground:
        return robot.state_from_posture(posture, base.position, quat_xyzw(R_cmd))
    ground = scenario.simulation.ground.height
    active = [c for c in scenario.contacts.values() if c.active]
    if not active:
        raise CompileError(
            "robot.initial_base.on_ground needs at least one initially active contact "
            "(the bodies the robot stands on)"
        )
    # the soles are made flat from the contacts whose points come from a sole or the
    # collision geometry; contacts that list their own points only take part in the lowering
    feet = [contact_point_set(robot, c) for c in active if c.points is None]
    if feet:
        state = robot.standing_state(posture, feet=feet, ground_height=ground)
    else:
        state = robot.state_from_posture(posture)
    yaw = float(base.rpy[2])
    Rz = rotation_z(yaw)
    q = state.q.copy()
    R0 = quat_to_matrix(q[3:7])
    q[3:7] = quat_xyzw(Rz @ R0)
    q[:3] = Rz @ q[:3]
    q[0] += base.position[0]
    q[1] += base.position[1]
    turned = State(q, state.v.copy())
    # re-lower: the turn about z keeps heights, but be exact about the lowest point
    robot.update(turned)
    point_sets = [(cps.frame, cps.points) for cps in (contact_point_set(robot, c) for c in active)]
    lowest = min(
        float(np.min(robot.points_kinematics(frame, pts).positions[:, 2]))
        for frame, pts in point_sets
    )
    # a hair into the ground: points exactly at z = 0 would make whether a foot touches
    # at the first step a matter of the last bit (and runs on two machines part there)
    q[2] += ground - lowest - INITIAL_PENETRATION
    return State(q, np.zeros(robot.nv_robot))
