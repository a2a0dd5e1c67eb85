"""Schedules: continuity of weights across interpolations, exact end values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lqpscen.compile.schedule import EASINGS, Ramp, ScalarSchedule, ease
from lqpscen.errors import CompileError


@pytest.mark.parametrize("kind", ["linear", "smoothstep", "cosine"])
def test_easing_end_points_and_monotone(kind: str) -> None:
    s = np.linspace(0.0, 1.0, 1001)
    v = np.array([ease(kind, x) for x in s])
    assert v[0] == 0.0 and v[-1] == pytest.approx(1.0, abs=1e-15)
    assert np.all(np.diff(v) >= -1e-15)


@pytest.mark.parametrize("kind", ["smoothstep", "cosine"])
def test_c1_easings_have_zero_slope_at_ends(kind: str) -> None:
    h = 1e-6
    assert (ease(kind, h) - ease(kind, 0.0)) / h == pytest.approx(0.0, abs=1e-5)
    assert (ease(kind, 1.0) - ease(kind, 1.0 - h)) / h == pytest.approx(0.0, abs=1e-5)


def test_log_ramp_is_geometric() -> None:
    r = Ramp(t0=1.0, duration=2.0, start=1e-3, end=1.0, easing="log")
    assert r.value(2.0) == pytest.approx(math.sqrt(1e-3))
    assert r.value(1.0) == 1e-3 and r.value(3.0) == 1.0
    with pytest.raises(CompileError, match="positive"):
        Ramp(t0=0.0, duration=1.0, start=0.0, end=1.0, easing="log")


def test_unknown_easing_lists_valid_choices() -> None:
    with pytest.raises(CompileError) as err:
        Ramp(t0=0.0, duration=1.0, start=0.0, end=1.0, easing="cubic")
    for name in EASINGS:
        assert name in str(err.value)


@pytest.mark.parametrize("kind", EASINGS)
def test_schedule_is_continuous_when_a_ramp_interrupts_another(kind: str) -> None:
    sched = ScalarSchedule(initial=0.5)
    sched.ramp_to(1.0, to=2.0, over=1.0, easing=kind)
    sched.ramp_to(1.5, to=0.1, over=0.5, easing=kind)  # starts mid-way through the first
    t = np.arange(0.0, 3.0, 1e-4)
    v = np.array([sched.value(x) for x in t])
    # a continuous function sampled at 1e-4 s has small steps; the largest slope here is
    # bounded by (2 - 0.1) / 0.5 * 1.5 (smoothstep's peak slope factor) ≈ 5.7 /s
    assert np.max(np.abs(np.diff(v))) < 1e-3
    assert sched.value(0.9) == 0.5
    assert sched.value(3.0) == pytest.approx(0.1)
    assert sched.transitioning(1.2) and not sched.transitioning(2.5)


def test_zero_length_ramp_is_a_step() -> None:
    sched = ScalarSchedule(initial=1.0)
    sched.ramp_to(2.0, to=3.0, over=0.0)
    assert sched.value(2.0 - 1e-12) == 1.0
    assert sched.value(2.0) == 3.0


def test_ramps_out_of_order_are_refused() -> None:
    sched = ScalarSchedule(initial=1.0)
    sched.ramp_to(2.0, to=3.0, over=0.0)
    with pytest.raises(CompileError, match="time order"):
        sched.ramp_to(1.0, to=0.0, over=0.5)
