"""The walk behaviour without a simulator: contacts, force weights and references
follow the footstep plan; the CoM reference is the preview model's, consistent in time."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from lqpscen import spec
from lqpscen.compile.program import Program
from lqpscen.compile.setup import load_robot
from lqpscen.model import State
from lqpscen.tasks import Observation
from lqpscen.tasks.behaviour import RELEASE_FORCE_WEIGHT
from lqpscen.walk import FEET, Footprint, signed_distance
from lqpscen.walk.behaviour import (
    APPROACH_TIME,
    DESCENT_SPEED,
    EARLY_TOUCH_WINDOW,
    FLAT_TOUCH_LOAD,
    SOLE_BOX_CENTRE,
    TOUCH_DOWN_LOAD,
    WalkBehaviour,
    approach_offset,
    force_weight,
    log_ramp,
)
from lqpscen.walk.preview import GRAVITY

ROOT = Path(__file__).resolve().parents[2]
WALK_FLAT = ROOT / "scenarios" / "walk_flat.toml"


def _program(text: str | None = None) -> Program:
    scenario = spec.load(WALK_FLAT) if text is None else spec.loads(text, "walk_test.toml")
    return Program(scenario, load_robot(scenario))


def _walk(program: Program) -> WalkBehaviour:
    walk = program.behaviours["walk"]
    assert isinstance(walk, WalkBehaviour)
    return walk


#: The force-weight sweep's ramp: walk_flat's was 0.05 s when these bounds were set (it
#: now ramps over 0.1 s, with which the load fraction's largest step per control step is
#: 2.4× the plan's share step at one row, while the simulated torque steps fall;
#: docs/simulation.md).
SWEEP_CONTACT_RAMP = 0.05


@pytest.fixture(scope="module")
def program() -> Program:
    text = WALK_FLAT.read_text()
    swept = text.replace("contact_ramp = 0.1 ", f"contact_ramp = {SWEEP_CONTACT_RAMP} ")
    assert swept != text
    return _program(swept)


@pytest.fixture(scope="module")
def sweep(program: Program) -> dict[str, np.ndarray]:
    """The runtime stepped over the whole plan at the control period, robot at rest."""
    walk = _walk(program)
    plan = walk.plan
    assert plan is not None
    dt = program.settings.dt
    n = int(math.ceil((plan.end_time + 0.5) / dt))
    out: dict[str, list[object]] = {k: [] for k in ("t", "ref", "vel", "acc")}
    for foot in FEET:
        out[f"active/{foot}"] = []
        out[f"weight/{foot}"] = []
        out[f"share/{foot}"] = []
    for k in range(n):
        t = k * dt
        step = walk.step(t, Observation())
        ref = walk.task.reference.sample(t)
        out["t"].append(t)
        out["ref"].append(ref.value)
        out["vel"].append(ref.velocity)
        out["acc"].append(ref.acceleration)
        for foot in FEET:
            cmd = step.contacts[walk.contact[foot]]
            out[f"active/{foot}"].append(cmd.active)
            out[f"weight/{foot}"].append(cmd.weight)
            # a foot carries load only while on at the nominal weight
            assert cmd.carries_load == (cmd.active and cmd.weight <= 1.0)
            # its swing task is on exactly while its contact is off
            w_swing = step.tasks[f"walk/{foot}_foot"]
            assert w_swing == (None if cmd.active else walk.spec.swing.weight)
            out[f"share/{foot}"].append(plan.load_share(foot, t))
    return {k: np.asarray(v) for k, v in out.items()}


def test_contacts_switch_exactly_as_the_plan_says(program: Program, sweep: dict) -> None:
    walk = _walk(program)
    plan = walk.plan
    assert plan is not None
    for foot in FEET:
        expected = [foot in plan.support_feet(t) for t in sweep["t"]]
        assert np.array_equal(sweep[f"active/{foot}"], expected)
    # each lift-off and touch-down of the plan appears as a switch of the override
    switches = plan.contact_switches()
    assert len(switches) == 2 * len(plan.steps)
    dt = program.settings.dt
    for sw in switches:
        k = int(round(sw.time / dt))
        before, after = sweep[f"active/{sw.foot}"][k - 1], sweep[f"active/{sw.foot}"][k]
        assert (before, after) == ((True, False) if sw.kind == "lift_off" else (False, True))


def test_force_weights_shift_the_load_continuously_and_release_it_at_the_switches(
    program: Program, sweep: dict
) -> None:
    """The load fraction a foot gets under ``min Σ W_f ‖f_f‖²`` is ``(1/W_f) / Σ 1/W``
    (0 when its contact is off): it must move by small steps only, and be near 0 at every
    lift-off and touch-down, so the forces (and the torques) stay continuous."""
    walk = _walk(program)
    plan = walk.plan
    assert plan is not None
    inv = {f: np.where(sweep[f"active/{f}"], 1.0 / sweep[f"weight/{f}"], 0.0) for f in FEET}
    total = inv["left"] + inv["right"]
    dt = program.settings.dt
    for foot in FEET:
        frac = inv[foot] / total
        # no faster than the plan's own load transfer (its min-jerk shares), give or take
        share_step = np.abs(np.diff(sweep[f"share/{foot}"])).max()
        assert np.abs(np.diff(frac)).max() < 1.5 * share_step
        assert sweep[f"weight/{foot}"].min() >= 1.0
        # it follows the plan's load share: exactly 1/2 while standing, 1 on one foot
        np.testing.assert_allclose(frac[sweep[f"share/{foot}"] == 0.5], 0.5)
        np.testing.assert_allclose(frac[sweep[f"share/{foot}"] == 1.0], 1.0, atol=2e-4)
    for sw in plan.contact_switches():
        k = int(round(sw.time / dt))
        near = k - 1 if sw.kind == "lift_off" else k
        assert inv[sw.foot][near] / total[near] < 2.0 / RELEASE_FORCE_WEIGHT


def test_force_weights_give_the_lighter_foot_share_over_share_plus_half() -> None:
    # minimising W_l f_l² + W_r f_r² with f_l + f_r = F gives f ∝ 1/W: with the
    # weights 1/(2 s) (clipped at 1) the lighter foot (share s ≤ ½) carries s/(s + ½)
    # of the load by regularisation alone — the tasks and contacts decide the rest
    for s in (0.05, 0.2, 0.35, 0.5):
        w_light, w_heavy = force_weight(s), force_weight(1.0 - s)
        assert w_heavy == 1.0
        f_light = (1.0 / w_light) / (1.0 / w_light + 1.0 / w_heavy)
        assert f_light == pytest.approx(s / (s + 0.5))  # = share / (share + 1/2)
        assert 2.0 * s * w_light == pytest.approx(1.0)


def test_share_force_weights_give_the_lighter_foot_its_share() -> None:
    # the same minimum with the weights (1 − s)/s: the lighter foot carries s
    for s in (0.05, 0.2, 0.35, 0.5):
        w_light, w_heavy = force_weight(s, split="share"), force_weight(1.0 - s, split="share")
        assert w_heavy == 1.0
        f_light = (1.0 / w_light) / (1.0 / w_light + 1.0 / w_heavy)
        assert f_light == pytest.approx(s)
    # continuous where the clip to W_max takes over, W_max below it
    s_clip = 1.0 / (1.0 + RELEASE_FORCE_WEIGHT)
    assert force_weight(s_clip * (1 + 1e-9), split="share") == pytest.approx(RELEASE_FORCE_WEIGHT)
    assert force_weight(0.0, split="share") == RELEASE_FORCE_WEIGHT
    assert force_weight(0.0) == RELEASE_FORCE_WEIGHT
    assert log_ramp(0.0) == 1.0 and log_ramp(1.0) == RELEASE_FORCE_WEIGHT
    assert log_ramp(0.5) == pytest.approx(math.sqrt(RELEASE_FORCE_WEIGHT))


def test_com_reference_is_a_consistent_trajectory(program: Program, sweep: dict) -> None:
    dt = program.settings.dt
    ref, vel, acc = sweep["ref"], sweep["vel"], sweep["acc"]
    # the velocity changes by the mean acceleration of the period, exactly
    np.testing.assert_allclose(np.diff(vel[:, :2], axis=0), acc[:-1, :2] * dt, atol=1e-12)
    # positions follow with the velocity: the trapezoid rule is exact but for the jerk
    # term u dt³/12 (0.1 µm at 150 m/s³)
    np.testing.assert_allclose(
        np.diff(ref[:, :2], axis=0), 0.5 * (vel[1:, :2] + vel[:-1, :2]) * dt, atol=1e-7
    )
    # the CoM reference walks as far as the feet: 0.5 m, ending at rest
    walk = _walk(program)
    plan = walk.plan
    assert plan is not None
    np.testing.assert_allclose(ref[-1, :2], plan.final_centre, atol=2e-3)
    assert np.linalg.norm(vel[-1]) < 1e-3


def test_cart_table_zmp_of_the_reference_stays_in_the_support_polygon(
    program: Program, sweep: dict
) -> None:
    walk = _walk(program)
    plan = walk.plan
    assert plan is not None
    ox, oy = SOLE_BOX_CENTRE
    # the sole's extent from the robot's own contact geometry (the collision box)
    corners = program.robot.contact_points("l_foot").points
    length, width = (float(np.ptp(corners[:, i])) for i in (0, 1))
    feet = {
        "left": Footprint(length, width, (ox, oy)),
        "right": Footprint(length, width, (ox, -oy)),
    }
    zmp = sweep["ref"][:, :2] - walk.com_height / GRAVITY * sweep["acc"][:, :2]
    margins = [
        signed_distance(p, plan.support_polygon(t, feet))
        for t, p in zip(sweep["t"], zmp, strict=True)
    ]
    assert min(margins) > 0.01
    # and the reference ZMP points are the sole box centres
    robot = program.robot
    robot.update(program.initial_state)
    cps = robot.contact_points("l_foot")
    box = robot.points_kinematics(cps.frame, cps.points).positions[:, :2].mean(axis=0)
    np.testing.assert_allclose(plan.zmp_points(plan.phases[2].t_begin)["right"], box * [1, -1],
                               atol=2e-3)  # fmt: skip


def test_swing_tasks_track_the_plan_only_while_the_foot_is_off(
    program: Program, sweep: dict
) -> None:
    walk = _walk(program)
    plan = walk.plan
    assert plan is not None
    owned = {bt.name: bt for bt in walk.tasks()}
    assert set(owned) == {"walk/left_foot", "walk/right_foot"}
    height = walk.spec.swing.height
    for foot in FEET:
        bt = owned[f"walk/{foot}_foot"]
        assert (bt.kind, bt.level, bt.weight) == (
            "frame",
            walk.spec.swing.level,
            walk.spec.swing.weight,
        )
        for t in sweep["t"][::3]:
            # the plan's reference, bit for bit (the task builds it from floats)
            sample = bt.task.reference.sample(t)
            expected = plan.foot_reference(foot, t)
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = expected.rotation, expected.position
            np.testing.assert_array_equal(sample.value, T)
            np.testing.assert_array_equal(
                sample.velocity, np.concatenate((expected.velocity, expected.angular_velocity))
            )
            np.testing.assert_array_equal(
                sample.acceleration,
                np.concatenate((expected.acceleration, expected.angular_acceleration)),
            )
    for phase in plan.phases:
        if phase.swing is not None and phase.swing_foot is not None:
            apex = plan.foot_reference(phase.swing_foot, phase.swing.apex_time).position[2]
            lift = phase.poses[phase.swing_foot].position[2]
            assert apex - lift == pytest.approx(height)


def test_a_late_foot_keeps_its_contact_off_and_descends_until_it_lands() -> None:
    """Without a measured force (no simulator) the sole's height alone decides, from the
    planned touch-down on."""
    program = _program()
    walk = _walk(program)
    plan = walk.plan
    assert plan is not None
    robot = program.robot
    first = next(sw for sw in plan.contact_switches() if sw.kind == "touch_down")
    dt = program.settings.dt
    raised = program.initial_state.q.copy()
    raised[2] += 0.01  # the whole robot 1 cm up: the landing foot is still in the air
    robot.update(State(raised, np.zeros(robot.nv)))
    t = first.time
    name = walk.contact[first.foot]
    assert walk.step(t, Observation()).contacts[name].active is False
    T_ref = walk.tasks()[FEET.index(first.foot)].task.reference.sample(t + 0.1)
    landing = plan.phase_at(t).poses[first.foot].position[2]
    # the approach began APPROACH_TIME before the touch-down: v_a T_a / 2 behind, then v_a
    depth = DESCENT_SPEED * (0.1 + APPROACH_TIME - APPROACH_TIME / 2)
    assert T_ref.value[2, 3] == pytest.approx(landing - depth)
    assert T_ref.velocity[2] == pytest.approx(-DESCENT_SPEED)
    # back on the ground: the contact comes on, its force weight starts from W_max
    robot.update(program.initial_state)
    t_land = t + 10 * dt
    cmd = walk.step(t_land, Observation()).contacts[name]
    assert cmd.active and cmd.weight == pytest.approx(RELEASE_FORCE_WEIGHT)
    assert not cmd.carries_load
    assert walk.approach_since(first.foot, t_land) is None
    assert walk.landed_at(first.foot) == pytest.approx(t_land)


def test_the_approach_offset_is_smooth_and_ends_moving_down() -> None:
    """o(u) = −v ∫σ: its rate and acceleration are its derivatives (central differences),
    all three start at 0 and join the constant descent at u = T continuously."""
    v, T, h = DESCENT_SPEED, APPROACH_TIME, 1e-6
    for u in np.linspace(0.0, 1.5 * T, 31)[1:]:
        o, ov, oa = approach_offset(u, v, T)
        assert (approach_offset(u + h, v, T)[0] - approach_offset(u - h, v, T)[0]) / (
            2 * h
        ) == pytest.approx(ov, abs=1e-8)
        assert (approach_offset(u + h, v, T)[1] - approach_offset(u - h, v, T)[1]) / (
            2 * h
        ) == pytest.approx(oa, abs=1e-4)  # peak 1.9 m/s²
    assert approach_offset(0.0, v, T) == (0.0, 0.0, 0.0)
    assert approach_offset(1e-9, v, T) == pytest.approx((0.0, 0.0, 0.0), abs=1e-6)
    inside, beyond = approach_offset(T - 1e-9, v, T), approach_offset(T + 1e-9, v, T)
    assert inside == pytest.approx(beyond, abs=1e-6)
    assert beyond == pytest.approx((-v * T / 2, -v, 0.0), abs=1e-6)


def _landing(
    lift: float, text: str | None = None
) -> tuple[Program, WalkBehaviour, float, str, str]:
    """walk_flat's program (or ``text``'s) with the robot ``lift`` metres above its
    initial state, at its first planned touch-down; the landing foot's and the other
    foot's contact names."""
    program = _program(text)
    walk = _walk(program)
    plan = walk.plan
    assert plan is not None
    first = next(sw for sw in plan.contact_switches() if sw.kind == "touch_down")
    q = program.initial_state.q.copy()
    q[2] += lift
    program.robot.update(State(q, np.zeros(program.robot.nv)))
    other = next(f for f in FEET if f != first.foot)
    return program, walk, first.time, walk.contact[first.foot], walk.contact[other]


