"""Actuation: how the controller's command becomes the joint torques the simulator applies.

Once per control step (period T) the loop hands the command — the QP's torques τ and
joint accelerations q̈ — to :meth:`Actuation.command`, then :meth:`Actuation.step`
advances the simulator by the period's n substeps of length h = T / n. Per substep:

1. the command of d control steps ago (``delay`` d; before step d the first command);
2. the desired torque: ``torque`` mode ``u = τ``; ``position`` mode the PD servo

       u = kp (q_des − q) + kd (q̇_des − q̇)  [+ τ if feedforward],

   with ``q_des``, ``q̇_des`` integrated from the delayed q̈ (constant over the period:
   ``q̇_des(s) = q̇_des,0 + q̈ s``, ``q_des(s) = q_des,0 + q̇_des,0 s + q̈ s²/2`` at time s
   into it; they start at the initial state) and q, q̇ the simulator's true joint state.
   A floating base's desired pose and twist are integrated alike (:meth:`Actuation.desired`:
   the controller's own state when it runs open loop);
3. a first-order low-pass of cut-off f (``bandwidth``, Hz), exact for a step input
   held over h: ``y ← y + (1 − e^{−2π f h}) (u − y)`` (y starts at the first u);
4. plus Gaussian noise of std σ (``noise``, N·m), drawn per substep from the run's
   ``actuation`` stream;
5. saturated at the robot's limits, ``|τ_applied| ≤ τ_max``, in every mode.

:class:`IdealTorque` is the default (``torque`` mode, no delay, bandwidth or noise):
step 5 only, the QP's τ held over the period as the simulator's ``set_torques`` does —
bit-identical to applying τ as solved whenever τ is within the limits, as the QP
(paper eq. 2) keeps it.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from lqpscen.errors import SimulationError
from lqpscen.model.state import State
from lqpscen.sim.protocol import Simulator

FloatArray = NDArray[np.float64]


class IdealTorque:
    """The QP's torques applied as solved, saturated at ``tau_max`` (N·m, (na,))."""

    def __init__(self, sim: Simulator, tau_max: FloatArray) -> None:
        self.sim = sim
        self._hi = np.asarray(tau_max, dtype=np.float64)
        self._lo = -self._hi
        self.applied: FloatArray = np.zeros(self._hi.size)

    def reset(self, state: State) -> None:
        """A new run from ``state`` (nothing to forget)."""

    def command(self, tau: FloatArray, vdot: FloatArray | None) -> None:
        """This control step's torques (``vdot`` is not used)."""
        # min then max into a fresh array: the bits of np.clip, at half its cost
        applied = np.minimum(tau, self._hi)
        np.maximum(applied, self._lo, out=applied)
        self.applied = applied
        self.sim.set_torques(applied)

    def step(self, n: int) -> None:
        """``n`` simulator substeps with the torques held."""
        self.sim.step(n)


