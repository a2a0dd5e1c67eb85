"""Building blocks shared by the recording's loggers: the timeline and primitive shapes."""

from __future__ import annotations

import rerun as rr

from lqpscen.trace.reader import Trace

#: Length of a force arrow per newton of force (m/N): the iCub's weight (~330 N) is 0.33 m.
FORCE_SCALE = 1e-3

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
