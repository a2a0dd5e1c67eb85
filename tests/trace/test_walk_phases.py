"""tools/walk_phases.py: the gait phases of a walk's rows, from its contact columns."""

from __future__ import annotations

from collections.abc import Callable
from types import ModuleType

import numpy as np


def test_rows_fall_in_the_gait_phase_their_contacts_and_the_ramp_say(
    tool_script: Callable[[str], ModuleType],
) -> None:
    walk_phases = tool_script("walk_phases")
    dt, n, ramp = 0.002, 600, 0.02  # ramp: 10 rows
    time = np.arange(n) * dt
    left = np.ones(n, dtype=bool)
    right = np.ones(n, dtype=bool)
    left[100:200] = False  # left swings, lands at row 200
    right[300:400] = False  # right lifts off at row 300 (a 100-row double support)
    phase, supports = walk_phases.classify(time, {"left": left, "right": right}, ramp)
    names = [walk_phases.PHASES[int(p)] for p in phase]
    assert supports == [walk_phases.DoubleSupport(200, 300, "left", "right")]
    assert set(names[:100]) == {"start"} and set(names[400:]) == {"stop"}
    assert set(names[100:200]) == {"single support"} == set(names[300:400])
    assert set(names[200:210]) == {"after touch-down"}
    assert set(names[210:290]) == {"DS middle"}
    # 290.. 299: t1 − t < ramp (row 290 is exactly 10 rows before: middle)
    assert names[290] == "DS middle" and set(names[291:300]) == {"before lift-off"}
