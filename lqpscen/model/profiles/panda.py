"""The built-in ``panda`` profile: Franka Emika Panda arm from example-robot-data.

``panda.urdf``: a fixed-base arm of 7 revolute joints and a hand of two prismatic
fingers (9 joints; 17.5 kg with the base link; the second finger mimics the first in the URDF,
the controller drives both), ``panda.srdf`` (the ``default`` state,
the self-collision pairs to ignore). Limits: the URDF's efforts and velocities are
Franka's ratings, none is replaced. The tool frame is ``panda_hand_tcp``, 0.1034 m
past the flange along the hand's z axis, between the fingertips. It has no feet: a
scenario gives ``robot.base = "fixed"``.
"""

from __future__ import annotations

from pathlib import Path

from lqpscen.model.profiles.base import RobotProfile, installed_file

_ROOT = "example-robot-data/robots/panda_description"

#: The frame a reach task drives: the point between the fingertips.
TOOL_FRAME = "panda_hand_tcp"


def panda_urdf_path() -> Path:
    """Path of ``panda.urdf`` installed by example-robot-data."""
    return installed_file("example-robot-data", f"{_ROOT}/urdf/panda.urdf")


def panda_srdf_path() -> Path:
    """Path of ``panda.srdf`` installed by example-robot-data."""
    return installed_file("example-robot-data", f"{_ROOT}/srdf/panda.srdf")


PROFILE = RobotProfile(
    name="panda",
    summary="Franka Emika Panda (example-robot-data panda, 7-joint arm and 2 fingers, fixed "
    "base), SRDF state default; tool frame panda_hand_tcp",
    urdf=panda_urdf_path,
    srdf=panda_srdf_path,
)
