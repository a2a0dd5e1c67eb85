"""Eq. 3 (horizon) and eq. 4 (velocity) as bounds on v̇: the bounds are exactly
the limits' preimage, the feasibility cap only acts past a limit, and the
combined interval is never empty; the joint-limit term writes them as bounds
on the actuated v̇ⱼ, intersected with the bounds already there."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lqpscen.constraints import (
    AccelerationError,
    JointLimitTerm,
    JointPositionLimits,
    JointVelocityLimits,
    Step,
    combine,
)
from lqpscen.errors import CompileError
from lqpscen.model import Robot, State

Q_MIN = np.array([-1.0, -0.5, 0.0])
Q_MAX = np.array([1.0, 0.5, 2.0])
V_MAX = np.array([2.0, 5.0, 1.0])


def test_bounds_are_the_preimage_of_the_limits() -> None:
    lim = JointPositionLimits(Q_MIN, Q_MAX, horizon=0.2, dt=0.001, damping="paper")
    q = np.array([0.3, -0.1, 1.0])
    v = np.array([0.5, -0.2, 0.1])
    lo, hi = lim.bounds(q, v)
    np.testing.assert_allclose(lim.predicted(q, v, hi), Q_MAX, atol=1e-12)
    np.testing.assert_allclose(lim.predicted(q, v, lo), Q_MIN, atol=1e-12)
    inside = 0.5 * (lo + hi)
    pred = lim.predicted(q, v, inside)
    assert np.all((pred > Q_MIN) & (pred < Q_MAX))


def test_velocity_bounds_are_the_preimage_of_the_limits() -> None:
    dt = 0.002
    v = np.array([1.5, -4.0, 0.0])
    lo, hi = JointVelocityLimits(V_MAX, dt).bounds(v)
    np.testing.assert_allclose(v + hi * dt, V_MAX, atol=1e-12)
    np.testing.assert_allclose(v + lo * dt, -V_MAX, atol=1e-12)


def test_cap_brakes_within_one_period_when_past_the_limit() -> None:
    dt, h = 0.001, 0.01
    lim = JointPositionLimits(Q_MIN, Q_MAX, horizon=h, dt=dt)
    q = Q_MAX + 0.2  # past the upper limit
    v = np.array([3.0, 3.0, 3.0])  # and still moving outwards
    lo, hi = lim.bounds(q, v)
    raw = 2 * (Q_MAX - q - v * h) / h**2
    assert np.all(raw < -v / dt)  # eq. 3 alone asks more than stopping in one period
    np.testing.assert_allclose(hi, -v / dt)  # capped: stop within the period
    assert np.all(lo <= hi)
    # moving back in already: may keep that speed (no further push demanded)
    lo, hi = lim.bounds(q, -v)
    assert np.all(hi >= 0.0) and np.all(lo <= hi)


def test_cap_is_inactive_inside_the_limits_for_long_horizons() -> None:
    dt, h = 0.001, 0.15
    lim = JointPositionLimits(Q_MIN, Q_MAX, horizon=h, dt=dt, damping="paper")
    rng = np.random.default_rng(0)
    for _ in range(200):
        q = rng.uniform(Q_MIN, Q_MAX)
        v = rng.normal(scale=3.0, size=3)
        lo, hi = lim.bounds(q, v)
        np.testing.assert_allclose(hi, 2 * (Q_MAX - q - v * h) / h**2, rtol=1e-12)
        np.testing.assert_allclose(lo, 2 * (Q_MIN - q - v * h) / h**2, rtol=1e-12)


def test_horizon_shorter_than_the_period_is_refused() -> None:
    with pytest.raises(CompileError, match="horizon"):
        JointPositionLimits(Q_MIN, Q_MAX, horizon=0.0005, dt=0.001)


@settings(max_examples=150, deadline=None)
@given(
    q=st.lists(st.floats(-3, 3), min_size=3, max_size=3),
    v=st.lists(st.floats(-20, 20), min_size=3, max_size=3),
    h=st.floats(0.001, 0.5),
)
def test_combined_interval_is_never_empty(q: list[float], v: list[float], h: float) -> None:
    dt = 0.001
    qa, va = np.array(q), np.array(v)
    pos = JointPositionLimits(Q_MIN, Q_MAX, horizon=h, dt=dt).bounds(qa, va)
    paper = JointPositionLimits(Q_MIN, Q_MAX, horizon=h, dt=dt, damping="paper").bounds(qa, va)
    assert np.all(combine(paper, None, 3).lo <= combine(paper, None, 3).hi)
    vel = JointVelocityLimits(V_MAX, dt).bounds(va)
    both = combine(pos, vel, 3)
    assert np.all(both.lo <= both.hi)
    # and, within the limits, it is the plain intersection of eqs. 3 and 4
    ok = (qa >= Q_MIN) & (qa <= Q_MAX) & (np.abs(va) <= V_MAX) & (h >= 2 * dt)
    inter_lo = np.maximum(pos.lo, vel.lo)
    inter_hi = np.minimum(pos.hi, vel.hi)
    nonempty = inter_lo <= inter_hi
    np.testing.assert_array_equal(both.lo[ok & nonempty], inter_lo[ok & nonempty])
    np.testing.assert_array_equal(both.hi[ok & nonempty], inter_hi[ok & nonempty])
    pos_only = combine(pos, None, 3)
    assert np.all(pos_only.lo <= pos_only.hi)
    braked = JointPositionLimits(Q_MIN, Q_MAX, horizon=h, dt=dt, braking=V_MAX / h)
    for both in (combine(braked.bounds(qa, va), vel, 3), combine(braked.bounds(qa, va), None, 3)):
        assert np.all(both.lo <= both.hi)


def greedy_run(lim: JointPositionLimits, q0: float, v0: float, steps: int) -> np.ndarray:
    """A unit double integrator (semi-implicit Euler) pushed as hard as the
    bounds allow towards the upper limit; returns the positions visited."""
    q, v = np.array([q0, 0.0, 1.0]), np.array([v0, 0.0, 0.0])
    out = []
    for _ in range(steps):
        _, hi = lim.bounds(q, v)
        v = v + hi * lim.dt
        q = q + v * lim.dt
        out.append(q[0])
    return np.array(out)


def test_eq3_alone_overshoots_and_the_braking_bound_prevents_it() -> None:
    dt, h = 0.001, 0.1
    plain = JointPositionLimits(Q_MIN, Q_MAX, horizon=h, dt=dt, damping="paper")
    braked = JointPositionLimits(Q_MIN, Q_MAX, horizon=h, dt=dt, braking=V_MAX / h, damping="paper")
    # arriving at 1.5 rad/s, 0.1 rad before the limit
    q_plain = greedy_run(plain, 0.9, 1.5, 1500)
    q_braked = greedy_run(braked, 0.9, 1.5, 1500)
    assert q_plain.max() > Q_MAX[0] + 1e-3  # the paper's eq. 3: the limit is passed
    assert q_braked.max() <= Q_MAX[0] + 1e-12  # with braking: never
    assert q_braked[-1] > Q_MAX[0] - 1e-3  # and the joint still goes all the way


def test_critical_damping_reaches_the_limit_without_overshoot_or_jolt() -> None:
    """A joint pushed as hard as the bounds allow (greedy) towards its limit: with the
    critically damped eq. 3 it comes to the limit from below, and the acceleration it
    gets changes per period by no more than the bound's own rate,
    (2/h²)|v⁺| dt + (2√2/h)|v̇| dt (a linear function of the state); eq. 3 as
    published with the braking bound passes the limit's approach with a jolt."""
    dt, h = 0.001, 0.1
    x0, v0 = 0.5, 0.5  # engages with v0 ≤ x0/τ, τ = h/√2
    runs = {}
    for damping in ("critical", "paper"):
        lim = JointPositionLimits(
            Q_MIN, Q_MAX, horizon=h, dt=dt, braking=V_MAX / h, damping=damping
        )
        q, v = np.array([Q_MAX[0] - x0, 0.0, 1.0]), np.array([v0, 0.0, 0.0])
        qs, vs, accs = [], [], []
        for _ in range(2000):
            _, hi = lim.bounds(q, v)
            v = v + hi * dt
            q = q + v * dt
            qs.append(q[0]), vs.append(v[0]), accs.append(hi[0])
        runs[damping] = (np.array(qs), np.array(vs), np.array(accs))
    q, v, a = runs["critical"]
    assert q.max() <= Q_MAX[0] + 1e-12 and q[-1] > Q_MAX[0] - 1e-4
    assert np.all(np.diff(q) >= -1e-15)  # monotonic: no overshoot and back
    rate = (2 / h**2) * np.abs(v[:-1]) * dt + (2 * np.sqrt(2) / h) * np.abs(a[:-1]) * dt
    assert np.all(np.abs(np.diff(a)) <= rate + 1e-9)
    _, v_p, a_p = runs["paper"]
    rate_p = (2 / h**2) * np.abs(v_p[:-1]) * dt + (2 * np.sqrt(2) / h) * np.abs(a_p[:-1]) * dt
    assert np.max(np.abs(np.diff(a_p)) - rate_p) > 1.0  # rad/s² in one period


