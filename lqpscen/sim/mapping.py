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
Quaternions, rotation matrices and rotation vectors follow :mod:`lqpscen.maths.rotations`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from lqpscen.errors import GeometryError, SimulationError
from lqpscen.maths.rotations import quat_to_matrix, quat_to_rotvec, rotvec_to_quat

Vector = NDArray[np.float64]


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
    try:
        rotation = quat_to_matrix(q[3:7])
    except GeometryError as exc:
        raise SimulationError(f"base orientation: {exc}") from exc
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
    rotation = quat_to_matrix(quat)
    q = np.concatenate((positions[3:6], quat, positions[6:]))
    v = velocities.copy()
    # [ω_W, ṗ] → [Rᵀ ṗ, Rᵀ ω_W] in one product: the (2, 3) block rows swap.
    v[0:6] = (velocities[0:6].reshape(2, 3) @ rotation)[::-1].reshape(6)
    return q, v
