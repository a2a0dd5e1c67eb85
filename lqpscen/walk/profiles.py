"""Scalar interpolation profiles shared by the ZMP reference and the swing feet.

Each profile maps a normalised time ``tau`` in [0, 1] to a progress ``s`` in
[0, 1] and returns its first and second derivatives with respect to ``tau``
(divide by the phase duration ``T`` and ``T**2`` to get time derivatives).
Values of ``tau`` outside [0, 1] are clamped: the profile holds its end values
with zero derivatives, which is what a phase that is over or not begun needs.

``"even"`` is the one profile with a parameter, the blend fraction ``b`` ∈ (0, ½]:
a constant rate ``1/(1 − b)`` over the middle ``1 − 2b`` of the phase, reached and left
along a smoothstep of the rate over ``b`` at each end (:func:`even`). A quantity that
moves by ``Δ`` over ``T`` along it never changes faster than ``Δ/((1 − b) T)``
against ``15/8 Δ/T`` along the minimum-jerk profile, with the same zero rate and
acceleration at both ends (docs/simulation.md, talos_walk's load transfer).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lqpscen.errors import CompileError, unknown_name

Profile = Literal["linear", "min_jerk", "even"]
PROFILES: tuple[str, ...] = ("linear", "min_jerk", "even")

#: Blend fraction ``b`` of the ``"even"`` profile when none is given (-).
EVEN_BLEND = 0.25

FloatArray = NDArray[np.float64]


def check_profile(name: str, what: str) -> Profile:
    """Return ``name`` as a :data:`Profile`, or raise naming ``what`` and the choices."""
    if name == "linear":
        return "linear"
    if name == "min_jerk":
        return "min_jerk"
    if name == "even":
        return "even"
    raise CompileError(
        f"{what}: {unknown_name('profile', name, PROFILES)}; choose one of {', '.join(PROFILES)}"
    )


def min_jerk(tau: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Minimum-jerk progress ``s = 10 tau^3 - 15 tau^4 + 6 tau^5`` and ``ds, d2s``.

    Zero velocity and acceleration at both ends; ``s(1/2) = 1/2``.
    """
    t = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    inside = (np.asarray(tau) > 0.0) & (np.asarray(tau) < 1.0)
    s = t**3 * (10.0 + t * (-15.0 + 6.0 * t))
    ds = np.where(inside, 30.0 * t**2 * (1.0 - t) ** 2, 0.0)
    d2s = np.where(inside, 60.0 * t * (1.0 - t) * (1.0 - 2.0 * t), 0.0)
    return s, ds, d2s