def test_unknown_damping_is_refused() -> None:
    with pytest.raises(CompileError, match="critical"):
        JointPositionLimits(Q_MIN, Q_MAX, horizon=0.1, dt=0.001, damping="critcal")


@settings(max_examples=80, deadline=None)
@given(q0=st.floats(-0.99, 0.99), v0=st.floats(-2.0, 2.0), h=st.floats(0.002, 0.4))
def test_braking_bound_keeps_viable_states_within_limits(q0: float, v0: float, h: float) -> None:
    dt = 0.001
    b = V_MAX / h
    lim = JointPositionLimits(Q_MIN, Q_MAX, horizon=h, dt=dt, braking=b)
    if q0 + max(v0, 0.0) ** 2 / (2 * b[0]) + abs(v0) * dt > Q_MAX[0]:
        return  # not viable to start with: no guarantee
    q = greedy_run(lim, q0, v0, 300)
    assert q.max() <= Q_MAX[0] + 1e-9


@settings(max_examples=100, deadline=None)
@given(
    q=st.lists(st.floats(-3, 3), min_size=3, max_size=3),
    v=st.lists(st.floats(-20, 20), min_size=3, max_size=3),
    h=st.floats(0.001, 0.5),
)
def test_fused_bounds_equal_their_definition(q: list[float], v: list[float], h: float) -> None:
    """The vectorised hot path equals eq. 3 ∩ braking, crossing rule, then the cap."""
    dt = 0.001
    qa, va = np.array(q), np.array(v)
    lim = JointPositionLimits(Q_MIN, Q_MAX, horizon=h, dt=dt, braking=V_MAX / h)
    h3, br = lim.horizon_bounds(qa, va), lim.braking_bounds(qa, va)
    assert br is not None
    lo, hi = np.maximum(h3.lo, br.lo), np.minimum(h3.hi, br.hi)
    crossed = lo > hi
    lo[crossed], hi[crossed] = br.lo[crossed], br.hi[crossed]
    hi = np.maximum(hi, -np.maximum(va, 0.0) / dt)
    lo = np.minimum(lo, np.maximum(-va, 0.0) / dt)
    got = lim.bounds(qa, va)
    np.testing.assert_allclose(got.lo, lo, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(got.hi, hi, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("which", ["both", "position", "velocity"])
def test_term_bounds_the_actuated_accelerations(
    icub: Robot, which: str, make_state: Callable[..., State], term_rows: Callable[..., Any]
) -> None:
    state = make_state(icub, 30)
    icub.update(state)
    lim = icub.limits
    dt = 0.002
    pos = JointPositionLimits(lim.q_min, lim.q_max, 0.15, dt, braking=lim.v_max / 0.15)
    vel = JointVelocityLimits(lim.v_max, dt)
    term = JointLimitTerm(
        pos if which != "velocity" else None, vel if which != "position" else None
    )
    _, cons = term_rows(icub, [term], state=state)
    q, v = icub.joint_positions(state), icub.joint_velocities(state)
    if which == "both":
        expected = pos.bounds(q, v, vel)
    elif which == "position":
        expected = pos.bounds(q, v)
    else:
        expected = combine(None, vel.bounds(v), icub.na)
    np.testing.assert_array_equal(cons.x_l[6 : icub.nv], expected.lo)
    np.testing.assert_array_equal(cons.x_u[6 : icub.nv], expected.hi)
    assert np.all(cons.x_l[:6] == -np.inf) and np.all(cons.x_u[:6] == np.inf)
    # intersected with a bound set before it, never loosened
    lower, upper = np.full(icub.nv, -np.inf), np.full(icub.nv, np.inf)
    lower[10], upper[11] = expected.lo[4] + 1.0, expected.hi[5] - 1.0
    ws = term_rows(icub, [], state=state)[0].workspace
    term.fill(Step(icub, state, lower, upper, ws), None, None)  # type: ignore[arg-type]
    assert lower[10] == expected.lo[4] + 1.0 and upper[11] == expected.hi[5] - 1.0
    np.testing.assert_array_equal(lower[12 : icub.nv], expected.lo[6:])


def test_term_needs_a_limit() -> None:
    with pytest.raises(CompileError, match="neither position nor velocity limits"):
        JointLimitTerm(None, None)


def _crossing_state() -> tuple[np.ndarray, np.ndarray]:
    """A state whose joint 0 is fast towards a near limit, so that eq. 3 and the
    braking bound cross there (h = 0.1 s, dt = 1 ms), joint 1 inside its limits."""
    return np.array([0.82, 0.0, 1.0]), np.array([-19.3, 0.5, 0.0])


@pytest.mark.parametrize("damping", ["paper", "critical"])
@pytest.mark.parametrize("velocity", [False, True])
def test_a_nan_joint_leaves_the_other_joints_bounds_alone(damping: str, velocity: bool) -> None:
    """The crossing rules decide each joint alone: a NaN in joint 2's state (whose
    sums are then NaN) changes nothing on joints 0 and 1 — joint 0 crossed, whose
    bounds are the braking bound's (the reference, built joint by joint), and the
    same with eq. 4 intersected."""
    h, dt = 0.1, 0.001
    lim = JointPositionLimits(Q_MIN, Q_MAX, horizon=h, dt=dt, braking=V_MAX / h, damping=damping)
    vel = JointVelocityLimits(V_MAX, dt) if velocity else None
    q, v = _crossing_state()
    h3, br = lim.horizon_bounds(q, v), lim.braking_bounds(q, v)
    assert br is not None and max(h3.lo[0], br.lo[0]) > min(h3.hi[0], br.hi[0])  # crossed
    clean = lim.bounds(q, v, vel)
    q_nan, v_nan = q.copy(), v.copy()
    q_nan[2], v_nan[2] = np.nan, np.nan
    with np.errstate(invalid="ignore"):
        dirty = lim.bounds(q_nan, v_nan, vel)
    for a, b in ((clean.lo, dirty.lo), (clean.hi, dirty.hi)):
        np.testing.assert_array_equal(a[:2], b[:2])
    if not velocity:  # joint 0 keeps the braking bound where the two crossed
        np.testing.assert_allclose([clean.lo[0], clean.hi[0]], [br.lo[0], br.hi[0]])


def test_an_infinite_braking_deceleration_is_its_limit() -> None:
    """A joint without a velocity limit (b = ∞) gets the viability bound's limit
    b → ∞, ``v⁺ ≤ (q_max − q)/dt``, not NaN: the bound for a huge finite b
    converges to it, and the fused path equals the reference."""
    h, dt = 0.1, 0.001
    q, v = np.array([0.9, 0.45, 1.0]), np.array([3.0, -2.0, 0.5])
    braking = np.array([20.0, np.inf, 10.0])
    lim = JointPositionLimits(Q_MIN, Q_MAX, horizon=h, dt=dt, braking=braking)
    br = lim.braking_bounds(q, v)
    assert br is not None
    assert br.hi[1] == pytest.approx(((Q_MAX[1] - q[1]) / dt - v[1]) / dt)
    assert br.lo[1] == pytest.approx(((Q_MIN[1] - q[1]) / dt - v[1]) / dt)
    huge = JointPositionLimits(
        Q_MIN, Q_MAX, horizon=h, dt=dt, braking=np.array([20.0, 1e12, 10.0])
    ).braking_bounds(q, v)
    assert huge is not None
    np.testing.assert_allclose([huge.lo[1], huge.hi[1]], [br.lo[1], br.hi[1]], rtol=1e-4)
    got = lim.bounds(q, v)
    assert np.all(np.isfinite(got.lo)) and np.all(np.isfinite(got.hi))
    h3 = lim.horizon_bounds(q, v)
    lo, hi = np.maximum(h3.lo, br.lo), np.minimum(h3.hi, br.hi)
    crossed = lo > hi
    lo[crossed], hi[crossed] = br.lo[crossed], br.hi[crossed]
    hi = np.maximum(hi, -np.maximum(v, 0.0) / dt)
    lo = np.minimum(lo, np.maximum(-v, 0.0) / dt)
    np.testing.assert_allclose(got.lo, lo, rtol=1e-12)
    np.testing.assert_allclose(got.hi, hi, rtol=1e-12)


def test_the_acceleration_error_is_the_low_passed_shortfall_of_the_plan() -> None:
    """``e = (v_k − v_{k−1})/dt − v̇_plan,k−1``: its first value is taken as it is, then
    low-passed, ``ê ← ê + dt/(T + dt) (e − ê)``; a step without a plan leaves ``ê``."""
    dt, T = 0.002, 0.018
    obs = AccelerationError(dt, T)
    v = np.array([0.0, 1.0])
    assert obs.estimate(v) is None
    obs.planned(np.array([5.0, -2.0]))
    v = v + dt * np.array([5.0 - 12.0, -2.0])  # the first joint falls 12 rad/s² short
    np.testing.assert_allclose(obs.estimate(v), [-12.0, 0.0], atol=1e-9)
    obs.planned(np.array([5.0, -2.0]))
    v = v + dt * np.array([5.0 - 12.0 + 100.0, -2.0])  # one period's spike of +100
    np.testing.assert_allclose(obs.estimate(v), [-12.0 + 100.0 * dt / (T + dt), 0.0], atol=1e-7)
    before = obs.value
    obs.estimate(v + 1.0)  # no plan for the last step: nothing to compare with
    np.testing.assert_array_equal(obs.value, before)
    with pytest.raises(CompileError, match="acceleration_error_filter"):
        AccelerationError(dt, -1.0)


def _approach(observer: bool, damping: str) -> tuple[float, float]:
    """A joint coasting at −0.69 rad/s towards its limit −0.349 rad whose plan asks
    +11.5 rad/s² (brake) while the plant falls 12 rad/s² short of every plan (a model
    error): the plan is the wanted acceleration clipped to the joint-limit bounds (on
    the realised acceleration with ``observer``); returns the plan's largest change per
    control step (rad/s²) and the lowest position reached (rad)."""
    dt, h, shortfall = 0.002, 0.15, -12.0
    lim = JointPositionLimits(
        np.array([-0.349]), np.array([0.349]), h, dt, braking=np.array([10.0 / h]), damping=damping
    )
    vel = JointVelocityLimits(np.array([10.0]), dt)
    obs = AccelerationError(dt, 0.02) if observer else None
    q, v = np.array([-0.15]), np.array([-0.69])
    plans, lowest = [], 0.0
    for _ in range(400):
        b = lim.bounds(q, v, vel)
        lo, hi = b.lo, b.hi
        e = obs.estimate(v) if obs is not None else None
        if e is not None:
            lo, hi = lo - e, hi - e
        plan = np.clip(np.array([11.5]), lo, hi)
        if obs is not None:
            obs.planned(plan)
        v = v + (plan + shortfall) * dt
        q = q + v * dt
        plans.append(float(plan[0]))
        lowest = min(lowest, float(q[0]))
    return float(np.abs(np.diff(plans)).max()), lowest


def test_eq3_on_the_realised_acceleration_brings_a_joint_to_its_limit_smoothly() -> None:
    """Under a model error that eats 12 rad/s² of every planned deceleration (box_heavy's
    wrist yaws), eq. 3 on the plan never binds: the joint reaches its limit at speed,
    the braking bound stops it late with a jump of its plan of tens of rad/s² in one
    control step, and it still passes the limit by 1 cm. On the realised acceleration
    (with the critically damped eq. 3) the plan changes by < 1 rad/s² per step and the
    joint stops within its limit."""
    jolt, lowest = _approach(observer=False, damping="critical")
    assert jolt > 20.0 and lowest < -0.349 - 0.01
    jolt, lowest = _approach(observer=True, damping="critical")
    assert jolt < 1.0 and lowest >= -0.349 - 1e-6


def _observed_term(
    icub: Robot,
) -> tuple[JointPositionLimits, JointVelocityLimits, AccelerationError, JointLimitTerm]:
    """The iCub's eq. 3 and eq. 4 limits (0.15 s horizon, braking) with an acceleration
    error observer (20 ms), and their term: 2 ms control step."""
    lim, dt = icub.limits, 0.002
    pos = JointPositionLimits(lim.q_min, lim.q_max, 0.15, dt, braking=lim.v_max / 0.15)
    vel = JointVelocityLimits(lim.v_max, dt)
    obs = AccelerationError(dt, 0.02)
    return pos, vel, obs, JointLimitTerm(pos, vel, observer=obs)


def test_the_term_shifts_its_bounds_by_the_acceleration_error(
    icub: Robot, make_state: Callable[..., State], term_rows: Callable[..., Any]
) -> None:
    """With an observer the term's bounds are on ``v̇ + ê``: those without it minus ê,
    once ê exists (the second step), and none before."""
    state = make_state(icub, 31)
    icub.update(state)
    pos, vel, obs, term = _observed_term(icub)
    expected = pos.bounds(icub.joint_positions(state), icub.joint_velocities(state), vel)
    _, cons = term_rows(icub, [term], state=state)
    np.testing.assert_array_equal(cons.x_l[6 : icub.nv], expected.lo)
    plan = np.linspace(-1.0, 1.0, icub.na)
    obs.planned(plan)
    _, cons = term_rows(icub, [term], state=state)  # the same rates: e = −plan
    np.testing.assert_allclose(cons.x_l[6 : icub.nv], expected.lo + plan, rtol=1e-12)
    np.testing.assert_allclose(cons.x_u[6 : icub.nv], expected.hi + plan, rtol=1e-12)


def test_the_named_limit_rows_are_the_shifted_bounds_the_qp_has(
    icub: Robot, make_state: Callable[..., State], term_rows: Callable[..., Any]
) -> None:
    """The row names of a kept or explained step (:func:`lqpscen.qp.rows.row_groups`)
    carry each joint's eq. 3 and eq. 4 bounds for the diagnosis, which re-imposes them:
    with an observer they are the bounds the term wrote, on ``v̇ + ê``, not those on
    the plan."""
    from types import SimpleNamespace

    from lqpscen.constraints.dynamics import DynamicsTerm, EquationOfMotion, actuated_rows
    from lqpscen.qp.rows import row_groups

    state = make_state(icub, 31)
    icub.update(state)
    pos, vel, obs, term = _observed_term(icub)
    term_rows(icub, [term], state=state)
    obs.planned(np.linspace(-1.0, 1.0, icub.na))
    layout, cons = term_rows(icub, [term], state=state)  # ê = −plan
    assert obs.value is not None
    dynamics = DynamicsTerm(
        EquationOfMotion(icub.nv, actuated=actuated_rows(icub.S, icub.na, icub.nv))
    )
    controller = SimpleNamespace(layout=layout, robot=icub, terms=(dynamics, term))
    level = row_groups(controller, state, [SimpleNamespace()])[0]
    groups = [g for g in level if g["section"] == "bound"]
    joints = list(icub.joint_names)
    q, v = icub.joint_positions(state), icub.joint_velocities(state)
    for kind, b in (("position", pos.bounds(q, v)), ("velocity", vel.bounds(v))):
        named = {g["joint"]: g for g in groups if g["kind"] == kind}
        assert named
        for name, g in named.items():
            i = joints.index(name)
            assert g["lo"] == pytest.approx(b.lo[i] - obs.value[i], rel=1e-12, abs=1e-12)
            assert g["hi"] == pytest.approx(b.hi[i] - obs.value[i], rel=1e-12, abs=1e-12)
    # the QP's own bound of each joint lies within what the names say
    x_l, x_u = cons.x_l[6 : icub.nv], cons.x_u[6 : icub.nv]
    for g in groups:
        i = joints.index(g["joint"])
        assert x_l[i] >= g["lo"] - 1e-9 and x_u[i] <= g["hi"] + 1e-9
