"""Free world objects in the controller's model (paper §5.2: a held box).

An object the robot may hold is a rigid body hanging from the universe by its own
free-flyer joint, appended to the robot's Pinocchio model after the robot's joints:

* ``q = (q_robot, p_o (3), quat_o x y z w (4), ...)`` and
  ``v = (v_robot, v_o (3, local), ω_o (3, local), ...)`` — each object adds 7
  position and 6 velocity coordinates, after the robot's;
* its body has the object's mass ``m`` (kg) and rotational inertia ``I`` (kg·m²)
  about its centre, which is the joint's origin (the frame ``<object>``); each
  named point is a frame ``<object>.<point>`` fixed on it (offset in the object's
  frame, m).

Because the free-flyer hangs from the universe, the mass matrix is block-diagonal:
``M = diag(M_robot, M_o)`` with ``M_o = diag(m I₃, I)`` (Pinocchio's spatial inertia
about the origin with the CoM at the origin), and ``h_o = (m Rᵀg⁻, ω × I ω)`` (the
gravity of the box in its own axes and the gyroscopic term, with ``v × m v`` for the
linear part). The object's 6 rows are unactuated. Nothing couples them to the robot
until a loop closure (eq. 8) between a hand and an object point adds ``J_relᵀ f`` to
both: then the box's weight and inertia enter the robot's equation of motion through
the closure forces, exactly as they would through a rigid grasp.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from lqpscen.errors import ModelError
from lqpscen.maths.rotations import matrix_to_quat

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ObjectBody:
    """A free rigid object for the controller's model.

    ``mass`` kg, ``inertia`` (3, 3) kg·m² about the centre in the object's axes,
    ``points`` name → offset (3,) m in the object's frame, ``position`` (3,) m and
    ``rotation`` (3, 3) the initial pose of the centre in the world."""

    name: str
    mass: float
    inertia: FloatArray
    points: Mapping[str, FloatArray] = field(default_factory=dict)
    position: FloatArray = field(default_factory=lambda: np.zeros(3))
    rotation: FloatArray = field(default_factory=lambda: np.eye(3))

    def __post_init__(self) -> None:
        if not (np.isfinite(self.mass) and self.mass > 0):
            raise ModelError(f"object '{self.name}': mass must be positive, got {self.mass!r} kg")
        inertia = np.asarray(self.inertia, dtype=float)
        if inertia.shape != (3, 3) or not np.allclose(inertia, inertia.T):
            raise ModelError(f"object '{self.name}': inertia must be a symmetric 3×3 matrix")
        object.__setattr__(self, "inertia", inertia)
        object.__setattr__(self, "position", np.asarray(self.position, dtype=float).reshape(3))
        object.__setattr__(self, "rotation", np.asarray(self.rotation, dtype=float).reshape(3, 3))
        object.__setattr__(
            self,
            "points",
            {k: np.asarray(v, dtype=float).reshape(3) for k, v in self.points.items()},
        )

    def configuration(self) -> FloatArray:
        """(7,) the initial free-flyer configuration ``(p, quat x y z w)``."""
        return np.concatenate((self.position, matrix_to_quat(self.rotation)))


@dataclass(frozen=True)
class ObjectJoint:
    """Where an object sits in the extended model: its joint id, the slices of its
    coordinates in q (7) and v (6), and its body frame id."""

    body: ObjectBody
    joint_id: int
    q: slice
    v: slice
    frame_id: int


def append_object(model: pin.Model, body: ObjectBody) -> ObjectJoint:
    """Append ``body`` to ``model`` (in place) as a free-flyer from the universe, with
    its inertia, its body frame ``<name>`` and a frame ``<name>.<point>`` per point."""
    taken = {f.name for f in model.frames} | set(model.names)
    new_names = [body.name, *(f"{body.name}.{p}" for p in body.points)]
    clash = [n for n in new_names if n in taken]
    if clash:
        raise ModelError(
            f"object '{body.name}': the name(s) {', '.join(clash)} are already frames or "
            "joints of the robot model"
        )
    nq, nv = model.nq, model.nv
    jid = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), f"{body.name}_root")
    model.appendBodyToJoint(
        jid, pin.Inertia(body.mass, np.zeros(3), body.inertia), pin.SE3.Identity()
    )
    joint_frame = model.addJointFrame(jid, 0)
    fid = model.addBodyFrame(body.name, jid, pin.SE3.Identity(), joint_frame)
    for point, offset in body.points.items():
        model.addFrame(
            pin.Frame(
                f"{body.name}.{point}",
                jid,
                fid,
                pin.SE3(np.eye(3), np.asarray(offset, dtype=float)),
                pin.FrameType.OP_FRAME,
            )
        )
    return ObjectJoint(body, jid, slice(nq, nq + 7), slice(nv, nv + 6), fid)
