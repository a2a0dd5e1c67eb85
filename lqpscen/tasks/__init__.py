"""Tasks of the LQP controller (paper §3): the task interface, references, behaviours,
and one module per task kind, each registering itself (:mod:`lqpscen.spec.kinds`).

The kind modules — ``com``, ``cop``, ``force``, ``frame``, ``gaze``, ``joint``,
``momentum``, ``posture``, ``relative_frame`` — register their kind when imported;
the registry imports every module of this package on first use, so adding a kind is
one module here and nothing else (``docs/architecture.md``).
"""

from lqpscen.tasks.base import FullTerm, Task, TaskTerm
from lqpscen.tasks.behaviour import (
    Behaviour,
    BehaviourStep,
    BehaviourTask,
    ContactCommand,
    Observation,
)
from lqpscen.tasks.com import ComTask
from lqpscen.tasks.context import BuildContext
from lqpscen.tasks.frame import FrameSpec
from lqpscen.tasks.frame_orientation import FrameOrientationTask, orientation_error
from lqpscen.tasks.frame_pose import FramePoseTask, PoseReference
from lqpscen.tasks.frame_position import FramePositionTask
from lqpscen.tasks.joint import JointTask
from lqpscen.tasks.posture import PostureTask
from lqpscen.tasks.references import (
    PROFILES,
    WAYPOINT_PROFILES,
    Attached,
    Fixed,
    FixedRotation,
    Reference,
    RefSample,
    RotationTrajectory,
    RotationWaypoints,
    Trajectory,
    Waypoints,
    time_scaling,
)

__all__ = [
    "PROFILES",
    "WAYPOINT_PROFILES",
    "Attached",
    "Behaviour",
    "BehaviourStep",
    "BehaviourTask",
    "BuildContext",
    "ComTask",
    "ContactCommand",
    "Fixed",
    "FixedRotation",
    "FrameOrientationTask",
    "FramePoseTask",
    "FramePositionTask",
    "FrameSpec",
    "FullTerm",
    "JointTask",
    "Observation",
    "PoseReference",
    "PostureTask",
    "RefSample",
    "Reference",
    "RotationTrajectory",
    "RotationWaypoints",
    "Task",
    "TaskTerm",
    "Trajectory",
    "Waypoints",
    "orientation_error",
    "time_scaling",
]
