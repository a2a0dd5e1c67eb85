"""The built-in ``talos`` profile: PAL Robotics' TALOS from example-robot-data.

``talos_reduced.urdf`` (32 joints: torso 2, head 2, arms 7 + gripper 1 each, legs 6
each; 90 kg) and ``talos.srdf`` (the ``half_sitting`` state, the self-collision pairs
to ignore). Limits: the URDF's efforts and velocities are PAL's ratings (the arms'
continuous ones, below the peak values of ``talos_full_v2.urdf``), so none is
replaced. Feet: the ankle links ``leg_left_6_link`` / ``leg_right_6_link`` collide
with a mesh whose bottom is flat to 1 mm over 0.195 × 0.117 m, 0.1074 m below the ankle
(its edges are rounded up by ~2 mm); the profile's soles are that rectangle, measured
on ``ankle_X_collision.stl`` as :func:`lqpscen.model.geometry.support_rectangle` finds
it (the mesh is not symmetric: the outer side is wider). The sole frames
``left_sole_link`` / ``right_sole_link`` sit 0.107 m below the ankle.
"""

from __future__ import annotations

from pathlib import Path

from lqpscen.model.geometry import Sole
from lqpscen.model.profiles.base import FootProfile, RobotProfile, installed_file

_ROOT = "example-robot-data/robots/talos_data"


def talos_urdf_path() -> Path:
    """Path of ``talos_reduced.urdf`` installed by example-robot-data."""
    return installed_file("example-robot-data", f"{_ROOT}/robots/talos_reduced.urdf")


def talos_srdf_path() -> Path:
    """Path of ``talos.srdf`` installed by example-robot-data."""
    return installed_file("example-robot-data", f"{_ROOT}/srdf/talos.srdf")


PROFILE = RobotProfile(
    name="talos",
    summary="PAL TALOS (example-robot-data talos_reduced, 32 joints, 90 kg), SRDF state "
    "half_sitting; feet leg_left_6_link / leg_right_6_link, walk frames left_sole_link / "
    "right_sole_link",
    urdf=talos_urdf_path,
    srdf=talos_srdf_path,
    feet={
        "left": FootProfile("leg_left_6_link", "left_sole_link"),
        "right": FootProfile("leg_right_6_link", "right_sole_link"),
    },
    soles={
        "leg_left_6_link": Sole(0.195, 0.117, (-0.0055, 0.0034, -0.1074)),
        "leg_right_6_link": Sole(0.195, 0.117, (-0.0055, -0.0034, -0.1074)),
    },
)
