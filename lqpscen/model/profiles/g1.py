"""The built-in ``g1`` profile: Unitree G1 (29 DoF, rev. 1.0) from example-robot-data.

``g1_29dof_rev_1_0.urdf``: legs 6 joints each, waist 3, arms 7 each; 33 kg. Limits:
the URDF's efforts and velocities are Unitree's ratings, none is replaced. Feet: each
ankle roll link collides through four small spheres (radius 5 mm) 3 cm below the
ankle, whose lowest points are the contact points; the walk steers the ankle roll
links themselves (the URDF has no sole frame). No SRDF is shipped. Position servo
gains (``actuation.mode = "position"``): the legs' only, those Unitree's own legged-gym
training configuration for the G1 uses (hips 100, knee 150, ankles 40 N·m/rad;
damping 2, 4, 2 N·m·s/rad); the waist's and arms' must come from the scenario.
"""

from __future__ import annotations

from pathlib import Path

from lqpscen.model.profiles.base import FootProfile, RobotProfile, installed_file


def g1_urdf_path() -> Path:
    """Path of ``g1_29dof_rev_1_0.urdf`` installed by example-robot-data."""
    return installed_file(
        "example-robot-data", "example-robot-data/robots/g1_description/urdf/g1_29dof_rev_1_0.urdf"
    )


#: (kp N·m/rad, kd N·m·s/rad) of the leg joints' position servos (module docstring)
_LEG_GAINS = {
    "hip_pitch": (100.0, 2.0),
    "hip_roll": (100.0, 2.0),
    "hip_yaw": (100.0, 2.0),
    "knee": (150.0, 4.0),
    "ankle_pitch": (40.0, 2.0),
    "ankle_roll": (40.0, 2.0),
}

PROFILE = RobotProfile(
    name="g1",
    summary="Unitree G1 (example-robot-data g1_29dof_rev_1_0, 29 joints, 33 kg); feet "
    "left_ankle_roll_link / right_ankle_roll_link (four sphere contacts each), walk frames "
    "the same links",
    urdf=g1_urdf_path,
    position_gains={
        f"{side}_{joint}_joint": gains
        for side in ("left", "right")
        for joint, gains in _LEG_GAINS.items()
    },
    feet={
        "left": FootProfile("left_ankle_roll_link", "left_ankle_roll_link"),
        "right": FootProfile("right_ankle_roll_link", "right_ankle_roll_link"),
    },
)
