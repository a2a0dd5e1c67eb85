"""The capture point and the largest push a stance can absorb without stepping.

Linear inverted pendulum (LIPM): the CoM ``c`` at a constant height ``z_c`` above the
ground, no angular momentum about it, moves as ``c̈ = ω² (c − p)`` with the ZMP ``p``
in the support polygon and ``ω = √(g / z_c)`` (1/s). Its *instantaneous capture point*

    ξ = c + ċ / ω                                             (m, horizontal)

obeys ``ξ̇ = ω (ξ − p)``: the ZMP pushes ξ away from itself, so the CoM can be brought
to rest over the polygon if and only if ξ lies in it (no controller that keeps its feet
can do better). An impulse ``I`` (N·s) on a robot of mass ``m`` at rest with its CoM's
ground projection ``c₀`` changes the CoM velocity by ``Δċ = I / m``, so ξ reaches the
polygon's edge along the push's direction ``u`` when ``Δċ = ω d``, ``d`` the distance
from ``c₀`` along ``u`` to the edge (:func:`edge_distance`):

    I_cp = m ω d                                              (N·s)   (impulsive bound)

Assumptions: the LIPM (constant CoM height, no hip strategy: angular momentum about the
CoM unused), the robot at rest before the push, an instantaneous push, the ZMP free to
reach the polygon's edge (enough ankle torque and friction), the polygon unchanged (no
step, no foot tilting).

A push of finite duration ``T`` with constant force ``F`` lets the ZMP work during the
push too: with ``p`` held at the edge and ``e = (ξ − p)·u``, ``ė = ω e + F / (m ω)``
from ``e(0) = −d``, and ξ stays capturable iff ``e(T) ≤ 0``, i.e.

    I = F T ≤ m ω d · ωT e^{ωT} / (e^{ωT} − 1)               (N·s)   (finite-push bound)

which tends to ``I_cp`` as ``T → 0`` (:func:`finite_push_bound`).

A robot in motion (a walk) has ``ξ ≠ c``: an impulse moves ξ by ``I / (m ω)``, so the
bound is ``m ω d`` with ``d`` measured from ξ instead of ``c₀`` (:func:`push_bound` with
the CoM's velocity) — zero when ξ is already outside the polygon, which a walk's
single support allows, since the next step catches it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lqpscen.errors import GeometryError
from lqpscen.walk.support import convex_hull, signed_distance

FloatArray = NDArray[np.float64]

#: Standard gravity (m/s²).
GRAVITY = 9.81


def omega(com_height: float, gravity: float = GRAVITY) -> float:
    """The LIPM's natural frequency ``ω = √(g / z_c)`` (1/s), ``z_c`` (m) above the ground."""
    if not (com_height > 0.0 and gravity > 0.0):
        raise GeometryError(f"the CoM height ({com_height} m) and gravity must be positive")
    return math.sqrt(gravity / com_height)


def capture_point(com: ArrayLike, com_velocity: ArrayLike, w: float) -> FloatArray:
    """The instantaneous capture point ``ξ = c + ċ / ω`` (m, horizontal x y)."""
    c = np.asarray(com, dtype=np.float64)[:2]
    v = np.asarray(com_velocity, dtype=np.float64)[:2]
    return np.asarray(c + v / w)


def edge_distance(point: ArrayLike, polygon: ArrayLike, direction: ArrayLike) -> float:
    """Distance (m) from ``point`` (inside the convex ``polygon``, (m, 2+) vertices in any
    order) along ``direction`` (x y, any length) to the polygon's boundary."""
    hull = convex_hull(np.asarray(polygon, dtype=np.float64)[:, :2])
    if len(hull) < 3:
        raise GeometryError("the support polygon has no area (fewer than 3 distinct vertices)")
    p = np.asarray(point, dtype=np.float64)[:2]
    u = np.asarray(direction, dtype=np.float64)[:2]
    norm = float(np.linalg.norm(u))
    if not norm > 0.0:
        raise GeometryError("the push direction has no horizontal component")
    u = u / norm
    best = math.inf
    for i in range(len(hull)):
        a, b = hull[i], hull[(i + 1) % len(hull)]
        edge = b - a
        outward = np.array([edge[1], -edge[0]]) / float(np.linalg.norm(edge))  # CCW hull
        inside = float(outward @ (a - p))  # ≥ 0 when p is inside
        if inside < -1e-12:
            raise GeometryError(f"the point {p.tolist()} lies outside the support polygon")
        rate = float(outward @ u)
        if rate > 0.0:
            best = min(best, inside / rate)
    return best


def finite_push_bound(impulsive: float, w: float, duration: float) -> float:
    """The finite-push bound (N·s) for a constant push of ``duration`` (s) (module
    docstring): ``I_cp · ωT e^{ωT} / (e^{ωT} − 1)``."""
    x = w * duration
    if x <= 0.0:
        return impulsive
    return impulsive * x / -math.expm1(-x)


@dataclass(frozen=True)
class PushBound:
    """The capture-point bounds of a stance for a push along ``direction`` (unit, x y):
    ``impulse`` (N·s, instantaneous push) and ``finite`` (N·s, constant push of
    ``duration`` s); from ``mass`` (kg), ``omega`` (1/s) and ``distance`` (m, CoM to edge)."""

    direction: tuple[float, float]
    mass: float
    com_height: float
    omega: float
    distance: float
    impulse: float
    duration: float
    finite: float


def push_bound(
    mass: float,
    com: ArrayLike,
    ground_height: float,
    polygon: ArrayLike,
    direction: ArrayLike,
    duration: float = 0.0,
    gravity: float = GRAVITY,
    com_velocity: ArrayLike | None = None,
) -> PushBound:
    """The stance's capture-point bounds for a push along ``direction`` (module
    docstring): ``m ω d`` with ``ω = √(g / (c_z − ground))`` and ``d`` from the capture
    point ``ξ = c + ċ/ω`` (``com_velocity`` None: at rest, ξ the CoM's ground projection)
    along the push to the polygon's edge; ``d = 0`` when ξ is outside the polygon."""
    c = np.asarray(com, dtype=np.float64)
    w = omega(float(c[2]) - ground_height, gravity)
    u = np.asarray(direction, dtype=np.float64)[:2]
    u = u / float(np.linalg.norm(u))
    xi = c[:2] if com_velocity is None else capture_point(c, com_velocity, w)
    hull = convex_hull(np.asarray(polygon, dtype=np.float64)[:, :2])
    d = edge_distance(xi, hull, u) if signed_distance(xi, hull) >= 0.0 else 0.0
    impulsive = mass * w * d
    return PushBound(
        (float(u[0]), float(u[1])),
        float(mass),
        float(c[2]) - ground_height,
        w,
        d,
        impulsive,
        duration,
        finite_push_bound(impulsive, w, duration),
    )
