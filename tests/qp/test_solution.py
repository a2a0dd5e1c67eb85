"""The solution's totals over its levels."""

from __future__ import annotations

import numpy as np

from lqpscen.qp import LevelReport, Solution


def test_totals_sum_the_levels() -> None:
    reports = [
        LevelReport("level 0", "solved", 3, 0.25, 1.0, 0.5, 62, 18, 64),
        LevelReport("level 1", "solved", 0, 0.125, 2.0, 1.5, 62, 21, 64),
    ]
    sol = Solution(np.zeros(2), np.zeros(1), {}, {}, {}, np.zeros(2), reports, [], np.zeros(2), 0.0)
    assert sol.solve_ms == 0.375 and sol.iterations == 3 and sol.forces == {}
