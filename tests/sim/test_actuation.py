"""Actuation models against a recording fake simulator (lqpscen.sim.actuation): the
saturation, delay, first-order filter, noise, PD servo and the desired-state integration."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from lqpscen.model.state import State
from lqpscen.sim.actuation import Actuation, IdealTorque


class FakeSim:
    """Records every torque set and every step; the state is whatever the test sets."""

    def __init__(self, state: State) -> None:
        self.current = state
        self.torques: list[np.ndarray] = []
        self.steps = 0

    def set_torques(self, tau: np.ndarray) -> None:
        self.torques.append(np.array(tau))

    def step(self, n: int = 1) -> None:
        self.steps += n

    def state(self) -> State:
        return self.current


TAU_MAX = np.array([10.0, 5.0])


def _fixed(q: list[float], v: list[float]) -> State:
    return State(np.array(q), np.array(v))


def test_ideal_torque_holds_the_torque_and_saturates_at_the_limits() -> None:
    sim = FakeSim(_fixed([0, 0], [0, 0]))
    act = IdealTorque(sim, TAU_MAX)  # type: ignore[arg-type]
    tau = np.array([3.0, -1.5])
    act.command(tau, None)
    act.step(4)
    assert sim.steps == 4 and len(sim.torques) == 1
    assert sim.torques[0] is not tau and np.array_equal(sim.torques[0], tau)  # same bits
    act.command(np.array([12.0, -7.0]), None)
    np.testing.assert_array_equal(sim.torques[-1], [10.0, -5.0])


def test_torque_delay_filter_and_noise() -> None:
    sim = FakeSim(_fixed([0, 0], [0, 0]))
    h, f = 0.001, 20.0
    act = Actuation(
        sim,
        TAU_MAX,
        mode="torque",
        control_dt=0.002,
        substeps=2,
        n_base=0,
        delay=1,
        bandwidth=f,  # type: ignore[arg-type]
    )
    act.reset(sim.current)
    commands = [np.array([1.0, 0.0]), np.array([2.0, 0.0]), np.array([4.0, 0.0])]
    for tau in commands:
        act.command(tau, None)
        act.step(2)
    applied = np.array([t[0] for t in sim.torques])
    # delay 1: control steps 0, 1, 2 apply commands 0, 0, 1, each held 2 substeps, through
    # the filter y <- y + alpha (u - y) started at the first input
    alpha = 1.0 - math.exp(-2.0 * math.pi * f * h)
    y, expected = None, []
    for u in [1.0, 1.0, 1.0, 1.0, 2.0, 2.0]:
        y = u if y is None else y + alpha * (u - y)
        expected.append(y)
    np.testing.assert_allclose(applied, expected, rtol=0, atol=1e-15)
    assert 1.0 < applied[-1] < 2.0
    noisy = Actuation(
        sim,
        TAU_MAX,
        mode="torque",
        control_dt=0.001,
        substeps=1,
        n_base=0,
        noise=0.5,  # type: ignore[arg-type]
        rng=np.random.default_rng(1),
    )
    noisy.reset(sim.current)
    sim.torques.clear()
    for _ in range(3000):
        noisy.command(np.array([1.0, 0.0]), None)
        noisy.step(1)
    values = np.array(sim.torques)
    np.testing.assert_allclose(values.std(axis=0), 0.5, rtol=0.06)
    np.testing.assert_allclose(values.mean(axis=0), [1.0, 0.0], atol=0.05)


def test_position_servo_is_pd_on_the_integrated_targets() -> None:
    state = _fixed([0.1, -0.2], [0.0, 0.0])
    sim = FakeSim(state)
    kp, kd = np.array([100.0, 50.0]), np.array([2.0, 1.0])
    T, n = 0.002, 2
    act = Actuation(
        sim,
        np.array([1e9, 1e9]),
        mode="position",
        control_dt=T,
        substeps=n,
        n_base=0,
        kp=kp,
        kd=kd,  # type: ignore[arg-type]
    )
    act.reset(state)
    a = np.array([3.0, -1.0])
    q_meas = np.array([0.05, -0.1])
    v_meas = np.array([0.2, 0.0])
    sim.current = _fixed(list(q_meas), list(v_meas))
    steps = 5
    for _ in range(steps):
        act.command(np.zeros(2), a)
        act.step(n)
    # targets at the i-th substep: constant-acceleration motion from the initial state
    h = T / n
    for i, tau in enumerate(sim.torques):
        s = i * h
        q_des = state.q + 0.5 * a * s * s
        v_des = a * s
        np.testing.assert_allclose(tau, kp * (q_des - q_meas) + kd * (v_des - v_meas), atol=1e-9)
    t_end = steps * T
    np.testing.assert_allclose(act.desired().q, state.q + 0.5 * a * t_end**2, atol=1e-15)
    np.testing.assert_allclose(act.desired().v, a * t_end, atol=1e-15)


def test_the_desired_free_flyer_integrates_as_pinocchio() -> None:
    model = pin.Model()
    model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    q0 = np.concatenate(
        [[0.1, 0.2, 0.3], pin.Quaternion(pin.rpy.rpyToMatrix(0.1, -0.2, 0.3)).coeffs()]
    )
    v0 = np.array([0.3, -0.1, 0.2, 0.5, 0.1, -0.4])
    state = State(np.concatenate([q0, [0.0]]), np.concatenate([v0, [0.0]]))
    sim = FakeSim(state)
    act = Actuation(
        sim,
        np.array([1.0]),
        mode="position",
        control_dt=0.01,
        substeps=1,
        n_base=6,  # type: ignore[arg-type]
        kp=np.array([1.0]),
        kd=np.array([0.0]),
    )
    act.reset(state)
    a = np.array([0.5, 0.2, -0.3, 1.0, -2.0, 0.5, 0.0])
    act.command(np.zeros(1), a)
    act.step(1)
    T = 0.01
    expected = pin.integrate(model, q0, v0 * T + 0.5 * a[:6] * T * T)
    np.testing.assert_allclose(act.desired().q[:7], expected, atol=1e-14)
    np.testing.assert_allclose(act.desired().v[:6], v0 + a[:6] * T, atol=1e-15)
