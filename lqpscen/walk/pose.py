"""Feet and their poses on flat ground.

A foot pose is the world position of a sole frame (m) and its yaw (rad, about
the world z axis): the walk keeps the soles flat, so roll and pitch are zero.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lqpscen.errors import CompileError, unknown_name
from lqpscen.maths.rotations import rotation_z

Foot = Literal["left", "right"]
FEET: tuple[Foot, Foot] = ("left", "right")

FloatArray = NDArray[np.float64]


def check_foot(name: str, what: str = "foot") -> Foot:
    """Return ``name`` as a :data:`Foot`, or raise naming ``what`` and the choices."""
    if name == "left":
        return "left"
    if name == "right":
        return "right"
    raise CompileError(f"{what}: {unknown_name('foot', name, FEET)}; choose 'left' or 'right'")


def other_foot(foot: Foot) -> Foot:
    """The foot that is not ``foot``."""
    return "right" if foot == "left" else "left"


def wrap_angle(angle: float) -> float:
    """``angle`` wrapped to (-pi, pi] (rad), so yaw blends take the short way round."""
    wrapped = math.remainder(angle, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


def as_vector(value: ArrayLike, sizes: tuple[int, ...], what: str) -> FloatArray:
    """``value`` as a finite 1-D float array whose length is one of ``sizes``."""
    try:
        array = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise CompileError(f"{what}: expected numbers, got {value!r}") from exc
    if array.size not in sizes or np.ndim(value) > 1:
        lengths = " or ".join(str(n) for n in sizes)
        raise CompileError(f"{what}: expected {lengths} numbers, got shape {np.shape(value)}")
    if not np.all(np.isfinite(array)):
        raise CompileError(f"{what}: values must be finite, got {array.tolist()}")
    return array


class FootPose:
    """World pose of a sole frame on flat ground (immutable).

    ``position`` (3,) in m, world frame; ``yaw`` in rad about world z.
    """

    __slots__ = ("_position", "_rotation", "_yaw")

    def __init__(self, position: ArrayLike, yaw: float = 0.0) -> None:
        xyz = as_vector(position, (3,), "foot pose position")
        xyz.flags.writeable = False
        if not math.isfinite(yaw):
            raise CompileError(f"foot pose yaw: must be finite, got {yaw}")
        self._position = xyz
        self._yaw = float(yaw)
        self._rotation = rotation_z(self._yaw)
        self._rotation.flags.writeable = False

    def __repr__(self) -> str:
        return f"FootPose(position={self._position.tolist()}, yaw={self._yaw})"

    @property
    def position(self) -> FloatArray:
        """(3,) world position of the sole frame (m), read-only."""
        return self._position

    @property
    def yaw(self) -> float:
        """Yaw about world z (rad)."""
        return self._yaw

    @property
    def rotation(self) -> FloatArray:
        """3x3 world rotation of the sole frame, read-only."""
        return self._rotation

    def to_world_xy(self, local_xy: ArrayLike) -> FloatArray:
        """World (x, y) of a point given in the sole frame's (x forward, y left) axes (m)."""
        local = np.asarray(local_xy, dtype=float)
        return self._position[:2] + self._rotation[:2, :2] @ local
