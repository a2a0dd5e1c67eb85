"""summary.json's ``disturbances`` on a trace whose CoM response is known in closed form.

The CoM's y after a push at t0 is ``c(s) = A s e^{-λ s}``, s = t − t0: its excursion peaks
at ``A / (λ e)`` (s = 1/λ) and its velocity ``A e^{-λ s}(1 − λ s)`` settles within the
tolerance at the last root of ``|ċ| = tol``, found here by bisection on the formula.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from lqpscen.trace.disturbances import ERROR_TOLERANCE, VELOCITY_TOLERANCE, disturbances_of
from lqpscen.trace.provenance import collect_provenance
from lqpscen.trace.reader import Trace
from lqpscen.trace.recorder import TraceRecorder, TraceSchema
from lqpscen.trace.writer import TraceWriter

DT = 0.002
T0, DURATION, FORCE = 1.0, 0.1, 50.0
A, LAM = 0.5, 6.0  # m/s, 1/s: the velocity undershoots by A e⁻² ≫ the tolerance
FEET = [
    np.array([(dx, y + dy, 0.0) for dx in (0.08, -0.08) for dy in (0.035, -0.035)])
    for y in (0.07, -0.07)
]
ZMP = (0.01, 0.02)  # m


def _trace(steps: int = 2000, lift_right_at: float | None = None) -> Trace:
    schema = TraceSchema(
        joints=("j",),
        tasks=("balance",),
        contacts={"left": 4, "right": 4},
        pushes=("shove", "never"),
    )
    writer = TraceWriter(schema.columns, collect_provenance("", "t.toml", {"dt": repr(DT)}))
    rec = TraceRecorder(schema, writer)
    for k in range(steps):
        t = k * DT
        s = max(t - T0, 0.0)
        y = A * s * math.exp(-LAM * s)
        on = T0 - 1e-9 <= t < T0 + DURATION - 1e-9
        right = 0.0 if lift_right_at is not None and t >= lift_right_at else 150.0
        push = np.zeros((2, 9))
        push[0, 1] = FORCE if on else 0.0
        rec.record(
            t,
            q=[0.0],
            v=[0.0],
            tau=[0.0],
            com=[0.0, y, 0.5],
            zmp=ZMP,
            contact_active=[1.0, 1.0],
            contact_fz=[150.0, right],
            contact_points=FEET,
            push=push,
            task_error=[abs(y)],  # a CoM task holding the CoM where it started
            task_weight=[1.0],
            task_level=[0.0],
            status=0,
        )
        rec.commit(0.0)
    return Trace.from_table(writer.to_table())


def _settle_time() -> float:
    """The last s where |ċ(s)| = tol (ċ decays monotonically in size after its minimum)."""
    vdot = lambda s: abs(A * math.exp(-LAM * s) * (1 - LAM * s))  # noqa: E731
    lo, hi = 2.0 / LAM, 3.0  # past the velocity's minimum at s = 2/λ, |ċ| decreases
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if vdot(mid) > VELOCITY_TOLERANCE else (lo, mid)
    return hi


def test_figures_match_the_closed_form() -> None:
    shove, never = disturbances_of(_trace())
    assert never.applied is False and never.start is None
    assert (
        shove.applied
        and shove.start == pytest.approx(T0)
        and shove.end == pytest.approx(T0 + DURATION)
    )
    assert shove.impulse == pytest.approx((0.0, FORCE * DURATION, 0.0), abs=1e-12)
    assert shove.window_end == pytest.approx(2000 * DT)
    assert shove.velocity_before == pytest.approx((0.0, 0.0), abs=1e-12)
    assert shove.max_com_excursion == pytest.approx(A / (LAM * math.e), rel=1e-4)
    # both feet loaded: x in ±0.08, y in ±0.105; the ZMP's nearest edge is x = 0.08
    assert shove.min_zmp_margin == pytest.approx(0.08 - ZMP[0], abs=1e-12)
    # the first row from which every velocity is within the tolerance, after the push's end
    expected = T0 + _settle_time() - (T0 + DURATION)
    assert shove.recovery_time == pytest.approx(expected, abs=2 * DT)
    assert shove.recovered is True
    json.dumps(shove.to_dict())  # summary.json holds it as it is


def test_against_a_com_task() -> None:
    """With the CoM task's error (here |c_y|): the excursion is its largest value, the
    recovery the last time it is beyond the tolerance, A s e^{-λ s} = 0.005 m past the peak."""
    (shove, _) = disturbances_of(_trace(), com_task="balance")
    assert shove.reference == "task:balance"
    assert shove.max_com_excursion == pytest.approx(A / (LAM * math.e), rel=1e-4)
    lo, hi = 1.0 / LAM, 3.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if A * mid * math.exp(-LAM * mid) > ERROR_TOLERANCE else (lo, mid)
    assert shove.recovery_time == pytest.approx(hi - DURATION, abs=2 * DT)
    assert shove.recovered is True
    # a task the trace does not have: the velocity definition
    (plain, _) = disturbances_of(_trace(), com_task="nope")
    assert plain.reference == "pre-push velocity"


def test_single_support_margin_and_failure() -> None:
    trace = _trace(lift_right_at=1.5)
    (shove, _) = disturbances_of(trace, failed_at=1.8)
    # the right foot unloaded: the polygon is the left sole, y in [0.035, 0.105]; the ZMP
    # at y = 0.02 lies 0.015 outside it
    assert shove.min_zmp_margin == pytest.approx(-(0.035 - ZMP[1]), abs=1e-12)
    assert shove.recovered is False  # the run failed inside the window


def test_no_pushes_no_disturbances() -> None:
    schema = TraceSchema(joints=("j",))
    writer = TraceWriter(schema.columns, collect_provenance("", "t.toml", {}))
    assert disturbances_of(Trace.from_table(writer.to_table())) == []


def test_a_push_starting_and_stopping_are_continuity_instants() -> None:
    from lqpscen.trace.continuity import instants

    found = [(i.row, i.what) for i in instants(_trace()) if i.what.startswith("push")]
    assert found == [(500, "push shove on"), (550, "push shove off")]
