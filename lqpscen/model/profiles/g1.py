"""The built-in ``g1`` profile: Unitree G1 (29 DoF, rev. 1.0) from example-robot-data.

``g1_29dof_rev_1_0.urdf``: legs 6 joints each, waist 3, arms 7 each; 33 kg. Limits:
the URDF's efforts and velocities are Unitree's ratings, none is replaced. Feet: each
ankle roll link collides through four small spheres (radius 5 mm) 3 cm below the
ankle, whose lowest points are the contact points; the walk steers the ankle roll
links themselves (the URDF has no sole frame). No SRDF is shipped.
"""

from __future__ import annotations

from pathlib import Path

from lqpscen.model.profiles.base import FootProfile, RobotProfile, installed_file


def g1_urdf_path() -> Path:
    """Path of ``g1_29dof_rev_1_0.urdf`` installed by example-robot-data."""
    return installed_file(
        "example-robot-data", "example-robot-data/robots/g1_description/urdf/g1_29dof_rev_1_0.urdf"
    )


PROFILE = RobotProfile(
    name="g1",
    summary="Unitree G1 (example-robot-data g1_29dof_rev_1_0, 29 joints, 33 kg); feet "
    "left_ankle_roll_link / right_ankle_roll_link (four sphere contacts each), walk frames "
    "the same links",
    urdf=g1_urdf_path,
    feet={
        "left": FootProfile("left_ankle_roll_link", "left_ankle_roll_link"),
        "right": FootProfile("right_ankle_roll_link", "right_ankle_roll_link"),
    },
)
