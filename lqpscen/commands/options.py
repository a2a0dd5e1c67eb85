"""The checks of the commands' numeric options: each value is finite and in its range,
or a :class:`~lqpscen.errors.UsageError` naming the option and the range (exit 2).

The command line parses ``nan``, ``inf`` and ``1e308`` as numbers like any other; a
NaN compares false with every bound, so ``value <= 0`` alone lets it through. The
scenario file and the tolerance file refuse the same values (README).
"""

from __future__ import annotations

import math

from lqpscen.errors import TraceError, UsageError


def duration(value: float | None, option: str = "--duration") -> float | None:
    """None, or a simulated duration: a finite number of seconds > 0."""
    if value is not None and not (math.isfinite(value) and value > 0):
        raise UsageError(f"{option} must be a finite number of seconds > 0, got {value!r}")
    return value


def at_least_one_period(value: float | None, control_dt: float, option: str = "--duration") -> None:
    """A duration (already checked by :func:`duration`) covers at least one control period."""
    if value is not None and value < control_dt:
        raise UsageError(
            f"{option} {value!r} s is shorter than one control period "
            f"(controller.dt = {control_dt!r} s)"
        )


def time_point(value: float, end: float | None = None, option: str = "--at") -> float:
    """A time in the scenario: a finite number of seconds >= 0 (and <= ``end``)."""
    if not (math.isfinite(value) and value >= 0):
        raise UsageError(f"{option} must be a finite number of seconds >= 0, got {value!r}")
    if end is not None and value > end:
        raise UsageError(f"{option} {value!r} s is after the end of the scenario ({end!r} s)")
    return value


def tolerance(value: float | None, option: str) -> float | None:
    """None, or a tolerance: a finite number >= 0 (the tolerance file's rule)."""
    if value is None:
        return None
    from lqpscen.trace.diff import check_tolerance

    try:
        return check_tolerance(value, option)
    except TraceError as exc:
        raise UsageError(str(exc)) from None


def count(value: int, option: str) -> int:
    """A count: a whole number >= 0."""
    if value < 0:
        raise UsageError(f"{option} must be a whole number >= 0, got {value}")
    return value


__all__ = ["at_least_one_period", "count", "duration", "time_point", "tolerance"]
