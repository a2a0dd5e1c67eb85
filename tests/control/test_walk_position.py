"""walk_position.toml: the measured touch-down on open-loop position servos.

The controller reads its own integrated state (``actuation.feedback = "open_loop"``), in
which a foot that lands while its reference still descends keeps moving: eq. 5 alone
holds its velocity. The contacts' damping (``J v̇ + J̇ v = −K J v``,
lqpscen/constraints/contacts.py) brings it to rest (docs/simulation.md, "walk_position:
servos on the walk"). The first landing (planned at 1.6 s) in 1.75 s of DART."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lqpscen import spec
from lqpscen.api import validate_text
from lqpscen.control.keep import INPUTS_FILE, RecordedInputs
from lqpscen.control.result import RunOptions
from lqpscen.control.run import compile_scenario, run_scenario
from lqpscen.errors import SpecError
from lqpscen.trace.reader import Trace

from .conftest import SCENARIOS  # type: ignore[import-not-found]

WALK_POSITION = SCENARIOS / "walk_position.toml"
#: the left foot's first planned touch-down (s): 0.8 s standing, 0.2 s double support,
#: 0.6 s swing
PLANNED_TOUCH_DOWN = 1.6
DURATION = 1.75


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("walk_position")
    sc = spec.load(WALK_POSITION)
    result = run_scenario(
        sc, out, options=RunOptions(duration=DURATION), recording=False, plots=False
    )
    assert result.result.status == "ok", result.result.failure
    return out


def test_the_landing_foot_contact_comes_on_at_its_first_measured_touch(run: Path) -> None:
    trace = Trace.load(run / "trace.parquet")
    t = trace.array("time")
    active = trace.array("contact/left_foot/active") > 0.5
    fz = trace.array("contact/left_foot/fz")
    swing = (t > 1.1) & (t < 1.5)
    assert not active[swing].any() and np.all(fz[swing] == 0.0)  # in the air
    on = int(np.argmax(active & (t > 1.1)))
    touch = int(np.argmax((fz > 1.0) & (t > 1.1)))
    # early, with the servos' deflection, and switched on within a row of DART's touch
    assert t[on] < PLANNED_TOUCH_DOWN - 0.01
    assert 0 <= on - touch <= 1
    assert active[on:].all()


def test_the_controllers_landed_foot_comes_to_rest_on_its_ground(run: Path) -> None:
    program = compile_scenario(spec.load(WALK_POSITION))
    robot = program.robot
    (left,) = [c for c in program.contact_specs if c.name == "left_foot"]
    inputs = RecordedInputs.load(run / INPUTS_FILE)
    trace = Trace.load(run / "trace.parquet")
    t = inputs.time[: len(trace)]
    active = trace.array("contact/left_foot/active") > 0.5
    on = int(np.argmax(active & (t > 1.1)))
    heights, speeds = [], []
    for k in range(on, len(t)):
        robot.update(inputs.state(k))
        kin = robot.points_kinematics(left.frame, left.points)
        heights.append(kin.positions[:, 2])
        speeds.append(np.abs(kin.velocities[:, 2]).max())
    z = np.array(heights)
    # it landed moving down at about the approach speed (0.02 m/s) ...
    assert speeds[0] > 0.01
    # ... and comes to rest within ~0.05 s (K = 50 1/s), v/K below where it landed;
    # undamped it keeps that speed (23 mm/s, sinking 4.1 mm by 1.75 s)
    assert speeds[-1] < 1e-3
    assert np.all(z[-1] > z[0] - 0.001)
    assert np.ptp(z[-1]) < 1e-4  # flat


def test_an_undamped_contact_is_refused_with_the_key_to_set() -> None:
    text = WALK_POSITION.read_text().replace("damping = 50.0 # 1/s\n", "")
    with pytest.raises(SpecError) as err:
        validate_text(text, str(WALK_POSITION))
    message = str(err.value)
    assert "contacts.left_foot" in message and "contacts.right_foot" in message
    assert "damping" in message and "touch_down = 'planned'" in message
    # the planned touch-down needs no damping
    planned = 'contact_ramp = 0.1, touch_down = "planned" }'
    validate_text(text.replace("contact_ramp = 0.1 }", planned), str(WALK_POSITION))
