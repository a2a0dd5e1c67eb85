"""The names a scenario may refer to on its robot, loaded with Pinocchio only.

Semantic validation needs joint, frame and body names and which bodies carry
collision geometry — not the dynamics. Joints and frames come from
``pinocchio.buildModelFromUrdf`` (the names the controller will see); bodies
with collision geometry come from the URDF's ``<collision>`` elements, read with
the standard XML parser: ``buildGeomFromUrdf`` would load about forty meshes
(≈1.2 s for the iCub) only to learn which links have geometry. Results are
cached per URDF within the process. DART is never imported here.
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from lqpscen.errors import ModelError

#: Built-in models: name → icub-models model name.
BUILTIN_MODELS: dict[str, str] = {"icub": "iCubGazeboV2_5"}


@dataclass(frozen=True)
class RobotNames:
    """Names on a robot model.

    ``joints``: actuated joints in model order; ``frames``: every Pinocchio frame
    (links, joints, sensor frames); ``bodies``: URDF links; ``collision_bodies``:
    links with at least one ``<collision>`` element; ``limits``: joint → (lower,
    upper) position limits from the URDF (rad)."""

    urdf: str
    joints: tuple[str, ...]
    frames: frozenset[str]
    bodies: frozenset[str]
    collision_bodies: frozenset[str]
    limits: dict[str, tuple[float, float]]


def builtin_urdf(name: str) -> str:
    """Path of a built-in model's URDF."""
    try:
        import icub_models
    except ImportError as exc:  # pragma: no cover - a declared dependency
        raise ModelError(f"built-in model '{name}' needs icub-models: {exc}") from None
    return str(icub_models.get_model_file(BUILTIN_MODELS[name]))


@functools.lru_cache(maxsize=8)
def robot_names(urdf: str, floating_base: bool = True) -> RobotNames:
    """Load the names of the robot in ``urdf`` (cached); raises ModelError."""
    path = Path(urdf)
    if not path.is_file():
        raise ModelError(f"URDF not found: {urdf}")
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise ModelError(f"cannot read URDF {urdf}: {exc}") from None
    bodies = frozenset(link.get("name", "") for link in root.iter("link"))
    collision = frozenset(
        link.get("name", "") for link in root.iter("link") if link.find("collision") is not None
    )
    import pinocchio as pin

    try:
        if floating_base:
            model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
        else:
            model = pin.buildModelFromUrdf(str(path))
    except (ValueError, RuntimeError) as exc:
        raise ModelError(f"Pinocchio cannot load URDF {urdf}: {exc}") from None
    first = 2 if floating_base else 1  # skip 'universe' (and the free-flyer 'root_joint')
    joints = tuple(str(n) for n in list(model.names)[first:])
    limits: dict[str, tuple[float, float]] = {}
    for j in range(first, model.njoints):
        jm = model.joints[j]
        if jm.nq == 1:
            lo = float(model.lowerPositionLimit[jm.idx_q])
            hi = float(model.upperPositionLimit[jm.idx_q])
            limits[str(model.names[j])] = (lo, hi)
    frames = frozenset(str(f.name) for f in model.frames)
    return RobotNames(str(path), joints, frames, bodies, collision, limits)
