"""The sweep table's figures (lqpscen/sweep/metrics.py) on synthetic traces whose
answers are known by construction."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lqpscen.sweep.metrics import MetricSpec, named_metric, standard_metrics, zmp_margins
from lqpscen.trace.continuity import continuity_of
from lqpscen.trace.reader import Trace

DT = 0.01


def _trace(n: int = 100, events: list[dict] | None = None, **cols: np.ndarray) -> Trace:
    data = {"time": np.arange(n) * DT, **cols}
    return Trace(data, events=events or [])


def _square(n: int, side: float = 1.0, active: float = 1.0) -> dict[str, np.ndarray]:
    """One contact with the four corners of a ``side`` square at the origin."""
    out = {"contact/foot/active": np.full(n, active)}
    for i, (x, y) in enumerate([(0, 0), (side, 0), (side, side), (0, side)]):
        out[f"contact/foot/p{i}/x"] = np.full(n, float(x))
        out[f"contact/foot/p{i}/y"] = np.full(n, float(y))
        out[f"contact/foot/p{i}/z"] = np.zeros(n)
    return out


def test_zmp_margin_is_the_signed_distance_to_the_support_edges() -> None:
    zx = np.array([0.5, 0.9, 1.5, 0.5, np.nan])
    zy = np.array([0.5, 0.5, 0.5, -0.3, 0.5])
    t = _trace(5, **_square(5), **{"zmp/x": zx, "zmp/y": zy})
    m = zmp_margins(t)
    np.testing.assert_allclose(m[:4], [0.5, 0.1, -0.5, -0.3], atol=1e-12)
    assert math.isnan(m[4])  # no ZMP: no margin
    # outside a corner: the distance to the corner
    t2 = _trace(1, **_square(1), **{"zmp/x": np.array([1.3]), "zmp/y": np.array([1.4])})
    assert zmp_margins(t2)[0] == pytest.approx(-0.5)
    # an inactive contact supports nothing
    t3 = _trace(1, **_square(1, active=0.0), **{"zmp/x": np.array([0.5]), "zmp/y": np.array([0.5])})
    assert math.isnan(zmp_margins(t3)[0])


def test_standard_metrics() -> None:
    n = 100
    err = np.linspace(1.0, 0.0, n)
    err[:10] = np.nan  # not evaluated at first
    tau = np.zeros(n)
    tau[50:] = 3.0  # one step of 3 N·m at row 50
    base_x, base_y = np.linspace(0, 0.3, n), np.linspace(0, 0.4, n)
    t = _trace(
        n,
        **{"task/reach/error": err, "tau/j1": tau, "tau/j2": -2 * tau},
        **{"base/x": base_x, "base/y": base_y, "base/z": np.ones(n)},
    )
    summary = {"continuity": continuity_of(t).to_dict()}
    m = standard_metrics(t, summary)
    e = err[10:]
    assert m["error_final/reach"] == pytest.approx(0.0)
    assert m["error_rms/reach"] == pytest.approx(math.sqrt(np.mean(e**2)))
    assert m["torque_step_elsewhere"] == pytest.approx(6.0)  # |Δτ| of j2
    assert math.isnan(m["torque_step_at_events"])  # no event
    assert m["peak_torque"] == pytest.approx(6.0)
    assert m["base_drift"] == pytest.approx(0.5)
    assert math.isnan(m["zmp_margin"])  # no ZMP column


def test_torque_step_in_an_event_window_leaves_the_grasp_instant_out() -> None:
    n = 200
    tau = np.zeros(n)
    tau[100:] += 5.0  # the grasp's jump, at its row (1.00 s)
    tau[130:] += 0.5  # a step in the transition that follows
    tau[190:] += 2.0  # a step after the window
    events = [{"time": 1.0, "event": "lift", "actions": ["grasp box.h with l_hand (weld)"]}]
    t = _trace(n, events=events, **{"tau/j": tau, "task/grab/error": np.linspace(1, 0, n)})

    def metric(**kw: object) -> float:
        return named_metric(t, MetricSpec.model_validate({"name": "m", **kw}))

    window = {"kind": "torque_step", "event": "lift", "start": 0.0, "end": 0.5}
    assert metric(**window) == pytest.approx(0.5)
    assert metric(**window, region="at_events") == pytest.approx(5.0)
    assert metric(**window, region="all") == pytest.approx(5.0)
    assert metric(kind="torque_step", region="all") == pytest.approx(5.0)
    assert metric(kind="torque_step") == pytest.approx(2.0)  # elsewhere, whole run
    assert metric(kind="peak_torque", event="lift", end=0.5) == pytest.approx(5.5)
    assert math.isnan(metric(kind="torque_step", event="never"))  # never fired: NaN
    grab = np.linspace(1, 0, n)[100:151]
    assert metric(kind="task_error", task="grab", event="lift", end=0.5, stat="max") == (
        pytest.approx(grab[0])
    )
    assert metric(kind="task_error", task="grab", event="lift", end=0.5, stat="final") == (
        pytest.approx(grab[-1])
    )


def test_a_task_error_metric_needs_its_task() -> None:
    with pytest.raises(ValueError, match="needs 'task'"):
        MetricSpec.model_validate({"name": "e", "kind": "task_error"})