def test_a_foot_hovering_unloaded_has_not_landed_and_a_loaded_one_has() -> None:
    """Measured: 0.3 mm above the ground (inside TOUCH_DOWN_TOLERANCE) and carrying 0 N,
    the foot is not landed — its contact stays off, its reference keeps descending; on
    the ground and loaded it is, and its touch-down ramp starts then, at W_max."""
    program, walk, td, name, other = _landing(0.0003)
    weight = program.robot.total_mass * GRAVITY
    foot = next(f for f in FEET if walk.contact[f] == name)
    hovering = Observation(contact_fz={name: 0.0, other: weight})
    for k in range(5):
        t = td + k * program.settings.dt
        assert walk.step(t, hovering).contacts[name].active is False
    assert walk.approach_since(foot, t) == pytest.approx(td - APPROACH_TIME)
    # a touch below the threshold is not a landing either
    light = Observation(contact_fz={name: 0.5 * TOUCH_DOWN_LOAD * weight, other: weight})
    assert walk.step(t, light).contacts[name].active is False
    program.robot.update(program.initial_state)
    t_land = t + program.settings.dt
    loaded = Observation(contact_fz={name: 2 * TOUCH_DOWN_LOAD * weight, other: weight})
    cmd = walk.step(t_land, loaded).contacts[name]
    assert cmd.active and cmd.weight == pytest.approx(RELEASE_FORCE_WEIGHT)
    assert walk.landed_at(foot) == pytest.approx(t_land)
    # the ramp runs from the measured landing: half-way (in the logarithm) after ramp/2
    ramp = walk.spec.swing.contact_ramp
    half = walk.step(t_land + ramp / 2, loaded).contacts[name]
    share_w = force_weight(walk.plan.load_share(foot, t_land + ramp / 2))  # type: ignore[union-attr]
    assert half.weight == pytest.approx(max(share_w, math.sqrt(RELEASE_FORCE_WEIGHT)))


