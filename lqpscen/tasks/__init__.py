"""Tasks of the LQP controller (paper §3): one module per kind, a small class each."""

from lqpscen.tasks.base import FullTerm, Task, TaskTerm
from lqpscen.tasks.com import ComTask
from lqpscen.tasks.frame_orientation import FrameOrientationTask, orientation_error
from lqpscen.tasks.frame_pose import FramePoseTask, PoseReference
from lqpscen.tasks.frame_position import FramePositionTask
from lqpscen.tasks.posture import JointTask, PostureTask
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

TASK_CLASSES: dict[str, type[Task]] = {
    cls.kind: cls
    for cls in (
        PostureTask,
        JointTask,
        FramePositionTask,
        FrameOrientationTask,
        FramePoseTask,
        ComTask,
    )
}
"""Task classes by their ``kind``."""

__all__ = [
    "PROFILES",
    "TASK_CLASSES",
    "WAYPOINT_PROFILES",
    "Attached",
    "ComTask",
    "Fixed",
    "FixedRotation",
    "FramePoseTask",
    "FrameOrientationTask",
    "FramePositionTask",
    "FullTerm",
    "JointTask",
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
