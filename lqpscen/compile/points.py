"""Named points and orientations of the scenario, resolved at the current step.

A name is a robot frame (``l_hand``), a world object (``box``) or a named point of
an object (``box.left_handle``). Robot frames come from the controller's model
(updated at this step's state); objects from what the simulator measured this
step (:class:`~lqpscen.tasks.Observation`), or their initial pose before anything
was measured. Positions and velocities are in world axes (m, m/s; rad/s).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from lqpscen.errors import CompileError, unknown_name
from lqpscen.maths.rotations import rpy_to_matrix
from lqpscen.model import Robot
from lqpscen.spec import models as sm
from lqpscen.tasks import Observation

FloatArray = NDArray[np.float64]
ObjectState = tuple[FloatArray, FloatArray, FloatArray, FloatArray]


class WorldPoints:
    """Resolves names against the robot's model and the latest observation."""

    def __init__(self, scenario: sm.Scenario, robot: Robot) -> None:
        self.scenario = scenario
        self.robot = robot
        self.observation = Observation()

    def point(self, name: str) -> tuple[FloatArray, FloatArray]:
        """Position and velocity (world, m, m/s) of a robot frame, an object or an
        object point ('box.left_handle'), as measured this step."""
        obj, _, pt = name.partition(".")
        spec = self.scenario.world.object(obj)
        if spec is None:
            pose = self.robot.frame_pose(name)
            return pose.translation.copy(), self.robot.frame_velocity(name)[:3].copy()
        p, R, v, w = self.object(obj)
        if not pt:
            return p, v
        if pt not in spec.points:
            raise CompileError(unknown_name(f"point of object '{obj}'", pt, spec.points))
        r = R @ np.asarray(spec.points[pt], dtype=float)
        return p + r, v + np.cross(w, r)

    def rotation(self, name: str) -> tuple[FloatArray, FloatArray]:
        """Rotation and angular velocity (world) of a robot frame or an object."""
        if self.scenario.world.object(name) is not None:
            _, R, _, w = self.object(name)
            return R, w
        pose = self.robot.frame_pose(name)
        return pose.rotation.copy(), self.robot.frame_velocity(name)[3:].copy()

    def object(self, name: str) -> ObjectState:
        """An object's (position, rotation, linear velocity, angular velocity), world axes."""
        measured = self.observation.objects.get(name)
        if measured is not None:
            return measured
        spec = self.scenario.world.object(name)
        if spec is None:
            raise CompileError(
                unknown_name("object", name, [o.name for o in self.scenario.world.objects])
            )
        zero = np.zeros(3)
        return (
            np.asarray(spec.pose.position, dtype=float),
            rpy_to_matrix(*spec.pose.rpy),
            zero,
            zero,
        )