def test_a_foot_loaded_before_its_planned_touch_down_lands_early() -> None:
    """Measured load during the approach: the contact comes on then (at W_max, no load
    expected of it yet), the swing task goes off; before the approach it does not."""
    program, walk, td, name, other = _landing(0.0)
    weight = program.robot.total_mass * GRAVITY
    foot = next(f for f in FEET if walk.contact[f] == name)
    loaded = Observation(contact_fz={name: 0.1 * weight, other: weight})
    before = td - EARLY_TOUCH_WINDOW - 0.01
    assert walk.step(before, loaded).contacts[name].active is False
    early = td - APPROACH_TIME / 2
    step = walk.step(early, loaded)
    cmd = step.contacts[name]
    assert cmd.active and not cmd.carries_load
    assert cmd.weight == pytest.approx(RELEASE_FORCE_WEIGHT)
    assert step.tasks[f"walk/{foot}_foot"] is None
    assert walk.landed_at(foot) == pytest.approx(early)
    # and it stays on through the planned touch-down
    assert walk.step(td + 0.01, loaded).contacts[name].active


def test_a_flat_foot_touching_lightly_has_landed() -> None:
    """Below TOUCH_DOWN_LOAD but above FLAT_TOUCH_LOAD, the sole's points decide: every
    point on the ground (the initial state) is landed; 0.3 mm up it is not; below
    FLAT_TOUCH_LOAD it is not, even flat."""
    for lift, share, expected in (
        (0.0, 0.5 * TOUCH_DOWN_LOAD, True),
        (0.0003, 0.5 * TOUCH_DOWN_LOAD, False),
        (0.0, 0.5 * FLAT_TOUCH_LOAD, False),
    ):
        program, walk, td, name, other = _landing(lift)
        weight = program.robot.total_mass * GRAVITY
        obs = Observation(contact_fz={name: share * weight, other: weight})
        assert walk.step(td, obs).contacts[name].active is expected


