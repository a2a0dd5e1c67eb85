"""The transition window and torque-step figures of ``tools/fig6_box.py`` (paper §4.3) on
synthetic torques: the lift's own jump is left out, a weight step inside the window is
found where it is, and a smooth ramp of the same total change gives a step smaller by
about its number of control steps."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
DT = 0.002  # s
LIFT = 1.5  # s
RAMP = 0.8  # s
CHANGE = 5.0  # N·m: what the importance change does to the torque in all


def _smoothstep(s: np.ndarray) -> np.ndarray:
    s = np.clip(s, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


@pytest.fixture(scope="module")
def signals() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Time and two runs' torques on two joints: both jump by 10 N·m at the lift (joint 0);
    then the smooth one changes joint 1 by CHANGE over the ramp, the other in one step at
    the ramp's middle."""
    t = np.arange(0.0, 3.0, DT)
    wobble = 0.01 * np.sin(2 * np.pi * t)
    lift = np.where(t >= LIFT - 1e-9, 10.0, 0.0)
    smooth = np.stack([lift + wobble, CHANGE * _smoothstep((t - LIFT) / RAMP)], axis=1)
    step = np.stack([lift + wobble, np.where(t >= LIFT + RAMP / 2 - 1e-9, CHANGE, 0.0)], axis=1)
    return t, smooth, step


def test_the_lift_is_left_out_and_the_step_found(signals, tool_script) -> None:  # type: ignore[no-untyped-def]
    tool = tool_script("fig6_box")
    t, smooth, step = signals
    start, end = tool.transition_window([(LIFT, LIFT + RAMP)], LIFT, 2 * DT, DT)
    assert (start, end) == pytest.approx((LIFT + 2 * DT, LIFT + RAMP))
    value, when, joint = tool.largest_step(t, step, start, end)
    assert (value, joint) == (pytest.approx(CHANGE), 1)
    assert when == pytest.approx(LIFT + RAMP / 2)
    # with the lift inside the window its 10 N·m jump is what the figure finds
    assert tool.largest_step(t, step, LIFT - DT, end)[:2] == (
        pytest.approx(10.0, abs=0.01),
        pytest.approx(LIFT),
    )


def test_a_smooth_ramp_spreads_the_same_change(signals, tool_script) -> None:  # type: ignore[no-untyped-def]
    tool = tool_script("fig6_box")
    t, smooth, step = signals
    start, end = tool.transition_window([(0.2, 0.4), (LIFT + DT, LIFT + RAMP)], LIFT, 2 * DT, DT)
    ramp, _, joint = tool.largest_step(t, smooth, start, end)
    assert joint == 1
    # smoothstep's largest slope is 1.5 / RAMP: the largest step is 1.5 CHANGE dt / RAMP
    assert ramp == pytest.approx(1.5 * CHANGE * DT / RAMP, rel=1e-3)
    jump = tool.largest_step(t, step, start, end)[0]
    assert jump / ramp == pytest.approx(RAMP / (1.5 * DT), rel=1e-3)
    assert jump / ramp >= tool.RATIO_GOAL


def test_no_ramp_at_the_lift_and_an_empty_window_are_reported(
    tool_script: Callable[[str], ModuleType],
) -> None:
    tool = tool_script("fig6_box")
    with pytest.raises(ValueError, match="no weight ramp starts at the lift"):
        tool.transition_window([(0.2, 0.4), (LIFT + 0.1, LIFT + RAMP)], LIFT, 2 * DT, DT)
    t = np.arange(0.0, 1.0, DT)
    value, when, joint = tool.largest_step(t, np.ones((len(t), 2)), 2.0, 3.0)
    assert value == 0.0 and math.isnan(when) and joint == -1
