"""Sensing: the state the controller reads instead of the simulator's true state.

``[sensing]`` (:class:`lqpscen.spec.realism.SensingSpec`) makes the measurement of
control step k

    x̃_k = x_{k−d} ⊕ (b + n_k),   n_k ~ N(0, diag σ²)

with d the delay (control steps; before step d the initial state is read), b the
constant bias and n_k Gaussian noise drawn afresh each step from the run's ``sensing``
random stream (:func:`lqpscen.maths.seeding.stream`). Per quantity, in Pinocchio's
coordinates (:class:`lqpscen.model.state.State`):

- joint positions (rad) and velocities (rad/s): added;
- base position (m, world axes): added;
- base orientation: ``R̃ = R · exp([δ]×)``, δ (rad) a rotation vector in the base frame;
- base linear and angular velocity (m/s, rad/s, base frame, as Pinocchio's ``v``): added.

The program (events, behaviours, tasks) and the QP see x̃ only; failure checks and the
trace's ``q/``, ``v/``, ``base/``, ``com/`` columns stay the true state, and the trace
gains ``sensed/q/<joint>``, ``sensed/v/<joint>`` (and ``sensed/base/x|y|z|qx|qy|qz|qw``
for a floating base) — only when sensing is configured, so the trace of a scenario
without ``[sensing]`` has exactly the columns it had.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from numpy.typing import NDArray

from lqpscen.maths.rotations import matrix_to_quat, quat_to_matrix, rotvec_to_quat
from lqpscen.maths.seeding import stream
from lqpscen.model.state import State
from lqpscen.spec.realism import SensingSpec

FloatArray = NDArray[np.float64]

#: Name of the sensing noise's random stream.
STREAM = "sensing"


def sensed_columns(joints: tuple[str, ...] | list[str], floating_base: bool) -> list[str]:
    """The trace columns of the sensed state, in the order :meth:`Sensor.row` fills them."""
    cols = [f"sensed/q/{j}" for j in joints] + [f"sensed/v/{j}" for j in joints]
    if floating_base:
        cols += [f"sensed/base/{a}" for a in ("x", "y", "z", "qx", "qy", "qz", "qw")]
    return cols


class Sensor:
    """Turns the true state of each control step into the measured one (module docstring).

    ``joints``: the actuated joints in state order; ``floating_base``: whether ``q`` starts
    with a free-flyer's 7 coordinates; ``seed``: the run's seed."""

    def __init__(
        self, spec: SensingSpec, joints: tuple[str, ...] | list[str], floating_base: bool, seed: int
    ) -> None:
        self.spec = spec
        self.floating = floating_base
        self.na = len(joints)
        self._rng = stream(seed, STREAM)
        self._history: deque[State] = deque(maxlen=spec.delay + 1)
        nb_q, nb_v = (7, 6) if floating_base else (0, 0)
        self._nbq, self._nbv = nb_q, nb_v
        bias_q = np.full(self.na, spec.bias.joint_position)
        for j, b in spec.bias.joints.items():
            bias_q[list(joints).index(j)] += b
        self._bias_q = bias_q
        self._bias_base = np.asarray(spec.bias.base_position, dtype=np.float64)
        n = spec.noise
        # std of every velocity coordinate, base (local linear, local angular) then joints
        base = (
            [np.full(3, n.base_linear_velocity), np.full(3, n.base_angular_velocity)]
            if floating_base
            else []
        )
        self._std_v = np.concatenate([*base, np.full(self.na, n.joint_velocity)])
        self._bias_v = np.zeros(nb_v + self.na)
        self._bias_v[nb_v:] = spec.bias.joint_velocity
        self._last = State(np.zeros(nb_q + self.na), np.zeros(nb_v + self.na))

    def reset(self) -> None:
        """Forget the history (a new run); the random stream continues."""
        self._history.clear()

    def sense(self, state: State) -> State:
        """The measurement of this control step, given its true ``state`` (not modified)."""
        history = self._history
        history.append(state.copy())
        # deque(maxlen=d+1): the oldest kept is x_{k-d}; before d steps, x_0
        true = history[0]
        n, nbq = self.spec.noise, self._nbq
        rng = self._rng
        q = true.q.copy()
        v = true.v + self._bias_v + self._std_v * rng.standard_normal(self._std_v.size)
        q[nbq:] += self._bias_q + n.joint_position * rng.standard_normal(self.na)
        if self.floating:
            q[:3] += self._bias_base + n.base_position * rng.standard_normal(3)
            delta = n.base_orientation * rng.standard_normal(3)
            if n.base_orientation > 0.0:
                rotation = quat_to_matrix(q[3:7]) @ quat_to_matrix(rotvec_to_quat(delta))
                q[3:7] = matrix_to_quat(rotation)
        self._last = State(q, v)
        return self._last

    def row(self) -> FloatArray:
        """The last measurement as the values of :func:`sensed_columns`."""
        s, nbq, nbv = self._last, self._nbq, self._nbv
        parts = [s.q[nbq:], s.v[nbv:]]
        if self.floating:
            parts.append(s.q[:7])
        return np.concatenate(parts)
