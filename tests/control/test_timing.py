"""The step timer of summary.json's ``timing.split_ms`` (lqpscen.control.timing)."""

from __future__ import annotations

import math

from lqpscen.control.timing import PARTS, StepTimes


def test_marks_charge_consecutive_parts_and_add_moves_time() -> None:
    times = StepTimes(3)
    for _ in range(5):  # two more than the capacity: dropped, not an error
        times.start()
        times.mark("model")
        sum(range(2000))  # some work charged to "assembly"
        times.mark("assembly")
        times.add("solve", 10**12, "assembly")  # more than it has: all of it moves
        times.commit()
    assert times.steps == 3
    summary = times.summary()
    assert list(summary) == list(PARTS)
    assert summary["assembly"]["median"] == 0.0
    assert summary["solve"]["median"] > 0.0
    assert summary["tasks"] == {"median": 0.0, "p95": 0.0}


def test_an_empty_run_has_no_figures() -> None:
    summary = StepTimes(0).summary()
    assert all(math.isnan(v["median"]) for v in summary.values())
