"""Time schedules of scalar task parameters (weights, stiffnesses, force weights).

A parameter starts at its initial value; each event that changes it appends a
:class:`Ramp` that starts *from the value the schedule has at the event's time*
and reaches ``to`` after ``over`` seconds with the chosen easing. Starting from
the current value is what keeps weights — hence the QP's solution and the
torques — continuous when an event fires in the middle of another transition
(paper §4.3). ``over = 0`` is a step change (what ``box_switch`` uses).

The value at time ``t`` is a pure function of ``t`` and of the ramps appended
so far; ramps are appended in non-decreasing start time by the event machinery.

Easings map the normalised time ``s ∈ [0, 1]`` to the interpolation parameter:

- ``linear``:     ``s``                                  (C⁰ at the ends)
- ``smoothstep``: ``3s² − 2s³``                          (C¹: zero slope at both ends)
- ``cosine``:     ``(1 − cos πs) / 2``                    (C¹)
- ``log``:        geometric interpolation ``a·(b/a)^s`` — equal *ratios* per unit
  time, the natural way to slide a weight across orders of magnitude (e.g.
  1e-3 → 1); both values must be > 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from lqpscen.errors import CompileError

EASINGS: tuple[str, ...] = ("linear", "smoothstep", "cosine", "log")


def ease(kind: str, s: float) -> float:
    """Interpolation parameter for normalised time ``s`` (clipped to [0, 1])."""
    s = min(1.0, max(0.0, s))
    if kind in ("linear", "log"):
        return s
    if kind == "smoothstep":
        return s * s * (3.0 - 2.0 * s)
    if kind == "cosine":
        return 0.5 * (1.0 - math.cos(math.pi * s))
    raise CompileError(f"unknown easing '{kind}' (valid: {', '.join(EASINGS)})")


@dataclass(frozen=True)
class Ramp:
    """From ``start`` at ``t0`` to ``end`` at ``t0 + duration`` (s), with an easing."""

    t0: float
    duration: float
    start: float
    end: float
    easing: str = "linear"

    def __post_init__(self) -> None:
        if self.duration < 0.0:
            raise CompileError(f"ramp duration must be >= 0 s, got {self.duration}")
        if self.easing not in EASINGS:
            raise CompileError(f"unknown easing '{self.easing}' (valid: {', '.join(EASINGS)})")
        if self.easing == "log" and (self.start <= 0.0 or self.end <= 0.0):
            raise CompileError(
                f"easing 'log' needs positive values, got {self.start} → {self.end}; "
                "use 'smoothstep' or 'cosine' to reach or leave 0"
            )

    def value(self, t: float) -> float:
        if t >= self.t0 + self.duration:
            return self.end
        if t <= self.t0:
            return self.start
        s = (t - self.t0) / self.duration
        if self.easing == "log":
            return self.start * (self.end / self.start) ** s
        return self.start + (self.end - self.start) * ease(self.easing, s)


@dataclass
class ScalarSchedule:
    """A scalar parameter over time: an initial value, then ramps appended by events."""

    initial: float
    ramps: list[Ramp] = field(default_factory=list)

    def value(self, t: float) -> float:
        """Value at ``t``: the last ramp that has started decides (ramps are time-ordered)."""
        if not self.ramps:
            return self.initial
        current = self.initial
        for ramp in self.ramps:
            if ramp.t0 > t:
                break
            current = ramp.value(t)
        return current

    def ramp_to(self, t0: float, to: float, over: float, easing: str = "linear") -> Ramp:
        """Append a ramp starting at ``t0`` from the current value (continuity)."""
        if self.ramps and t0 < self.ramps[-1].t0:
            raise CompileError(
                f"ramps must be appended in time order ({t0} s after {self.ramps[-1].t0} s)"
            )
        ramp = Ramp(t0=t0, duration=over, start=self.value(t0), end=to, easing=easing)
        self.ramps.append(ramp)
        return ramp

    def transitioning(self, t: float) -> bool:
        """True while a ramp of non-zero length is under way at ``t``."""
        return any(r.t0 <= t < r.t0 + r.duration for r in self.ramps)