def test_the_flat_tolerance_decides_how_flat_a_lightly_touching_foot_must_be() -> None:
    """``swing.flat_tolerance`` 0.4 mm: a foot 0.3 mm up, touching lightly, has landed;
    0.5 mm up it has not (and with the default 0.1 mm, 0.3 mm up is not: above)."""
    text = WALK_FLAT.read_text().replace(
        "contact_ramp = 0.1 }", "contact_ramp = 0.1, flat_tolerance = 4e-4 }"
    )
    assert text != WALK_FLAT.read_text()
    for lift, expected in ((0.0003, True), (0.0005, False)):
        program, walk, td, name, other = _landing(lift, text)
        assert walk.flat_tolerance == 4e-4
        weight = program.robot.total_mass * GRAVITY
        obs = Observation(contact_fz={name: 0.5 * TOUCH_DOWN_LOAD * weight, other: weight})
        assert walk.step(td, obs).contacts[name].active is expected


def test_an_even_transfer_moves_the_load_share_at_its_bounded_rate() -> None:
    """``transfer = { profile = "even", blend = b }``: the plan's load shares (and so the
    force weights with ``force_split = "share"``) move across each double support at
    most at ``1/((1 − b) T)``, reached over its middle, continuous at both switches."""
    text = WALK_FLAT.read_text().replace(
        "[tasks.walk]\n", '[tasks.walk]\ntransfer = { profile = "even", blend = 0.2 }\n'
    )
    assert text != WALK_FLAT.read_text()
    walk = _walk(_program(text))
    plan = walk.plan
    assert plan is not None and plan.zmp_transition == "even" and plan.zmp_blend == 0.2
    double = next(p for p in plan.phases if p.label == "double")
    T, h = double.duration, 1e-4
    ts = np.arange(double.t_begin - 0.05, double.t_end + 0.05, h)
    for foot in FEET:
        share = np.array([plan.load_share(foot, t) for t in ts])
        rate = np.abs(np.diff(share)) / h
        assert rate.max() == pytest.approx(1.0 / ((1.0 - 0.2) * T), rel=1e-3)
        # no jump at the switches: the share's rate starts and ends at zero
        assert rate[0] == 0.0 and rate[-1] == 0.0
        assert np.abs(np.diff(share)).max() <= h / ((1.0 - 0.2) * T) * (1 + 1e-9)