class Actuation:
    """Delayed, filtered, noisy torque or position-servo actuation (module docstring).

    ``tau_max`` (na,) N·m; ``control_dt`` T (s); ``substeps`` n per control period;
    ``n_base`` the velocity coordinates before the joints' in ``vdot`` (6 for a free
    flyer); ``kp``, ``kd`` (na,) the servo gains (position mode) ; ``rng`` the noise's
    generator."""

    def __init__(
        self,
        sim: Simulator,
        tau_max: FloatArray,
        *,
        mode: str,
        control_dt: float,
        substeps: int,
        n_base: int,
        delay: int = 0,
        bandwidth: float | None = None,
        noise: float = 0.0,
        kp: FloatArray | None = None,
        kd: FloatArray | None = None,
        feedforward: bool = False,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.sim = sim
        self.mode = mode
        self._hi = np.asarray(tau_max, dtype=np.float64)
        self._lo = -self._hi
        self.na = self._hi.size
        self._n_base = n_base
        self._h = control_dt / substeps
        self._alpha = (
            None if bandwidth is None else 1.0 - math.exp(-2.0 * math.pi * bandwidth * self._h)
        )
        self._noise = noise
        self._rng = rng if rng is not None else np.random.default_rng(0)
        self._kp = None if kp is None else np.asarray(kp, dtype=np.float64)
        self._kd = None if kd is None else np.asarray(kd, dtype=np.float64)
        if mode == "position" and (self._kp is None or self._kd is None):
            raise SimulationError("actuation: the position mode needs kp and kd")
        self._feedforward = feedforward
        self._queue: deque[tuple[FloatArray, FloatArray]] = deque(maxlen=delay + 1)
        self._filtered: FloatArray | None = None
        self._q_des = np.zeros(self.na)
        self._v_des = np.zeros(self.na)
        self._base_q = np.zeros(7 if n_base else 0)  # the base's desired pose (x y z, quat)
        self._base_v = np.zeros(n_base)  # and twist (local linear, local angular)
        self.applied: FloatArray = np.zeros(self.na)
        #: the servos' joint targets at the start of the last period stepped (rad)
        self.period_q_des: FloatArray = np.zeros(self.na)

    def reset(self, state: State) -> None:
        """A new run from ``state``: the servos' targets at its joint state."""
        nq_base = 7 if self._n_base else 0
        self._q_des = np.array(state.q[nq_base:], dtype=np.float64)
        self._v_des = np.array(state.v[self._n_base :], dtype=np.float64)
        self._base_q = np.array(state.q[:nq_base], dtype=np.float64)
        self._base_v = np.array(state.v[: self._n_base], dtype=np.float64)
        self._queue.clear()
        self._filtered = None

    def command(self, tau: FloatArray, vdot: FloatArray | None) -> None:
        """This control step's command: torques (na,) and, from a solved QP, the
        accelerations (nv,); without them (torques held) the joints' q̈ is taken as 0."""
        nv = self._n_base + self.na
        a = np.zeros(nv) if vdot is None else np.array(vdot[:nv], dtype=np.float64)
        self._queue.append((np.array(tau, dtype=np.float64), a))

    def desired(self) -> State:
        """The desired state at the start of this control period: the servos' joint
        targets and the base integrated alike from the QP's base acceleration — the
        controller's own state in open loop (``actuation.feedback = "open_loop"``)."""
        return State(
            np.concatenate([self._base_q, self._q_des]), np.concatenate([self._base_v, self._v_des])
        )

    def step(self, n: int) -> None:
        """``n`` simulator substeps, the applied torque computed at each."""
        tau, a = self._queue[0]
        qdd = a[self._n_base :]
        self.period_q_des = self._q_des  # the targets at the start of this period
        h = self._h
        nq_base = 7 if self._n_base else 0
        total = np.zeros(self.na)
        for i in range(n):
            if self.mode == "position":
                s = i * h
                state = self.sim.state()
                q, v = state.q[nq_base:], state.v[self._n_base :]
                v_des = self._v_des + qdd * s
                q_des = self._q_des + self._v_des * s + 0.5 * qdd * s * s
                u = self._kp * (q_des - q) + self._kd * (v_des - v)  # type: ignore[operator]
                if self._feedforward:
                    u = u + tau
            else:
                u = tau
            if self._alpha is not None:
                if self._filtered is None:
                    self._filtered = np.array(u, dtype=np.float64)
                else:
                    self._filtered = self._filtered + self._alpha * (u - self._filtered)
                u = self._filtered
            if self._noise > 0.0:
                u = u + self._noise * self._rng.standard_normal(self.na)
            applied = np.clip(u, self._lo, self._hi)
            total += applied
            self.sim.set_torques(applied)
            self.sim.step(1)
        if self.mode == "position":
            T = n * h
            self._q_des = self._q_des + self._v_des * T + 0.5 * qdd * T * T
            self._v_des = self._v_des + qdd * T
            if self._n_base:
                self._integrate_base(a[: self._n_base], T)
        self.applied = total / max(n, 1)

    def _integrate_base(self, a: FloatArray, T: float) -> None:
        """The base's desired pose ⊕ exp(ν T + a T²/2) (local twist, SE(3) exponential,
        as ``pinocchio.integrate`` for a free flyer) and twist + a T."""
        step = pin.exp6(pin.Motion(self._base_v * T + 0.5 * a * T * T))
        pose = pin.XYZQUATToSE3(self._base_q) * step
        self._base_q = np.asarray(pin.SE3ToXYZQUAT(pose), dtype=np.float64)
        self._base_v = self._base_v + a * T
