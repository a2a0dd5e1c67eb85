"""External wrenches on the simulated robot: pushes the controller does not know of.

An :class:`ExternalWrench` is a force ``f`` (N) at a point ``p`` of a robot link
(m, in the link's frame) and a torque ``τ`` (N·m), both in world axes or in the
link's axes (``local``: they turn with the link), acting from ``start`` for
``duration`` (s) with a time profile ``s(u)``, ``u = (t − start) / duration``:

- ``constant``: ``s = 1`` — the impulse is ``f · duration`` (N·s);
- ``half_sine``: ``s = sin(π u)`` — peak ``f``, impulse ``2/π · f · duration``.

The simulator applies ``s(t) · (f, τ)`` at every integration step ``[t_k, t_k + h)``,
``s`` evaluated at the step's midpoint ``t_k + h/2`` (the midpoint rule: a constant push
starting on a step boundary with a duration that is a whole number of steps delivers
its impulse exactly; a half-sine within O(h²)). A step is pushed when its midpoint lies
in ``[start, start + duration)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lqpscen.errors import SimulationError

Vector = NDArray[np.float64]

#: The profiles of :func:`profile_scale`.
PROFILES: tuple[str, ...] = ("constant", "half_sine")


def profile_scale(profile: str, u: float) -> float:
    """The profile's factor at the fraction ``u`` of the push's duration (0 outside
    ``[0, 1)``)."""
    if not 0.0 <= u < 1.0:
        return 0.0
    if profile == "constant":
        return 1.0
    if profile == "half_sine":
        return math.sin(math.pi * u)
    raise SimulationError(f"unknown push profile '{profile}' (valid: {', '.join(PROFILES)})")


@dataclass(frozen=True)
class ExternalWrench:
    """A push on robot link ``link`` (see the module docstring): ``force`` (N) at
    ``point`` (m, link frame), ``torque`` (N·m), world axes or the link's (``local``),
    from ``start`` (s) for ``duration`` (s) with ``profile``; ``name`` labels it."""

    name: str
    link: str
    force: tuple[float, float, float]
    torque: tuple[float, float, float]
    point: tuple[float, float, float]
    local: bool
    start: float
    duration: float
    profile: str = "constant"

    def __post_init__(self) -> None:
        values = (*self.force, *self.torque, *self.point, self.start, self.duration)
        if not all(math.isfinite(x) for x in values):
            raise SimulationError(f"push '{self.name}': force, torque, point and times are finite")
        if self.duration <= 0:
            raise SimulationError(f"push '{self.name}': duration {self.duration} s is not > 0")
        profile_scale(self.profile, 0.5)  # an unknown profile fails here

    @property
    def end(self) -> float:
        return self.start + self.duration

    def scale(self, t: float) -> float:
        """The profile's factor at time ``t`` (s)."""
        return profile_scale(self.profile, (t - self.start) / self.duration)

    def step_scale(self, t: float, h: float) -> float:
        """The factor applied over the integration step ``[t, t + h)``: at its midpoint."""
        return self.scale(t + 0.5 * h)

    def mean_scale(self, t: float, n: int, h: float) -> float:
        """The mean factor over ``n`` integration steps of ``h`` from ``t``: what a control
        period of ``n · h`` receives, so that ``Σ mean · f · n · h`` is the impulse."""
        return sum(self.step_scale(t + k * h, h) for k in range(n)) / n

    def impulse(self) -> Vector:
        """The force's impulse (N·s, in the push's axes): ``f · ∫ s dt``."""
        factor = 1.0 if self.profile == "constant" else 2.0 / math.pi
        return np.asarray(self.force, dtype=np.float64) * factor * self.duration
