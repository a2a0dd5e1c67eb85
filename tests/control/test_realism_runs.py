"""The model-error, sensing and actuation scenarios run; same seed, same trace; the
traces of scenarios without them keep their columns. Short durations (≤ 0.3 s)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lqpscen import spec
from lqpscen.control.loop import trace_schema
from lqpscen.control.result import RunOptions
from lqpscen.control.run import compile_scenario, run_scenario, sim_objects
from lqpscen.trace import columns as C
from lqpscen.trace.reader import Trace

from .conftest import SCENARIOS  # type: ignore[import-not-found]


def _run(name: str, out: Path, duration: float) -> Trace:
    sc = spec.load(SCENARIOS / name)
    result = run_scenario(
        sc, out, options=RunOptions(duration=duration), recording=False, plots=False
    )
    assert result.result.status == "ok", result.result.failure
    return Trace.load(result.trace)


def test_box_heavy_simulates_4_kg_where_the_controller_believes_3(tmp_path: Path) -> None:
    sc = spec.load(SCENARIOS / "box_heavy.toml")
    (box,) = [o for o in sim_objects(sc) if o.name == "box"]  # type: ignore[attr-defined]
    assert box.mass == 4.0  # type: ignore[attr-defined]
    assert [o.mass for o in sc.world.objects if o.name == "box"] == [3.0]
    trace = _run("box_heavy.toml", tmp_path / "run", 0.1)
    assert trace.provenance["seed"] == "0"


def test_stand_noisy_is_bit_identical_and_the_controller_reads_noise(
    tmp_path: Path,
) -> None:
    a = _run("stand_noisy.toml", tmp_path / "a", 0.1)
    b = _run("stand_noisy.toml", tmp_path / "b", 0.1)
    assert a.columns == b.columns
    for c in a.columns:
        if c not in C.TIMING_COLUMNS:
            np.testing.assert_array_equal(a.array(c), b.array(c), err_msg=c)
    assert a.provenance["seed"] == "7"
    error = a.array("sensed/q/l_knee") - a.array("q/l_knee")
    assert 0.0005 < error.std() < 0.002  # 1 mrad noise, 2-step delay at near rest
    # the robot stands: the true CoM barely moves
    assert np.ptp(a.array("com/x")) < 0.002


@pytest.mark.parametrize("name", ["stand_position.toml", "walk_position.toml"])
def test_position_scenarios_run_on_their_servos(name: str, tmp_path: Path) -> None:
    trace = _run(name, tmp_path / "run", 0.3)
    applied = trace.array("applied_tau/l_knee")
    assert np.all(np.isfinite(applied)) and np.any(applied != trace.array("tau/l_knee"))
    # the servos track their targets within a few mrad at the knees
    assert np.max(np.abs(trace.array("desired/q/l_knee") - trace.array("q/l_knee"))) < 0.02
    assert np.ptp(trace.array("com/x")) < 0.01


def test_scenarios_without_them_have_no_new_columns() -> None:
    program = compile_scenario(spec.load(SCENARIOS / "stand.toml"))
    columns = trace_schema(program).columns
    assert not [c for c in columns if c.startswith(("sensed/", "applied_tau/", "desired/"))]
    assert columns[-1] == "step_ms"


G1_POSITION = """
[scenario]
name = "g1_position"
duration = 1.0

[robot]
model = "g1"

[contacts.left_foot]
body = "left_ankle_roll_link"

[contacts.right_foot]
body = "right_ankle_roll_link"

[actuation]
mode = "position"
{gains}
"""


def test_g1_position_gains_come_from_the_profile_for_the_legs_only() -> None:
    from lqpscen.api import validate_text
    from lqpscen.control.realism import servo_gains
    from lqpscen.errors import SpecError

    with pytest.raises(SpecError) as info:
        validate_text(G1_POSITION.format(gains=""), "g1.toml")
    message = str(info.value)
    assert "17 have none (waist_yaw_joint" in message and "left_knee_joint" not in message
    upper = [
        "waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint",
        *(f"{s}_{j}_joint" for s in ("left", "right") for j in (
            "shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow",
            "wrist_roll", "wrist_pitch", "wrist_yaw",
        )),
    ]  # fmt: skip
    table = "[actuation.gains]\n" + "\n".join(f"{j} = {{ kp = 50.0, kd = 1.0 }}" for j in upper)
    program = compile_scenario(validate_text(G1_POSITION.format(gains=table), "g1.toml"))
    kp, kd = servo_gains(program)
    names = list(program.robot.joint_names)
    assert (kp[names.index("left_knee_joint")], kd[names.index("left_knee_joint")]) == (150, 4)
    assert (kp[names.index("right_ankle_roll_joint")], kd[names.index("left_hip_yaw_joint")]) == (
        40,
        2,
    )
    assert kp[names.index("waist_yaw_joint")] == 50.0
