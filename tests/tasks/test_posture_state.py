"""SRDF states in the language: a posture task's target, and the errors for a state
that does not exist or a robot without an SRDF; names that do not exist on the robot
list the valid ones."""

from __future__ import annotations

import numpy as np
import pytest

from lqpscen import api
from lqpscen.control.run import compile_scenario
from lqpscen.errors import ModelError, SpecError, valid_names
from lqpscen.model import Robot

TALOS = """
[scenario]
name = "ps"
duration = 3.0

[robot]
model = "{model}"

[contacts.left_foot]
body = "{left}"

[contacts.right_foot]
body = "{right}"

[tasks.posture]
kind = "posture"
position = {{ state = "{state}", duration = 2.0 }}
"""


def _text(state: str = "half_sitting", model: str = "talos") -> str:
    feet = (
        ("leg_left_6_link", "leg_right_6_link")
        if model == "talos"
        else ("left_ankle_roll_link", "right_ankle_roll_link")
    )
    return TALOS.format(model=model, left=feet[0], right=feet[1], state=state)


def test_an_srdf_state_is_a_posture_target() -> None:
    program = compile_scenario(api.validate_text(_text()))
    robot = program.robot
    task = program.tasks["posture"].task
    assert robot.srdf is not None
    target = robot.srdf.posture("half_sitting", robot.joint_names)
    q = task._sample(2.5).value  # the trajectory has ended at 2 s
    for j, value in target.items():
        assert q[robot.joint_index(j)] == pytest.approx(value)
    # it starts from the initial posture (every joint at 0)
    assert np.allclose(task._sample(0.0).value, 0.0)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            _text("half_siting"),
            "tasks.posture.position.state: unknown SRDF state 'half_siting' "
            "(did you mean 'half_sitting'?); valid: half_sitting",
        ),
        (
            _text(model="g1"),
            "tasks.posture.position.state: the robot has no SRDF (only robot profiles with one do)",
        ),
    ],
)
def test_srdf_state_errors(text: str, message: str) -> None:
    with pytest.raises(SpecError) as info:
        api.validate_text(text)
    assert message in str(info.value)


def test_unknown_robot_names_list_the_valid_ones(icub: Robot) -> None:
    with pytest.raises(ModelError) as info:
        icub.joint_index("l_kne")
    joints = ", ".join(icub.joint_names)
    assert str(info.value) == (
        f"unknown joint 'l_kne' (did you mean 'l_knee' or 'r_knee'?); valid: {joints}"
    )
    with pytest.raises(ModelError, match=r"closest of 427 valid: l_hand, r_hand, "):
        icub.frame_id("l_hnd")
    assert valid_names("b", {"c", "a"}) == "valid: a, c"
    assert valid_names("x", []) == "valid: none"