def test_a_foot_the_ground_pushes_just_before_its_touch_down_has_landed_early() -> None:
    program = _program()
    walk = _walk(program)
    plan = walk.plan
    assert plan is not None
    first = next(sw for sw in plan.contact_switches() if sw.kind == "touch_down")
    name, other = walk.contact[first.foot], walk.contact[FEET[1 - FEET.index(first.foot)]]
    dt = program.settings.dt
    program.robot.update(program.initial_state)
    weight = program.robot.total_mass * GRAVITY
    touching = Observation(contact_fz={name: 2 * TOUCH_DOWN_LOAD * weight, other: 300.0})
    grazing = Observation(contact_fz={name: 0.5 * FLAT_TOUCH_LOAD * weight, other: 300.0})
    # before the window, or pushed less than the threshold: still swinging
    t_before = first.time - EARLY_TOUCH_WINDOW - 5 * dt
    assert walk.step(t_before, touching).contacts[name].active is False
    t_touch = first.time - 0.5 * EARLY_TOUCH_WINDOW
    assert walk.step(t_touch - dt, grazing).contacts[name].active is False
    # pushed within the window: the contact is on, at W_max, and the swing task off
    step = walk.step(t_touch, touching)
    cmd = step.contacts[name]
    assert cmd.active and cmd.weight == pytest.approx(RELEASE_FORCE_WEIGHT)
    assert not cmd.carries_load and step.tasks[f"walk/{first.foot}_foot"] is None
    # it stays on (whatever is measured) and at W_max until the planned touch-down …
    cmd = walk.step(first.time - dt, Observation()).contacts[name]
    assert cmd.active and cmd.weight == pytest.approx(RELEASE_FORCE_WEIGHT)
    # … from where the touch-down ramp takes it down as without the early touch
    ramp = walk.spec.swing.contact_ramp
    t_after = first.time + 0.5 * ramp
    cmd = walk.step(t_after, Observation()).contacts[name]
    assert cmd.active
    assert cmd.weight == pytest.approx(walk.contact_commands(t_after)[name].weight)
    assert cmd.weight < RELEASE_FORCE_WEIGHT


def test_the_program_commands_the_contacts_the_walk_drives() -> None:
    program = _program()
    walk = _walk(program)
    plan = walk.plan
    assert plan is not None
    lift = next(sw for sw in plan.contact_switches() if sw.kind == "lift_off")
    t = lift.time - 0.01  # inside the release ramp
    program.robot.update(program.initial_state)
    command = program.command(t)
    name = walk.contact[lift.foot]
    expected = walk.contact_commands(t)[name]
    assert command.contacts[name] == expected
    assert expected.active and expected.weight > 1.0 and not expected.carries_load
    # the step command is a value: the program's later steps do not change it
    before = command.contacts[name]
    program.command(lift.time + 0.05)
    assert command.contacts[name] == before