def linear(tau: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Linear progress ``s = tau`` (``ds = 1`` inside the phase, 0 outside)."""
    raw = np.asarray(tau, dtype=float)
    s = np.clip(raw, 0.0, 1.0)
    ds = np.where((raw > 0.0) & (raw < 1.0), 1.0, 0.0)
    return s, ds, np.zeros_like(s)


def check_blend(blend: float, what: str) -> float:
    """Return ``blend`` if it is a valid blend fraction of :func:`even` (0 < b ≤ ½), or
    raise naming ``what``."""
    if not (0.0 < blend <= 0.5):
        raise CompileError(f"{what}: the blend fraction must be in (0, 0.5], got {blend}")
    return float(blend)


def even_scalar(tau: float, blend: float = EVEN_BLEND) -> tuple[float, float, float]:
    """Even-rate progress ``s`` and ``ds, d2s`` for one float (module docstring).

    With ``b = blend`` and the peak rate ``v = 1/(1 − b)``: on ``[0, b]``, ``x = tau/b``,
    ``s = v b (x³ − x⁴/2)``, ``ds = v (3x² − 2x³)``, ``d2s = 6 v x (1 − x)/b``; on
    ``[b, 1 − b]`` ``s = v (tau − b/2)``, ``ds = v``, ``d2s = 0``; on ``[1 − b, 1]`` the
    mirror image, ``s(tau) = 1 − s(1 − tau)``. ``s``, ``ds`` and ``d2s`` are continuous,
    ``ds`` and ``d2s`` vanish at both ends, ``s(1/2) = 1/2`` and ``max ds = v``."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    b = blend
    v = 1.0 / (1.0 - b)
    if tau > 0.5:
        s, ds, d2s = even_scalar(1.0 - tau, b)
        return 1.0 - s, ds, -d2s
    if tau >= b:
        return v * (tau - 0.5 * b), v, 0.0
    x = tau / b
    return v * b * x**3 * (1.0 - 0.5 * x), v * x * x * (3.0 - 2.0 * x), 6.0 * v * x * (1.0 - x) / b


def even(tau: ArrayLike, blend: float = EVEN_BLEND) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:func:`even_scalar` over an array of ``tau`` (the same arithmetic, vectorised)."""
    raw = np.asarray(tau, dtype=float)
    t = np.clip(raw, 0.0, 1.0)
    inside = (raw > 0.0) & (raw < 1.0)
    b = blend
    v = 1.0 / (1.0 - b)
    m = np.minimum(t, 1.0 - t)  # the distance to the nearer end; mirrored past 1/2
    x = np.clip(m / b, 0.0, 1.0)
    blending = m < b
    half = np.where(blending, v * b * x**3 * (1.0 - 0.5 * x), v * (m - 0.5 * b))
    first = t <= 0.5
    s = np.where(first, half, 1.0 - half)
    ds = np.where(inside, np.where(blending, v * x * x * (3.0 - 2.0 * x), v), 0.0)
    d2 = np.where(blending, 6.0 * v * x * (1.0 - x) / b, 0.0)
    d2s = np.where(inside, np.where(first, d2, -d2), 0.0)
    return s, ds, d2s


def progress(
    profile: Profile, tau: ArrayLike, blend: float = EVEN_BLEND
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Dispatch to :func:`linear`, :func:`min_jerk` or :func:`even` (with ``blend``)."""
    if profile == "even":
        return even(tau, blend)
    return min_jerk(tau) if profile == "min_jerk" else linear(tau)


def bump(tau: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Lift profile ``b = 64 tau^3 (1 - tau)^3`` and its derivatives.

    ``b(0) = b(1) = 0`` with zero first and second derivatives at both ends
    (triple roots), maximum exactly 1 at ``tau = 1/2`` and symmetric about it:
    a swing height ``h`` times ``b`` gives an apex of exactly ``h``.
    """
    raw = np.asarray(tau, dtype=float)
    t = np.clip(raw, 0.0, 1.0)
    u = 1.0 - t
    b = 64.0 * t**3 * u**3
    db = 192.0 * t**2 * u**2 * (u - t)
    # d/dt [t^2 u^2 (1 - 2t)] = 2t u^2 (1-2t) - 2 t^2 u (1-2t) - 2 t^2 u^2
    d2b = 192.0 * (2.0 * t * u * (u - t) ** 2 - 2.0 * t**2 * u**2)
    return b, db, d2b


def min_jerk_scalar(tau: float) -> tuple[float, float, float]:
    """:func:`min_jerk` for one float, without numpy (the control loop calls it every step)."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    u = 1.0 - tau
    return (
        tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau)),
        30.0 * tau * tau * u * u,
        60.0 * tau * u * (1.0 - 2.0 * tau),
    )


def bump_scalar(tau: float) -> tuple[float, float, float]:
    """:func:`bump` for one float, without numpy."""
    if tau <= 0.0 or tau >= 1.0:
        return 0.0, 0.0, 0.0
    u = 1.0 - tau
    return (
        64.0 * tau**3 * u**3,
        192.0 * tau * tau * u * u * (u - tau),
        192.0 * (2.0 * tau * u * (u - tau) ** 2 - 2.0 * tau * tau * u * u),
    )


def progress_scalar(profile: Profile, tau: float, blend: float = EVEN_BLEND) -> float:
    """Progress ``s`` of :func:`progress` for one float, without numpy."""
    if profile == "min_jerk":
        return min_jerk_scalar(tau)[0]
    if profile == "even":
        return even_scalar(tau, blend)[0]
    return min(max(tau, 0.0), 1.0)
