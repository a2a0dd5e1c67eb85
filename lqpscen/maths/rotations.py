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

    Eigen's ``Quaternion(Matrix3)`` algorithm (Shepperd's: from the trace when it is
    positive, else from the largest diagonal entry, so nothing divides by a number
    near 0), operation for operation — the numbers equal ``pin.Quaternion(R)``'s to
    the last bit, up to the sign, which is then made canonical (an exact negation).
    Eigen sums the trace as ``m00 + (m11 + m22)``. A matrix that is only nearly a
    rotation gives the quaternion of a nearby rotation, not quite unit; NaN in gives
    NaN out.
    """
    m = _array(rotation, (3, 3), "a rotation matrix").tolist()
    t = m[0][0] + (m[1][1] + m[2][2])
    if t > 0.0:
        t = math.sqrt(t + 1.0)
        w = 0.5 * t
        t = 0.5 / t
        out = [(m[2][1] - m[1][2]) * t, (m[0][2] - m[2][0]) * t, (m[1][0] - m[0][1]) * t, w]
    else:
        i = 0
        if m[1][1] > m[0][0]:
            i = 1
        if m[2][2] > m[i][i]:
            i = 2
        j = (i + 1) % 3
        k = (j + 1) % 3
        t = math.sqrt(m[i][i] - m[j][j] - m[k][k] + 1.0)
        out = [0.0, 0.0, 0.0, 0.0]
        out[i] = 0.5 * t
        t = 0.5 / t
        out[3] = (m[k][j] - m[j][k]) * t
        out[j] = (m[j][i] + m[i][j]) * t
        out[k] = (m[k][i] + m[i][k]) * t
    q = np.array(out)
    return -q if q[3] < 0.0 else q


def matrices_to_quats(rotations: ArrayLike) -> FloatArray:
    """Unit quaternions (N, 4) (x, y, z, w), ``w ≥ 0``, of rotation matrices (N, 3, 3):
    :func:`matrix_to_quat` row by row (the same bits)."""
    m = np.asarray(rotations, dtype=np.float64)
    if m.ndim != 3 or m.shape[1:] != (3, 3):
        raise GeometryError(f"rotation matrices must have shape (N, 3, 3), got {m.shape}")
    if len(m) == 0:
        return np.empty((0, 4))
    return np.stack([matrix_to_quat(r) for r in m])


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
