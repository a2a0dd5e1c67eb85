"""Geometry with no robot in it: rotations and planar convex hulls.

The bottom layer of lqpscen: it depends on NumPy and :mod:`lqpscen.errors` only,
so every stage (model, sim, walk, trace, viz, tools) can use the one definition
of each convention (:mod:`lqpscen.maths.rotations` states them).
"""

from lqpscen.maths.hull import convex_hull, convex_hull_indices
from lqpscen.maths.rotations import (
    matrices_to_quats,
    matrix_to_quat,
    normalize_quat,
    quat_to_matrix,
    quat_to_rotvec,
    rotation_z,
    rotvec_to_quat,
    rpy_to_matrix,
)

__all__ = [
    "convex_hull",
    "convex_hull_indices",
    "matrices_to_quats",
    "matrix_to_quat",
    "normalize_quat",
    "quat_to_matrix",
    "quat_to_rotvec",
    "rotation_z",
    "rotvec_to_quat",
    "rpy_to_matrix",
]
