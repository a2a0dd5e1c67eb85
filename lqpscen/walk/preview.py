"""ZMP preview control of the cart-table model (Kajita et al. 2003).

Model. Per horizontal axis the CoM ``c`` (m) at a constant height ``z_c`` is a
triple integrator driven by its jerk ``u`` (m/s^3), held constant over each
period ``T`` (s); the output is the cart-table ZMP ``p = c - (z_c / g) c''``::

    x_{k+1} = A x_k + B u_k,   x = (c, c', c'')
    A = [[1, T, T^2/2], [0, 1, T], [0, 0, 1]],  B = (T^3/6, T^2/2, T),
    p_k = C x_k,  C = (1, 0, -z_c/g).

The discretisation is exact for a piecewise-constant jerk.

Controller (Katayama et al. 1985, as used by Kajita). With the ZMP error
``e_k = p_k - p_ref,k``, the incremental state ``X_k = (e_k, x_k - x_{k-1})``
obeys ``X_{k+1} = At X_k + Bt du_k - I1 (p_ref,k+1 - p_ref,k)`` with
``At = [[1, C A], [0, A]]``, ``Bt = (C B, B)``, ``I1 = (1, 0, 0, 0)`` and
``du_k = u_k - u_{k-1}``. The controller minimises
``sum_k Qe e_k^2 + dx_k' Qx dx_k + R du_k^2`` knowing the reference ``N``
periods ahead and taking it to hold its last value after that. With ``P`` the
solution of the discrete algebraic Riccati equation for
(At, Bt, diag(Qe, Qx, Qx, Qx), R), ``L = (R + Bt' P Bt)^-1``,
``K = L Bt' P At = (G_i, G_x)``, ``Ac = At - Bt K``, the preview gains are
``G_p(j) = -L Bt' (Ac')^(j-1) P I1`` (so ``G_p(1) = -G_i``) and the optimal
first move is

    du_k = -G_i e_k - G_x (x_k - x_{k-1}) - sum_{j=1..N} G_p(j) (p_ref,k+j - p_ref,k+j-1).

Summed over k this is Kajita's law
``u_k = -G_i sum_{i<=k} e_i - G_x x_k - sum_j G_p(j) p_ref,k+j`` plus a
constant fixed by the initial state; carrying ``(x_{k-1}, u_{k-1})`` instead
of the error sum keeps that constant right, so each :meth:`PreviewController.step`
is exactly the first element of the optimal sequence from the state it is
given (the receding horizon of the paper), and the law is shift invariant
(``G_x[0] + sum_{j>=1} G_p(j) = 0``; the sum beyond ``N`` is ``G_tail =
-L Bt' (Ac')^N (I - Ac')^-1 P I1``). The integral action is in the
accumulation of the increments: a constant disturbance leaves no ZMP error.

Period and weights. The gains are computed once, for the period ``dt`` (the
control period, 1 ms, by default: the state needs no interpolation, and one
step with 1600 preview gains for 1.6 s costs about 30 us in Python). The weights are
given as for Kajita's period ``weights_period = 5 ms`` (``Qe = 1``,
``R = 1e-6``) and rescaled to ``dt``: the sums above approximate
``(1/T) int (Qe e^2 + T^2 R u'^2 + T^2 Qx x'^2) dt``, so ``R`` and ``Qx`` are
multiplied by ``(weights_period / dt)^2``, which keeps the closed-loop poles in
continuous time (and the motion) the same whatever ``dt``. Set
``weights_period = dt`` to pass raw weights.

Closing the loop on the robot. Two ways, both supported:

- open loop (recommended to start with): run the preview model on its own,
  its state advanced by :meth:`PreviewController.step` each control period, and
  give the CoM task that state as reference,
  ``c''_des = c''_model + Kp (c_model - c) + Kd (c'_model - c')`` (paper
  eq. 11), with the step's ``com``, ``com_velocity`` (the model at the start
  of the period) and ``com_acceleration``. The reference is
  smooth whatever the sensors do, and the CoM task's gains set the stiffness;
  but a push or a model error is only fought by the PD, the plan is not
  re-optimised.
- measured: re-initialise the model from the measured CoM and CoM velocity
  before every step (:meth:`CartTableState.with_measurement`, or
  ``PreviewTracker.step(measured_com, measured_velocity)``), keeping the
  model's ``c''`` and memory, and use ``com_acceleration`` directly (with a
  small PD on top if wished). The preview then re-plans from where the robot
  is; the increments carry integral action, so a constant push or a 10% CoM
  height error still ends with the ZMP centred (tested). It feeds measurement
  noise through like a PD of roughly Kp = 180 1/s^2 and Kd = 42 1/s (measured
  at 1 ms, z_c = 0.53 m: 0.1 mm of CoM noise gives 0.018 m/s^2 rms of
  acceleration, 1 mm/s of velocity noise 0.042 m/s^2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from lqpscen.errors import CompileError
from lqpscen.walk.footsteps import FootstepPlan
from lqpscen.walk.pose import FloatArray

GRAVITY = 9.81  # m/s^2


@dataclass(frozen=True, eq=False)
class CartTableModel:
    """The discrete cart-table model of one axis (see the module docstring).

    ``a`` (3, 3), ``b`` (3,), ``c`` (3,); ``dt`` in s, ``com_height`` in m,
    ``gravity`` in m/s^2.
    """

    dt: float
    com_height: float
    gravity: float
    a: FloatArray
    b: FloatArray
    c: FloatArray

    @staticmethod
    def build(dt: float, com_height: float, gravity: float = GRAVITY) -> CartTableModel:
        """The model for period ``dt`` (s) and CoM height ``com_height`` (m)."""
        for name, value in (("dt", dt), ("com_height", com_height), ("gravity", gravity)):
            if not (math.isfinite(value) and value > 0.0):
                raise CompileError(f"preview controller {name}: must be > 0, got {value}")
        a = np.array([[1.0, dt, dt * dt / 2.0], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
        b = np.array([dt**3 / 6.0, dt * dt / 2.0, dt])
        c = np.array([1.0, 0.0, -com_height / gravity])
        return CartTableModel(float(dt), float(com_height), float(gravity), a, b, c)


@dataclass(frozen=True, eq=False)
class PreviewGains:
    """Gains of the preview law (see the module docstring).

    ``integral`` is ``G_i`` (m/s^3 per m of summed error), ``state`` is ``G_x``
    (3,), ``preview`` is ``G_p(1..N)`` (N,), ``tail`` is ``G_tail`` (the sum of
    the gains beyond N, for checks: it is not used by the law); also the
    Riccati solution ``riccati`` (4, 4), the closed-loop matrix ``closed_loop``
    (4, 4) and the weights actually used, ``q_e``, ``q_x``, ``r``.
    """

    integral: float
    state: FloatArray
    preview: FloatArray
    tail: float
    riccati: FloatArray
    closed_loop: FloatArray
    q_e: float
    q_x: float
    r: float


def preview_gains(
    model: CartTableModel, n_preview: int, q_e: float, q_x: float, r: float
) -> PreviewGains:
    """Solve the Riccati equation and the preview gains for ``n_preview`` samples."""
    a, b, c = model.a, model.b, model.c
    at = np.zeros((4, 4))
    at[0, 0] = 1.0
    at[0, 1:] = c @ a
    at[1:, 1:] = a
    bt = np.concatenate([[c @ b], b]).reshape(4, 1)
    q = np.diag([q_e, q_x, q_x, q_x])
    rr = np.array([[r]])
    import scipy.linalg  # here: ~0.3 s to import, and validate never needs it

    try:
        p = scipy.linalg.solve_discrete_are(at, bt, q, rr)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise CompileError(
            f"preview controller: no stabilising Riccati solution for q_e={q_e}, q_x={q_x}, "
            f"r={r} at dt={model.dt} s ({exc})"
        ) from exc
    lam = 1.0 / (r + float(bt[:, 0] @ p @ bt[:, 0]))
    k = lam * (bt.T @ p @ at).reshape(4)
    closed = at - bt @ k.reshape(1, 4)
    x = p[:, 0].copy()  # P I1
    preview = np.empty(n_preview)
    for j in range(n_preview):
        preview[j] = -lam * float(bt[:, 0] @ x)
        x = closed.T @ x
    # After the loop x = (Ac')^N P I1; the geometric tail sums the gains beyond N.
    tail_vec = np.linalg.solve(np.eye(4) - closed.T, x)
    tail = -lam * float(bt[:, 0] @ tail_vec)
    return PreviewGains(
        integral=float(k[0]),
        state=k[1:].copy(),
        preview=preview,
        tail=tail,
        riccati=p,
        closed_loop=closed,
        q_e=float(q_e),
        q_x=float(q_x),
        r=float(r),
    )


@dataclass(frozen=True, eq=False)
class CartTableState:
    """State of the preview model for both axes.

    ``x`` is (3, 2): rows CoM position (m), velocity (m/s), acceleration
    (m/s^2); columns the world x and y axes. ``x_previous`` (3, 2) is the state
    one period earlier and ``jerk_previous`` (2,, m/s^3) the jerk applied since:
    the memory of the incremental law (it holds the integral action).
    """

    x: FloatArray
    x_previous: FloatArray
    jerk_previous: FloatArray

    @staticmethod
    def at_rest(com_xy: ArrayLike) -> CartTableState:
        """The CoM at rest at ``com_xy`` (m), at rest one period ago too."""
        x = np.zeros((3, 2))
        x[0] = np.asarray(com_xy, dtype=float).reshape(2)
        return CartTableState(x, x.copy(), np.zeros(2))

    @property
    def com(self) -> FloatArray:
        """CoM (x, y) in m."""
        return self.x[0]

    @property
    def com_velocity(self) -> FloatArray:
        """CoM velocity (x, y) in m/s."""
        return self.x[1]

    @property
    def com_acceleration(self) -> FloatArray:
        """CoM acceleration (x, y) in m/s^2."""
        return self.x[2]

    def with_measurement(
        self,
        com: ArrayLike,
        com_velocity: ArrayLike,
        com_acceleration: ArrayLike | None = None,
    ) -> CartTableState:
        """This state with the CoM position and velocity replaced by measured values.

        The acceleration is kept (the model's, unless given: a measured
        acceleration is usually too noisy to feed back) and so is the memory,
        so the next step sees the jump as a state increment.
        """
        x = self.x.copy()
        x[0] = np.asarray(com, dtype=float).reshape(2)
        x[1] = np.asarray(com_velocity, dtype=float).reshape(2)
        if com_acceleration is not None:
            x[2] = np.asarray(com_acceleration, dtype=float).reshape(2)
        return CartTableState(x, self.x_previous.copy(), self.jerk_previous.copy())


@dataclass(frozen=True, eq=False)
class PreviewStep:
    """Result of one preview step (all (2,), world x and y).

    ``jerk`` (m/s^3) is the first element of the optimal sequence, held over the
    period; ``state`` the model state one period later; ``com_acceleration``
    (m/s^2) the mean CoM acceleration over the period, ``c'' + u T / 2`` — the
    constant acceleration that reproduces the model's velocity change, to use as
    the CoM task's desired acceleration; ``com`` (m) and ``com_velocity``
    (m/s) the model state at the start of the period (the CoM task's reference
    position and velocity for this control step); ``zmp`` (m) the model ZMP
    ``C x_k`` at the start of the period and ``zmp_error`` ``C x_k - p_ref,k``.
    """

    jerk: FloatArray
    state: CartTableState
    com_acceleration: FloatArray
    zmp: FloatArray
    zmp_error: FloatArray
    com: FloatArray
    com_velocity: FloatArray


class PreviewController:
    """Kajita's ZMP preview controller on the cart-table model, both axes.

    ``dt`` is the preview period (s; use the control period), ``com_height``
    the CoM height z_c (m), ``horizon`` the preview time (s; ``N =
    round(horizon / dt)`` samples), ``q_e``/``q_x``/``r`` the weights of the
    ZMP error, of the state increments and of the jerk increments, given for
    the period ``weights_period`` (s) and rescaled to ``dt`` (module
    docstring). Gains are computed once, here.
    """

    def __init__(
        self,
        dt: float,
        com_height: float,
        horizon: float = 1.6,
        q_e: float = 1.0,
        r: float = 1e-6,
        q_x: float = 0.0,
        weights_period: float = 0.005,
        gravity: float = GRAVITY,
    ) -> None:
        self.model = CartTableModel.build(dt, com_height, gravity)
        if not (math.isfinite(horizon) and horizon >= dt):
            raise CompileError(
                f"preview controller horizon: must be at least one period ({dt} s), got {horizon}"
            )
        for name, value in (("q_e", q_e), ("r", r), ("weights_period", weights_period)):
            if not (math.isfinite(value) and value > 0.0):
                raise CompileError(f"preview controller {name}: must be > 0, got {value}")
        if not (math.isfinite(q_x) and q_x >= 0.0):
            raise CompileError(f"preview controller q_x: must be >= 0, got {q_x}")
        scale = (weights_period / dt) ** 2
        self.horizon = float(horizon)
        self.n_preview = max(1, round(horizon / dt))
        self.gains = preview_gains(self.model, self.n_preview, q_e, q_x * scale, r * scale)
        # sum_j G(j) (w[j] - w[j-1]) = h @ w with h[m] = G(m) - G(m+1), G(0) = G(N+1) = 0:
        # the whole preview is one product with the window.
        gp = self.gains.preview
        self._g_window = np.concatenate([[0.0], gp]) - np.concatenate([gp, [0.0]])
        self._b_column = self.model.b.reshape(3, 1)

    @property
    def dt(self) -> float:
        """Preview period (s)."""
        return self.model.dt

    @property
    def window_length(self) -> int:
        """Rows a ZMP reference window must have: ``p_ref,k .. p_ref,k+N``."""
        return self.n_preview + 1

    def zmp(self, state: CartTableState) -> FloatArray:
        """Cart-table ZMP ``c - (z_c/g) c''`` of ``state`` (m)."""
        return self.model.c @ state.x

    def step(self, state: CartTableState, zmp_ref_window: ArrayLike) -> PreviewStep:
        """One receding-horizon step from ``state`` at time k.

        ``zmp_ref_window`` is (N + 1, 2): the reference at k, k+1, ..., k+N (m);
        longer windows are cut, and the reference is taken to hold its last
        value beyond them.
        """
        window = np.asarray(zmp_ref_window, dtype=float)
        n = self.n_preview
        if window.ndim != 2 or window.shape[1] != 2 or window.shape[0] < n + 1:
            raise CompileError(
                f"preview controller: the ZMP reference window must be ({n + 1}, 2) "
                f"(now and {n} periods ahead), got {window.shape}"
            )
        g = self.gains
        zmp = self.model.c @ state.x
        error = zmp - window[0]
        increment = -(
            g.integral * error
            + g.state @ (state.x - state.x_previous)
            + self._g_window @ window[: n + 1]
        )
        jerk = state.jerk_previous + increment
        x_next = self.model.a @ state.x + self._b_column * jerk
        return PreviewStep(
            jerk=jerk,
            state=CartTableState(x_next, state.x, jerk),
            com_acceleration=state.x[2] + jerk * (0.5 * self.model.dt),
            zmp=zmp,
            zmp_error=error,
            com=state.x[0].copy(),
            com_velocity=state.x[1].copy(),
        )


class PreviewTracker:
    """The preview controller running along a footstep plan, one period per call.

    Samples the plan's ZMP reference once at ``t0 + k dt`` (k = 0 ... past the
    plan's end plus the horizon) and slides the window. The model starts at
    rest at ``com_xy`` (default: the reference at ``t0``, the centre of the
    feet), or from ``state`` if given (e.g. the measured CoM after getting up).

    Start the tracker at least 1 s (better a horizon) before the plan's
    ``start_time``: the CoM must begin to move before the ZMP does, and with
    less lead the first shift is tracked worse (measured with z_c = 0.53 m,
    1.6 s horizon: peak ZMP error 0.6 mm with 1 s of lead, 5 mm with 0.5 s,
    42 mm with none).
    """

    def __init__(
        self,
        controller: PreviewController,
        plan: FootstepPlan,
        t0: float,
        com_xy: ArrayLike | None = None,
        state: CartTableState | None = None,
    ) -> None:
        self.controller = controller
        self.plan = plan
        self.t0 = float(t0)
        dt = controller.dt
        n_plan = max(0, math.ceil((plan.end_time - self.t0) / dt)) + 1
        self.reference = plan.zmp_reference(
            self.t0 + dt * np.arange(n_plan + controller.n_preview + 1)
        )
        start = self.reference[0] if com_xy is None else com_xy
        self.state = CartTableState.at_rest(start) if state is None else state
        self.k = 0

    @property
    def time(self) -> float:
        """Time of the current state (s)."""
        return self.t0 + self.k * self.controller.dt

    def window(self, k: int) -> FloatArray:
        """Reference rows ``k .. k + N``, padded with the plan's final value."""
        n = self.controller.window_length
        rows = self.reference[k : k + n]
        if rows.shape[0] < n:
            rows = np.vstack([rows, np.repeat(self.reference[-1:], n - rows.shape[0], axis=0)])
        return rows

    def step(
        self, measured_com: ArrayLike | None = None, measured_velocity: ArrayLike | None = None
    ) -> PreviewStep:
        """Advance one period; with a measurement, re-initialise the model from it first."""
        if (measured_com is None) != (measured_velocity is None):
            raise CompileError(
                "preview tracker: give both the measured CoM and its velocity, or neither"
            )
        if measured_com is not None and measured_velocity is not None:
            self.state = self.state.with_measurement(measured_com, measured_velocity)
        out = self.controller.step(self.state, self.window(self.k))
        self.state = out.state
        self.k += 1
        return out
