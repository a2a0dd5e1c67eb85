"""State mapping between Pinocchio's free-flyer coordinates and DART's FreeJoint.

Pinocchio (free-flyer root, the controller's convention, :class:`lqpscen.model.state.State`)::

    q_pin = [p (3), quat x y z w (4), joints (n)]
    v_pin = [v_B (3), ω_B (3), joint rates (n)]

where ``p`` is the base origin in the world, ``R`` = rotation of the quaternion (base
axes in world), and ``v_B``, ``ω_B`` the linear velocity of the base origin and the
angular velocity, both expressed in the *base* frame.

DART (FreeJoint root, URDF loader)::

    positions  = [log3(R) (3), p (3), joints (n)]   (rotation vector, axis × angle)
    velocities = [ω_W (3), ṗ (3), joint rates (n)]

with ``ω_W = R ω_B`` and ``ṗ = R v_B`` expressed in the *world* frame. Hence

    v_dart = T(R) v_pin,   T(R) = [[0, R, 0], [R, 0, 0], [0, 0, I]]

a configuration-dependent change of basis. Kinetic energy is invariant, so the mass
matrices satisfy ``M_pin = Tᵀ M_dart T``; the bias (Coriolis) vectors do *not* map the
same way because ``T`` varies with time (they differ by ``M_dart Ṫ v_pin``), which is
why the model is computed in Pinocchio only and just the state is mapped.

The joint part is passed through unchanged: DART's URDF loader and Pinocchio order
the actuated joints the same way (checked by name in :class:`DartSimulator`).
With a fixed base both vectors are the joint vectors and the maps are the identity.

The rotation vector is taken with norm at most π (``w >= 0``), so ``dart_to_pin(pin_to_dart(x))``
reproduces ``x`` to rounding, with the quaternion's sign made canonical (``w >= 0``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from lqpscen.errors import SimulationError

Vector = NDArray[np.float64]


def quat_to_rotation(quat_xyzw: Vector) -> Vector:
    """Rotation matrix (3×3) of a quaternion ``x y z w`` (normalised first).

    On Python floats: the control loop calls it every step and numpy's per-call
    overhead on 4-vectors dominates otherwise (15 µs → 3 µs).
    """
    x, y, z, w = np.asarray(quat_xyzw, dtype=np.float64).reshape(4).tolist()
    norm2 = x * x + y * y + z * z + w * w
    if not math.isfinite(norm2) or norm2 < 1e-24:
        raise SimulationError(f"quaternion {[x, y, z, w]} is not a rotation (norm {norm2**0.5})")
    s = 2.0 / norm2
    xx, yy, zz = s * x * x, s * y * y, s * z * z
    xy, xz, yz = s * x * y, s * x * z, s * y * z
    wx, wy, wz = s * w * x, s * w * y, s * w * z
    return np.array(
        [
            [1.0 - yy - zz, xy - wz, xz + wy],
            [xy + wz, 1.0 - xx - zz, yz - wx],
            [xz - wy, yz + wx, 1.0 - xx - yy],
        ]
    )


def rotation_to_quat(rotation: Vector) -> Vector:
    """Quaternion ``x y z w`` of a rotation matrix, with ``w >= 0`` (the canonical sign).

    Shepperd's method on the largest of ``w², x², y², z²`` (well conditioned everywhere);
    written on Python floats because the control loop calls it every step.
    """
    m = np.asarray(rotation, dtype=np.float64)
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = m.tolist()
    trace = m00 + m11 + m22
    if trace >= max(m00, m11, m22):
        s = 2.0 * math.sqrt(max(1.0 + trace, 0.0))
        w, x, y, z = 0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s
    elif m00 >= m11 and m00 >= m22:
        s = 2.0 * math.sqrt(max(1.0 + m00 - m11 - m22, 0.0))
        w, x, y, z = (m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s
    elif m11 >= m22:
        s = 2.0 * math.sqrt(max(1.0 + m11 - m00 - m22, 0.0))
        w, x, y, z = (m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s
    else:
        s = 2.0 * math.sqrt(max(1.0 + m22 - m00 - m11, 0.0))
        w, x, y, z = (m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if w < 0.0:
        norm = -norm
    return np.array([x / norm, y / norm, z / norm, w / norm])


def quat_to_rotvec(quat_xyzw: Vector) -> Vector:
    """Rotation vector (axis × angle, angle in [0, π]) of a quaternion ``x y z w``.

    Computed from the quaternion directly, ``θ = 2 atan2(|u|, w)`` with ``u = (x, y, z)``
    and ``w >= 0``, which stays accurate near θ = π where going through the rotation
    matrix (``log3``) loses digits.
    """
    quat = np.asarray(quat_xyzw, dtype=np.float64)
    norm = float(np.linalg.norm(quat))
    if not np.isfinite(norm) or norm < 1e-12:
        raise SimulationError(f"quaternion {quat.tolist()} is not a rotation (norm {norm})")
    x, y, z, w = (quat / norm).tolist()
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    u = math.sqrt(x * x + y * y + z * z)
    # 2 atan2(u, w) / u → 2 / w as u → 0 (w → 1): the series keeps tiny rotations exact.
    scale = 2.0 * math.atan2(u, w) / u if u > 1e-8 else 2.0 / w * (1.0 - u * u / 3.0)
    return np.array([x * scale, y * scale, z * scale])


def rotvec_to_quat(rotvec: Vector) -> Vector:
    """Quaternion ``x y z w`` (``w >= 0`` for angles up to π) of a rotation vector."""
    rx, ry, rz = np.asarray(rotvec, dtype=np.float64).tolist()
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    # sin(θ/2)/θ → 1/2 − θ²/48 as θ → 0
    scale = math.sin(0.5 * angle) / angle if angle > 1e-8 else 0.5 - angle * angle / 48.0
    return np.array([rx * scale, ry * scale, rz * scale, math.cos(0.5 * angle)])


def velocity_basis(rotation: Vector, nv: int) -> Vector:
    """``T(R)`` (nv×nv) with ``v_dart = T v_pin`` for a free-flyer root (see module doc)."""
    basis = np.zeros((nv, nv))
    basis[0:3, 3:6] = rotation
    basis[3:6, 0:3] = rotation
    basis[6:, 6:] = np.eye(nv - 6)
    return basis


def pin_to_dart(q: Vector, v: Vector, *, floating_base: bool = True) -> tuple[Vector, Vector]:
    """(q, v) in Pinocchio coordinates → (positions, velocities) of the DART skeleton."""
    q = np.asarray(q, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    if not floating_base:
        if q.shape != v.shape:
            raise SimulationError(f"fixed base: q has {q.size} entries and v {v.size}")
        return q.copy(), v.copy()
    if q.ndim != 1 or v.ndim != 1 or q.size < 7 or q.size != v.size + 1:
        raise SimulationError(
            f"free-flyer state needs nq = nv + 1 >= 7, got nq {q.size} and nv {v.size}"
        )
    rotation = quat_to_rotation(q[3:7])
    positions = np.empty(v.size)
    positions[0:3] = quat_to_rotvec(q[3:7])
    positions[3:6] = q[0:3]
    positions[6:] = q[7:]
    velocities = np.empty(v.size)
    velocities[0:3] = rotation @ v[3:6]
    velocities[3:6] = rotation @ v[0:3]
    velocities[6:] = v[6:]
    return positions, velocities


def dart_to_pin(
    positions: Vector, velocities: Vector, *, floating_base: bool = True
) -> tuple[Vector, Vector]:
    """(positions, velocities) of the DART skeleton → (q, v) in Pinocchio coordinates."""
    positions = np.asarray(positions, dtype=np.float64)
    velocities = np.asarray(velocities, dtype=np.float64)
    if positions.shape != velocities.shape or positions.ndim != 1:
        raise SimulationError(
            f"DART positions ({positions.size}) and velocities ({velocities.size}) differ in size"
        )
    if not floating_base:
        return positions.copy(), velocities.copy()
    if positions.size < 6:
        raise SimulationError(f"a FreeJoint state needs at least 6 entries, got {positions.size}")
    quat = rotvec_to_quat(positions[0:3])
    if quat[3] < 0.0:  # a rotation vector longer than π: same rotation, canonical sign
        quat = -quat
    rotation = quat_to_rotation(quat)
    q = np.concatenate((positions[3:6], quat, positions[6:]))
    v = velocities.copy()
    # [ω_W, ṗ] → [Rᵀ ṗ, Rᵀ ω_W] in one product: the (2, 3) block rows swap.
    v[0:6] = (velocities[0:6].reshape(2, 3) @ rotation)[::-1].reshape(6)
    return q, v
