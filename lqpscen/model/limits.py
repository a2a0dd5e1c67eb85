"""Joint limits of the actuated joints: URDF values, a robot profile, user overrides."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lqpscen.errors import ModelError, unknown_name


@dataclass(frozen=True)
class LimitOverride:
    """Replacement limits of one joint; ``None`` keeps the value below it.

    Units: ``q_min``/``q_max`` rad (m for prismatic joints), ``v_max`` rad/s,
    ``tau_max`` N·m (N).
    """

    q_min: float | None = None
    q_max: float | None = None
    v_max: float | None = None
    tau_max: float | None = None


@dataclass(frozen=True)
class JointLimits:
    """Limits of the ``na`` actuated joints, in velocity order (``names``).

    ``q_min``, ``q_max`` (rad), ``v_max`` (rad/s, symmetric: |q̇| ≤ v_max) and
    ``tau_max`` (N·m, symmetric: |τ| ≤ tau_max), each (na,).
    """

    names: tuple[str, ...]
    q_min: NDArray[np.float64]
    q_max: NDArray[np.float64]
    v_max: NDArray[np.float64]
    tau_max: NDArray[np.float64]

    def of(self, joint: str) -> LimitOverride:
        """The four limits of one joint, as a (complete) ``LimitOverride``."""
        if joint not in self.names:
            raise ModelError(unknown_name("joint", joint, self.names))
        i = self.names.index(joint)
        return LimitOverride(
            float(self.q_min[i]), float(self.q_max[i]), float(self.v_max[i]), float(self.tau_max[i])
        )


def apply_overrides(
    limits: JointLimits, overrides: Mapping[str, LimitOverride], *, source: str
) -> JointLimits:
    """Return ``limits`` with ``overrides`` applied on top, checked for consistency.

    ``source`` names where the overrides come from, for error messages
    (e.g. ``"scenario"`` or ``"built-in iCub profile"``).
    Raises ModelError for an unknown joint, a non-finite or non-positive
    velocity/torque bound, or ``q_min >= q_max``.
    """
    q_min, q_max = limits.q_min.copy(), limits.q_max.copy()
    v_max, tau_max = limits.v_max.copy(), limits.tau_max.copy()
    for joint, ov in overrides.items():
        if joint not in limits.names:
            raise ModelError(
                f"{source}: limit override for " + unknown_name("joint", joint, limits.names)
            )
        i = limits.names.index(joint)
        for label, value in (
            ("q_min", ov.q_min),
            ("q_max", ov.q_max),
            ("v_max", ov.v_max),
            ("tau_max", ov.tau_max),
        ):
            if value is not None and not np.isfinite(value):
                raise ModelError(
                    f"{source}: limit {label} of joint '{joint}' is not finite: {value}"
                )
        if ov.q_min is not None:
            q_min[i] = ov.q_min
        if ov.q_max is not None:
            q_max[i] = ov.q_max
        if ov.v_max is not None:
            if ov.v_max <= 0:
                raise ModelError(f"{source}: v_max of joint '{joint}' must be > 0, got {ov.v_max}")
            v_max[i] = ov.v_max
        if ov.tau_max is not None:
            if ov.tau_max <= 0:
                raise ModelError(
                    f"{source}: tau_max of joint '{joint}' must be > 0, got {ov.tau_max}"
                )
            tau_max[i] = ov.tau_max
        if not q_min[i] < q_max[i]:
            raise ModelError(
                f"{source}: joint '{joint}' has q_min {q_min[i]:.6g} >= q_max {q_max[i]:.6g} rad"
            )
    return JointLimits(limits.names, q_min, q_max, v_max, tau_max)


def limits_from_arrays(
    names: Sequence[str],
    q_min: NDArray[np.float64],
    q_max: NDArray[np.float64],
    v_max: NDArray[np.float64],
    tau_max: NDArray[np.float64],
) -> JointLimits:
    """Build JointLimits from arrays (copied), checking that every bound is usable.

    A URDF joint without a ``<limit>`` gets Pinocchio's ±inf / 1.8e308 defaults;
    those are kept (the constraints then never bind) but a position range that is
    empty (``q_min >= q_max``) is refused.
    """
    names_t = tuple(names)
    arrays = [np.array(a, dtype=float) for a in (q_min, q_max, v_max, tau_max)]
    for a in arrays:
        if a.shape != (len(names_t),):
            raise ModelError(f"joint limit arrays must have shape ({len(names_t)},), got {a.shape}")
    bad = [n for n, lo, hi in zip(names_t, arrays[0], arrays[1], strict=True) if not lo < hi]
    if bad:
        raise ModelError(f"joints with an empty position range (q_min >= q_max): {', '.join(bad)}")
    return JointLimits(names_t, *arrays)
