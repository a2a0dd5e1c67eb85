"""Rotations: unit quaternions, rotation matrices, roll-pitch-yaw angles, rotation vectors.

Conventions, the same everywhere in lqpscen:

- A quaternion is ``(x, y, z, w)``: vector part first, scalar last — the order of
  Pinocchio's free-flyer configuration ``q[3:7]``, of Eigen's ``coeffs()``, of the
  trace columns ``qx qy qz qw`` and of rerun. Hamilton's product, so ``q`` and
  ``-q`` are the same rotation ``R(q)``.
- A rotation matrix ``R`` maps a frame's axes to the world's: its columns are the
  frame's x, y, z axes in world coordinates, and ``R @ v`` turns a vector given in
  the frame into world coordinates.
- The quaternions returned have the canonical sign ``w ≥ 0`` (at ``w = 0``, a
  rotation by π, either sign may come out).
- Roll-pitch-yaw (rad) are URDF's and the scenario language's ``rpy``: rotations
  about the fixed world axes x (roll), then y (pitch), then z (yaw), that is
  ``R = Rz(yaw) · Ry(pitch) · Rx(roll)``.
- A rotation vector is axis × angle (rad), with the angle in [0, π]: DART's
  FreeJoint coordinates, Pinocchio's ``log3``.

The one-rotation functions compute on Python floats: the control loop calls them
every step, and NumPy's per-call overhead on 3- and 4-vectors would dominate
(15 µs against 3 µs for :func:`quat_to_matrix`). :func:`matrices_to_quats` is the
vectorised form for whole trajectories; it gives the same bits as
:func:`matrix_to_quat` row by row.

Errors: :class:`~lqpscen.errors.GeometryError` for a wrong shape or a quaternion
that cannot be normalised (norm below :data:`MIN_NORM`, or not finite). Callers
that know what the quaternion is re-raise it as their stage's error.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lqpscen.errors import GeometryError

FloatArray = NDArray[np.float64]

#: A quaternion shorter than this (1) is not a rotation: it cannot be normalised.
MIN_NORM = 1e-9


def _array(value: ArrayLike, shape: tuple[int, ...], what: str) -> FloatArray:
    array = np.asarray(value, dtype=np.float64)
    if array.shape != shape:
        raise GeometryError(f"{what} must have shape {shape}, got {array.shape}")
    return array


def normalize_quat(quat: ArrayLike) -> FloatArray:
    """``quat`` (x, y, z, w) divided by its norm; raises GeometryError when it has none."""
    q = _array(quat, (4,), "a quaternion (x, y, z, w)")
    norm = float(np.linalg.norm(q))
    if not math.isfinite(norm) or norm < MIN_NORM:
        raise GeometryError(f"quaternion {q.tolist()} cannot be normalised (norm {norm:.3g})")
    return q / norm


def quat_to_matrix(quat: ArrayLike) -> FloatArray:
    """Rotation matrix (3, 3) of a quaternion (x, y, z, w), which need not be unit.

    ``R = I + 2 w [u]× + 2 [u]×²`` for the unit quaternion ``(u, w)``, written with
    ``s = 2 / |q|²`` so that normalising costs no square root.
    """
    x, y, z, w = _array(quat, (4,), "a quaternion (x, y, z, w)").tolist()
    norm2 = x * x + y * y + z * z + w * w
    if not math.isfinite(norm2) or norm2 < MIN_NORM * MIN_NORM:
        raise GeometryError(
            f"quaternion {[x, y, z, w]} is not a rotation (norm {math.sqrt(norm2):.3g})"
        )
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


def matrix_to_quat(rotation: ArrayLike) -> FloatArray:
    """Unit quaternion (x, y, z, w), ``w ≥ 0``, of a rotation matrix (3, 3).

    Shepperd's method: of the four formulas, the one whose divisor is largest
    (from the largest of ``w², x², y², z²``, read off the trace and the diagonal)
    is used, so none divides by a number near 0. A matrix that is only nearly a
    rotation gives the quaternion of a nearby rotation; NaN in gives NaN out.
    """
    m = _array(rotation, (3, 3), "a rotation matrix")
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


def matrices_to_quats(rotations: ArrayLike) -> FloatArray:
    """Unit quaternions (N, 4) (x, y, z, w), ``w ≥ 0``, of rotation matrices (N, 3, 3).

    :func:`matrix_to_quat` vectorised: the same branch per matrix, the same
    operations in the same order, so the same bits.
    """
    m = np.asarray(rotations, dtype=np.float64)
    if m.ndim != 3 or m.shape[1:] != (3, 3):
        raise GeometryError(f"rotation matrices must have shape (N, 3, 3), got {m.shape}")
    m00, m01, m02 = m[:, 0, 0], m[:, 0, 1], m[:, 0, 2]
    m10, m11, m12 = m[:, 1, 0], m[:, 1, 1], m[:, 1, 2]
    m20, m21, m22 = m[:, 2, 0], m[:, 2, 1], m[:, 2, 2]
    trace = m00 + m11 + m22
    # argmax takes the first maximum: ties go to w, then x, then y, as in matrix_to_quat
    case = np.argmax(np.stack([trace, m00, m11, m22], axis=1), axis=1)
    w, x, y, z = (np.empty(len(m)) for _ in range(4))
    k = case == 0
    s = 2.0 * np.sqrt(np.maximum(1.0 + trace[k], 0.0))
    w[k], x[k], y[k], z[k] = (
        0.25 * s,
        (m21[k] - m12[k]) / s,
        (m02[k] - m20[k]) / s,
        (m10[k] - m01[k]) / s,
    )
    k = case == 1
    s = 2.0 * np.sqrt(np.maximum(1.0 + m00[k] - m11[k] - m22[k], 0.0))
    w[k], x[k], y[k], z[k] = (
        (m21[k] - m12[k]) / s,
        0.25 * s,
        (m01[k] + m10[k]) / s,
        (m02[k] + m20[k]) / s,
    )
    k = case == 2
    s = 2.0 * np.sqrt(np.maximum(1.0 + m11[k] - m00[k] - m22[k], 0.0))
    w[k], x[k], y[k], z[k] = (
        (m02[k] - m20[k]) / s,
        (m01[k] + m10[k]) / s,
        0.25 * s,
        (m12[k] + m21[k]) / s,
    )
    k = case == 3
    s = 2.0 * np.sqrt(np.maximum(1.0 + m22[k] - m00[k] - m11[k], 0.0))
    w[k], x[k], y[k], z[k] = (
        (m10[k] - m01[k]) / s,
        (m02[k] + m20[k]) / s,
        (m12[k] + m21[k]) / s,
        0.25 * s,
    )
    norm = np.sqrt(w * w + x * x + y * y + z * z)
    norm[w < 0.0] *= -1.0
    return np.stack([x / norm, y / norm, z / norm, w / norm], axis=1)


def rpy_to_matrix(roll: float, pitch: float, yaw: float) -> FloatArray:
    """Rotation matrix (3, 3) of roll-pitch-yaw angles (rad): ``Rz(yaw) · Ry(pitch) · Rx(roll)``."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rotation_z(yaw: float) -> FloatArray:
    """Rotation matrix (3, 3) of ``yaw`` rad about the z axis: ``rpy_to_matrix(0, 0, yaw)``."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def quat_to_rotvec(quat: ArrayLike) -> FloatArray:
    """Rotation vector (3,) (axis × angle, angle in [0, π] rad) of a quaternion (x, y, z, w).

    From the quaternion directly, ``θ = 2 atan2(|u|, w)`` with ``u = (x, y, z)`` and
    ``w ≥ 0``: accurate near θ = π, where going through the matrix (``log3``) loses
    digits. ``quat`` and ``-quat`` give the same vector.
    """
    x, y, z, w = normalize_quat(quat).tolist()
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    u = math.sqrt(x * x + y * y + z * z)
    # 2 atan2(u, w) / u → 2 / w as u → 0 (w → 1): the series keeps tiny rotations exact.
    scale = 2.0 * math.atan2(u, w) / u if u > 1e-8 else 2.0 / w * (1.0 - u * u / 3.0)
    return np.array([x * scale, y * scale, z * scale])


def rotvec_to_quat(rotvec: ArrayLike) -> FloatArray:
    """Unit quaternion (x, y, z, w) of a rotation vector (3,) (rad); ``w ≥ 0`` for angles up to π."""
    rx, ry, rz = _array(rotvec, (3,), "a rotation vector").tolist()
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    # sin(θ/2)/θ → 1/2 − θ²/48 as θ → 0
    scale = math.sin(0.5 * angle) / angle if angle > 1e-8 else 0.5 - angle * angle / 48.0
    return np.array([rx * scale, ry * scale, rz * scale, math.cos(0.5 * angle)])
