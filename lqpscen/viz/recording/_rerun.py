"""Building blocks shared by the recording's loggers: the timeline and primitive shapes."""

from __future__ import annotations

import math

import rerun as rr

from lqpscen.trace.reader import Trace

#: Length of the arrow of a force equal to the robot's weight (m): whatever the robot,
#: a foot carrying half of it draws a 0.17 m arrow.
WEIGHT_ARROW = 0.33

#: Standard gravity (m/s²) that turns the recorded ``robot_mass`` into a weight.
GRAVITY = 9.81

#: Length of a force arrow per newton (m/N) when the trace does not record the robot's
#: mass (traces written before it did): the iCub's, whose weight (~330 N) is 0.33 m.
FORCE_SCALE = 1e-3


def force_scale(trace: Trace) -> float:
    """Length of a force arrow per newton (m/N): ``WEIGHT_ARROW / (m g)`` for the mass m
    (kg) in the trace's ``robot_mass`` metadata, :data:`FORCE_SCALE` without a valid one."""
    try:
        mass = float(trace.metadata.get("robot_mass", "nan"))
    except ValueError:
        return FORCE_SCALE
    if not math.isfinite(mass) or mass <= 0.0:
        return FORCE_SCALE
    return WEIGHT_ARROW / (mass * GRAVITY)


#: The recording's one timeline: simulated time (s), from the trace's ``time`` column.
TIMELINE = "sim_time"


def time_index(trace: Trace) -> list[rr.TimeColumn]:
    """The ``send_columns`` index of a whole trace: one sample per step."""
    return [rr.TimeColumn(TIMELINE, duration=trace.time)]


def shape(kind: str, dims: tuple[float, ...], color: list[int] | None) -> rr.AsComponents:
    """A box (``dims`` = size), cylinder (radius, length along z) or sphere (radius)."""
    if kind == "box":
        return rr.Boxes3D(sizes=[dims], colors=color)
    if kind == "cylinder":
        return rr.Cylinders3D(radii=dims[0], lengths=dims[1], colors=color)
    return rr.Ellipsoids3D(radii=[dims[0]], colors=color)
