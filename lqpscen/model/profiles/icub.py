"""The built-in ``icub`` profile: icub-models' iCubGazeboV2_5 with realistic limits.

The URDF's torso, arm and neck ``<limit effort velocity>`` are placeholders
(50000 N·m, 50000 rad/s). The values below replace them. Sources:
- the iCub v2.5 motor/gearbox ratings (torso and shoulders are driven by
  harmonic-drive brushless motors rated a few tens of N·m at the joint, elbow
  about half that, the tendon-driven wrists and the neck a few N·m), i.e. the
  ranges the team agreed on (torso 20–40 N·m, shoulders 20–30, elbow ~15,
  wrists 2–5, neck 5–10, velocities 5–10 rad/s);
- cross-checked against the real-robot URDFs shipped in icub-models
  (``iCubGenova03``, ``iCubNancy01``), whose efforts are firmware peak settings
  (torso_pitch 36, shoulders 84/84/34, elbow 20, neck 20, wrists 0.45–0.65 N·m):
  the values here are continuous, not peak, ratings, so they are lower, except
  at the wrists where the peak settings would not hold the hand against gravity
  in the simulated model (whose hand masses differ from the real robot's).
Leg limits (37–55.5 N·m, 5.1–7.64 rad/s) and every position limit come from
the URDF. Scenario overrides are applied on top of this profile.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import icub_models

from lqpscen.model.limits import LimitOverride
from lqpscen.model.profiles.base import FootProfile, RobotProfile

ICUB_MODEL_NAME = "iCubGazeboV2_5"


def icub_urdf_path() -> Path:
    """Path of the iCubGazeboV2_5 URDF installed by icub-models."""
    return Path(icub_models.get_model_file(ICUB_MODEL_NAME))


def _side(prefix: str) -> dict[str, LimitOverride]:
    return {
        f"{prefix}_shoulder_pitch": LimitOverride(v_max=8.0, tau_max=30.0),
        f"{prefix}_shoulder_roll": LimitOverride(v_max=8.0, tau_max=30.0),
        f"{prefix}_shoulder_yaw": LimitOverride(v_max=8.0, tau_max=20.0),
        f"{prefix}_elbow": LimitOverride(v_max=10.0, tau_max=15.0),
        f"{prefix}_wrist_prosup": LimitOverride(v_max=10.0, tau_max=3.0),
        f"{prefix}_wrist_pitch": LimitOverride(v_max=10.0, tau_max=4.0),
        f"{prefix}_wrist_yaw": LimitOverride(v_max=10.0, tau_max=4.0),
    }


ICUB_LIMITS: Mapping[str, LimitOverride] = {
    "torso_pitch": LimitOverride(v_max=5.0, tau_max=36.0),
    "torso_roll": LimitOverride(v_max=5.0, tau_max=30.0),
    "torso_yaw": LimitOverride(v_max=5.0, tau_max=30.0),
    "neck_pitch": LimitOverride(v_max=8.0, tau_max=8.0),
    "neck_roll": LimitOverride(v_max=8.0, tau_max=8.0),
    "neck_yaw": LimitOverride(v_max=8.0, tau_max=8.0),
    **_side("l"),
    **_side("r"),
}
"""Built-in limits of the iCub's upper body (v_max rad/s, tau_max N·m)."""


PROFILE = RobotProfile(
    name="icub",
    summary="iCub (icub-models iCubGazeboV2_5, 32 joints, 33 kg) with realistic upper-body "
    "limits; feet l_foot / r_foot (sole boxes), walk frames l_sole / r_sole",
    urdf=icub_urdf_path,
    limits=ICUB_LIMITS,
    feet={"left": FootProfile("l_foot", "l_sole"), "right": FootProfile("r_foot", "r_sole")},
)
