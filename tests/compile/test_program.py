"""The program: initial state, task levels, events that fire exactly once, weights that
stay continuous across event-triggered interpolations (a pure function of time)."""

from __future__ import annotations

import numpy as np
import pytest

from lqpscen import api
from lqpscen.compile.program import Program
from lqpscen.compile.setup import INITIAL_PENETRATION, load_robot
from lqpscen.tasks import Observation

BASE = """
[scenario]
name = "p"
duration = 3.0

[robot]
model = "icub"
initial_base = {{ position = [0.3, -0.2, 0.0], rpy = [0.0, 0.0, 1.0] }}
initial_posture = {{ l_knee = -0.4, r_knee = -0.4, l_hip_pitch = 0.2, r_hip_pitch = 0.2, l_ankle_pitch = -0.2, r_ankle_pitch = -0.2 }}

[contacts.left_foot]
body = "l_foot"

[contacts.right_foot]
body = "r_foot"
{extra_contacts}

[tasks.balance]
kind = "com"
axes = "xy"

[tasks.hand]
kind = "frame"
frame = "l_hand"
position = {{ target = [0.3, 0.1, 0.7], duration = 1.0 }}
level = 1
weight = 0.2

[tasks.posture]
kind = "posture"
level = 2
weight = 0.1

{events}
"""


def _program(events: str = "", extra_contacts: str = "") -> Program:
    sc = api.validate_text(BASE.format(events=events, extra_contacts=extra_contacts), "p.toml")
    program = Program(sc, load_robot(sc))
    program.robot.update(program.initial_state)
    program.observe(Observation())
    return program


def _lowest(program: Program, names: list[str]) -> float:
    robot = program.robot
    robot.update(program.initial_state)
    zs = []
    for n in names:
        c = program.contacts[n].spec
        zs.append(robot.points_kinematics(c.frame, c.points).positions[:, 2].min())
    return float(min(zs))


def test_initial_state_stands_on_the_ground_turned_and_placed() -> None:
    program = _program()
    q = program.initial_state.q
    assert q[0] == pytest.approx(0.3, abs=1e-9) and q[1] == pytest.approx(-0.2, abs=1e-9)
    assert _lowest(program, ["left_foot", "right_foot"]) == pytest.approx(-INITIAL_PENETRATION)
    # both soles flat: all 8 sole points at the same height
    robot = program.robot
    for name in ("left_foot", "right_foot"):
        c = program.contacts[name].spec
        z = robot.points_kinematics(c.frame, c.points).positions[:, 2]
        assert np.ptp(z) < 1e-6
    # turned by yaw = 1 rad: the root_link's x axis (the iCub's backwards) along (cos 1, sin 1)
    R = robot.frame_pose("root_link").rotation
    assert R[:2, 0] @ np.array([np.cos(1.0), np.sin(1.0)]) == pytest.approx(1.0, abs=1e-3)


def test_a_contact_with_listed_points_takes_part_in_the_lowering() -> None:
    # a point 1 m below the pelvis: the robot is lowered until that point touches
    extra = '\n[contacts.prop]\nbody = "root_link"\npoints = [[0.0, 0.0, -1.0]]\n'
    program = _program(extra_contacts=extra)
    low = -INITIAL_PENETRATION
    assert _lowest(program, ["left_foot", "right_foot", "prop"]) == pytest.approx(low)
    assert _lowest(program, ["prop"]) == pytest.approx(low)


def test_levels_follow_the_tasks_and_their_weights() -> None:
    program = _program()
    command = program.command(0.0)
    assert [len(level) for level in command.levels] == [1, 1, 1]
    assert [w for level in command.levels for _, w in level] == [1.0, 0.2, 0.1]
    assert command.level_names == (("balance",), ("hand",), ("posture",))
    assert {n for n, st in command.tasks.items() if st.term is not None} == {
        "balance",
        "hand",
        "posture",
    }


EVENTS = """
[[events]]
name = "slide"
at = 1.0
set_weight.hand = { to = 1.0, over = 0.5, ease = "smoothstep" }
set_level.posture = 1

[[events]]
name = "again"
when = { after = 1.2 }
set_weight.hand = { to = 0.5, over = 0.4, ease = "cosine" }
"""


def test_events_fire_once_and_weights_stay_continuous() -> None:
    program = _program(EVENTS)
    dt = 0.002
    fired: list[tuple[float, str]] = []
    weights = []
    for k in range(int(2.5 / dt)):
        t = k * dt
        fired += [(e.time, e.name) for e in program.fire_events(t)]
        weights.append(program.tasks["hand"].weight.value(t))
    assert fired == [(pytest.approx(1.0), "slide"), (pytest.approx(1.2), "again")]
    w = np.array(weights)
    assert w[0] == 0.2 and w[-1] == pytest.approx(0.5)
    # continuous: smoothstep/cosine over ≥ 0.4 s never change by more than ~1 % per step
    assert np.max(np.abs(np.diff(w))) < 0.01
    assert program.tasks["posture"].level == 1
    # the weights are a pure function of time once the events have fired
    again = [program.tasks["hand"].weight.value(k * dt) for k in range(int(2.5 / dt))]
    assert np.array_equal(w, np.array(again))
    assert [len(level) for level in program.command(2.0).levels] == [1, 2]


def test_a_retarget_continues_an_active_tasks_reference_and_starts_an_inactive_one_here() -> None:
    """At 0.3 s the hand's first move (1 s) is under way: its retarget continues it (value,
    velocity, acceleration); the inactive task's retarget starts from the hand's pose."""
    events = """
[tasks.other]
kind = "frame"
frame = "l_hand"
position = { target = "initial" }
level = 1
weight = 0.2
active = false

[[events]]
name = "move"
at = 0.3
activate = ["other"]
set_target.hand.position = { target = [0.25, 0.15, 0.65], duration = 1.0, start = "reference" }
set_target.other.position = { target = [0.25, 0.15, 0.65], duration = 1.0, start = "reference" }
"""
    program = _program(events)
    hand, other = program.tasks["hand"].task, program.tasks["other"].task
    before = hand.reference.sample(0.3)
    assert np.abs(before.velocity).max() > 0.05 and np.abs(before.acceleration).max() > 0.05
    assert [e.name for e in program.fire_events(0.3)] == ["move"]
    after = hand.reference.sample(0.3)
    for x, y in zip(before, after, strict=True):
        np.testing.assert_allclose(y, x, atol=1e-15)
    here = program.robot.frame_pose("l_hand").translation
    start = other.reference.sample(0.3)
    np.testing.assert_allclose(start.value, here, atol=1e-15)
    np.testing.assert_allclose(start.velocity, 0.0, atol=0.0)
    np.testing.assert_allclose(hand.reference.sample(1.3).value, [0.25, 0.15, 0.65], atol=1e-15)
    # without start = 'reference' the same retarget starts from the measured pose
    plain = _program(events.replace(', start = "reference"', ""))
    plain.fire_events(0.3)
    first = plain.tasks["hand"].task.reference.sample(0.3)
    np.testing.assert_allclose(first.value, plain.robot.frame_pose("l_hand").translation)
    assert np.abs(first.value - before.value).max() > 1e-2
