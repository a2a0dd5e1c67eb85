"""Joint position limits with an anticipation horizon (eq. 3) and joint velocity
limits (eq. 4), both as bounds on the joint accelerations v̇ⱼ.

Both constraints are linear in v̇ⱼ alone, so they become simple variable bounds
``x_l ≤ v̇ⱼ ≤ x_u`` of the QP (which PIQP treats far more cheaply than general
inequality rows) and never need a matrix.

:class:`JointLimitTerm` is both as one constraint term: they are intersected by
:func:`combine`'s rule (the velocity bounds win where the two conflict), which
needs both at once.
"""

from __future__ import annotations

import math
from typing import Final, NamedTuple

import numpy as np
from numpy.typing import NDArray

from lqpscen.constraints.base import ConstraintTerm, Declaration, Step, TermRows, tighten
from lqpscen.errors import CompileError

FloatArray = NDArray[np.float64]

#: ``ndarray.min`` without its Python-level wrapper (the same reduction)
_min = np.minimum.reduce

#: how eq. 3 damps a joint's approach to its limit (JointPositionLimits)
DAMPING: Final = ("critical", "paper")


class Bounds(NamedTuple):
    """``lo ≤ v̇ⱼ ≤ hi`` (rad/s²), one entry per actuated joint."""

    lo: FloatArray
    hi: FloatArray


class JointPositionLimits:
    """Eq. 3: ``q_min ≤ q + v h + v̇ h²/2 ≤ q_max`` — the position reached after
    the horizon ``h`` (s) at constant acceleration stays within the limits (rad)::

        2 (q_min − q − v h) / h²  ≤  v̇  ≤  2 (q_max − q − v h) / h²

    The paper's trick is the horizon: looking ``h`` ahead instead of one period
    makes the joint brake early and gently (a long h) or late and hard (a short
    h). But eq. 3 only bounds the position *at* ``t = h``: when it is active the
    distance ``x`` to the limit obeys ``ẍ = −(2/h²) x − (2/h) ẋ``, an oscillator
    with damping ratio 1/√2, and a joint arriving fast overshoots its limit
    (by about 1 cm for 0.3 rad/s with h = 0.1 s, measured in the closed loop).

    Critical damping (``damping="critical"``; the default is ``"paper"``). Bounding the
    approach velocity harder, ::

        v̇ ≤ 2 (q_max − q) / h² − (2/h) v − κ max(v, 0),   κ = (2√2 − 2) / h

    (and the mirror image at ``q_min``), makes the bound, once it binds, the
    critically damped ``ẍ = −(2/h²) x − (2√2/h) ẋ`` (natural period ``τ = h/√2``,
    damping ratio 1). Where the two sides' damped bounds cross (a joint moving
    towards one limit faster than ``k (q_max − q_min) / κ``), that joint keeps eq. 3 as
    published, whose interval is never empty. Its solution ``x(t) = (x₀ + (ẋ₀ + x₀/τ) t) e^{−t/τ}`` stays
    positive when ``v₀ ≤ x₀/τ`` at engagement, which holds whenever the bound
    engages while the joint's wanted acceleration is above ``−2 x₀/h²`` (a joint
    coasting or pushed towards its limit): the joint then comes to its limit
    without overshoot, so the braking bound below never has to catch it. The bound
    is a linear function of ``(q, v)`` (the ``max`` only drops the extra term for
    motion away from the limit, where eq. 3 is kept as published), so from one
    control period to the next it moves by ``(2/h²) |v| dt + (2√2/h) |v̇| dt``: it
    engages and releases without a step in v̇, hence without a torque step. The
    paper's eq. 3 alone (``damping="paper"``) has ``ζ = 1/√2``; the braking bound
    then engages near the limit with a step from eq. 3's deceleration to ``b``
    (measured on ``reach.toml``: a 6.5 N·m torque step in one control step, against
    0.11 N·m critically damped; docs/figures/README.md, Fig. 4). The horizon keeps its meaning
    in both: a short h brakes later and harder.

    Braking (viability) bound, added to eq. 3 so that limits are never crossed:
    with a braking deceleration ``b`` (rad/s², per joint) the joint must, after
    one period of semi-implicit Euler (``v⁺ = v + v̇ dt``, ``q⁺ = q + v⁺ dt``),
    still be able to stop before the limit: ``q⁺ + v⁺²/(2b) ≤ q_max``, i.e.
    ``v⁺ ≤ −b dt + √(b² dt² + 2 b (q_max − q))`` — linear in v̇, and symmetric at
    ``q_min``. Its default ``b = v_max / h`` (stop the fastest allowed motion
    within the horizon) keeps the paper's meaning of h: a short horizon brakes
    later and harder. Far from the limits eq. 3 is the tighter of the two. An
    infinite ``b`` (a joint without a velocity limit) takes the bound's limit
    ``b → ∞``, ``v⁺ ≤ (q_max − q)/dt``: never past the limit within one period.

    Feasibility. Eq. 3 demands decelerations that grow like ``2 v / h`` and
    ``2 (q − q_max) / h²``: with a short horizon and a joint already moving fast
    towards its limit, or already past it after a disturbance, no torque within
    eq. 2 can deliver them and the whole QP would become infeasible — the
    controller would stop exactly when it is most needed. So the demanded
    deceleration is capped at stopping the joint within one period ``dt``::

        v̇ ≤ max(upper bound, −max(v, 0)/dt),   v̇ ≥ min(lower bound, max(−v, 0)/dt)

    The cap never allows motion further past a limit (the joint may at most keep
    its speed away from it, or stop), and it only binds when the joint is past
    the limit or, for ``h < 2 dt``, predicted to pass it within the period.
    Where eq. 3 and the braking bound cross (possible only in states no
    controller step should lead to), the braking bound wins. ``h < dt`` is
    refused: eq. 3 is then a one-period prediction with the ``h²/2``
    coefficient while the integrator moves a joint by ``v̇ dt²`` per period.
    """

    def __init__(
        self,
        q_min: FloatArray,
        q_max: FloatArray,
        horizon: float,
        dt: float,
        braking: FloatArray | None = None,
        damping: str = "paper",
    ) -> None:
        if not dt > 0:
            raise CompileError(f"control period dt must be positive, got {dt!r} s")
        if not horizon >= dt:
            raise CompileError(
                f"joint-limit horizon h = {horizon!r} s is shorter than the control period "
                f"dt = {dt!r} s; use h ≥ dt (h ≥ 2 dt recommended)"
            )
        if damping not in DAMPING:
            raise CompileError(
                f"joint-limit damping {damping!r} is not one of {', '.join(map(repr, DAMPING))}"
            )
        self.damping = damping
        #: the extra approach-velocity gain κ of critical damping (1/s), 0 for "paper"
        self.kappa = (2.0 * math.sqrt(2.0) - 2.0) / float(horizon) if damping == "critical" else 0.0
        self.q_min = np.asarray(q_min, dtype=float)
        self.q_max = np.asarray(q_max, dtype=float)
        self.horizon = float(horizon)
        self.dt = float(dt)
        self.braking = None if braking is None else np.asarray(braking, dtype=float)
        if self.braking is not None and not np.all(self.braking > 0):
            raise CompileError("joint braking decelerations must be positive (rad/s²)")
        # constants of the per-step computation (see bounds), as full (2, n) arrays:
        # same-shape ufuncs cost about half as much as broadcasting ones at this size
        self._sgn = np.array([[1.0], [-1.0]])
        self._lim_s = np.stack((self.q_max, -self.q_min))  # sg · limit
        self._k = 2.0 / (self.horizon * self.horizon)
        #: joints whose braking deceleration is infinite (an unbounded velocity limit):
        #: their viability bound is its limit b → ∞, ``v⁺ ≤ (q_max − q)/dt``
        self._instant: NDArray[np.intp] | None = None
        if self.braking is not None:
            instant = np.flatnonzero(np.isposinf(self.braking))
            b = self.braking
            if instant.size:
                self._instant = instant
                b = np.where(np.isposinf(b), 1.0, b)  # placeholder, overwritten per step
            bdt = b * self.dt
            self._bdt = np.stack((bdt, bdt))
            self._bdt2 = self._bdt * self._bdt
            self._2b = np.stack((2.0 * b, 2.0 * b))

    def horizon_bounds(self, q: FloatArray, v: FloatArray) -> Bounds:
        """Eq. 3 alone, as bounds on v̇ⱼ (rad/s²), with the critical damping term when
        ``damping="critical"`` (class docstring)."""
        h = self.horizon
        k = 2.0 / (h * h)
        lo, hi = k * (self.q_min - q - v * h), k * (self.q_max - q - v * h)
        if not self.kappa:
            return Bounds(lo, hi)
        lo_d = lo + self.kappa * np.maximum(-v, 0.0)
        hi_d = hi - self.kappa * np.maximum(v, 0.0)
        crossed = lo_d > hi_d
        return Bounds(np.where(crossed, lo, lo_d), np.where(crossed, hi, hi_d))

    def braking_bounds(self, q: FloatArray, v: FloatArray) -> Bounds | None:
        """The viability bounds on v̇ⱼ (rad/s²), or None without braking decelerations."""
        b = self.braking
        if b is None:
            return None
        dt = self.dt
        up = np.maximum(self.q_max - q, 0.0)
        down = np.maximum(q - self.q_min, 0.0)
        instant = np.isposinf(b)
        b = np.where(instant, 1.0, b)
        bdt = b * dt
        v_hi = np.where(instant, up / dt, -bdt + np.sqrt(bdt * bdt + 2.0 * b * up))
        v_lo = np.where(instant, -down / dt, bdt - np.sqrt(bdt * bdt + 2.0 * b * down))
        return Bounds((v_lo - v) / dt, (v_hi - v) / dt)

    def bounds(
        self, q: FloatArray, v: FloatArray, velocity: JointVelocityLimits | None = None
    ) -> Bounds:
        """Bounds on v̇ⱼ (rad/s²) at joint positions ``q`` and rates ``v``: eq. 3,
        the braking bound and the cap, as described in the class docstring; with
        ``velocity``, intersected with its eq. 4 bounds as :func:`combine` does
        (the same values as ``combine(self.bounds(q, v), velocity.bounds(v))``).

        Both sides are computed at once in "upper form": row 0 bounds v̇ from
        above, row 1 bounds −v̇ from above, and every quantity is multiplied by
        the row's sign ``sg`` = ±1 first (exact in floating point), so the q_min
        side is the mirror image of the q_max side and this per-step hot path
        makes half the array operations (same values as :meth:`horizon_bounds`
        and :meth:`braking_bounds` combined)."""
        inv_dt = 1.0 / self.dt
        sq = self._sgn * q
        sv = self._sgn * v
        svp = np.maximum(sv, 0.0)  # the speed towards each side's limit
        U = self._lim_s - (sq + sv * self.horizon)
        U *= self._k
        # a side crossed the other (upper form: W[0] < −W[1]) iff W[0] + W[1] < 0,
        # exactly (a rounded sum has the sign of the exact one), so one sum and one
        # minimum tell whether any joint did; the mask is built only then. The minimum
        # is NaN when one joint's sum is (a NaN in its state): `not ≥ 0` then builds
        # the mask too, which decides each joint alone, as the definition does
        if self.kappa:
            Ud = U - self.kappa * svp
            # crossed: a joint fast towards a near limit keeps eq. 3 as published
            if not _min(Ud[0] + Ud[1], initial=np.inf) >= 0.0:
                crossed = Ud[0] < -Ud[1]
                Ud[:, crossed] = U[:, crossed]
            U = Ud
        if self.braking is not None:
            D = self._lim_s - sq
            np.maximum(D, 0.0, out=D)
            D *= self._2b
            D += self._bdt2
            Ub = np.sqrt(D, out=D)
            Ub -= self._bdt
            if self._instant is not None:
                m = self._instant
                Ub[:, m] = np.maximum(self._lim_s[:, m] - sq[:, m], 0.0) * inv_dt
            Ub -= sv
            Ub *= inv_dt
            W = np.minimum(U, Ub)
            if not _min(W[0] + W[1], initial=np.inf) >= 0.0:
                crossed = W[0] < -W[1]
                W[:, crossed] = Ub[:, crossed]
        else:
            W = U
        cap = svp * -inv_dt
        np.maximum(W, cap, out=W)
        if velocity is not None:
            V = velocity.upper_form(sv)
            Wv = np.minimum(W, V)
            if not _min(Wv[0] + Wv[1], initial=np.inf) >= 0.0:
                crossed = Wv[0] < -Wv[1]
                Wv[:, crossed] = V[:, crossed]
            W = Wv
        return Bounds(-W[1], W[0])

    def predicted(self, q: FloatArray, v: FloatArray, vdot: FloatArray) -> FloatArray:
        """``q + v h + v̇ h²/2``: the quantity eq. 3 bounds (rad)."""
        h = self.horizon
        return q + v * h + 0.5 * vdot * h * h


class JointVelocityLimits:
    """Eq. 4: ``−v_max ≤ v + v̇ dt ≤ v_max`` (rad/s) — the velocity after one
    control period stays within the limits, i.e.
    ``(−v_max − v)/dt ≤ v̇ ≤ (v_max − v)/dt``. Always feasible on its own
    (``v_max ≥ 0``), which is why it wins where it conflicts with eq. 3
    (see :func:`combine`)."""

    def __init__(self, v_max: FloatArray, dt: float) -> None:
        if not dt > 0:
            raise CompileError(f"control period dt must be positive, got {dt!r} s")
        self.v_max = np.asarray(v_max, dtype=float)
        self.dt = float(dt)
        self._v_max2 = np.stack((self.v_max, self.v_max))

    def bounds(self, v: FloatArray) -> Bounds:
        dt = self.dt
        return Bounds((-self.v_max - v) / dt, (self.v_max - v) / dt)

    def upper_form(self, sv: FloatArray) -> FloatArray:
        """The bounds as (2, n) upper bounds on ``(v̇, −v̇)`` given ``sv = (v, −v)``
        stacked: ``(v_max − sv) / dt`` (what :meth:`JointPositionLimits.bounds`
        intersects with; the same numbers as :meth:`bounds`)."""
        return (self._v_max2 - sv) / self.dt


def combine(position: Bounds | None, velocity: Bounds | None, na: int) -> Bounds:
    """Intersection of the eq. 3 and eq. 4 bounds on v̇ⱼ.

    Where the intersection is empty (only possible when a joint is already past
    a position or velocity limit), that joint keeps the velocity bounds alone:
    they are always non-empty and keep the one-period linearisation of eq. 1
    valid, while the capped eq. 3 bound would otherwise make the QP infeasible.
    """
    lo = np.full(na, -np.inf)
    hi = np.full(na, np.inf)
    if position is not None:
        lo = np.maximum(lo, position.lo)
        hi = np.minimum(hi, position.hi)
    if velocity is not None:
        lo = np.maximum(lo, velocity.lo)
        hi = np.minimum(hi, velocity.hi)
        crossed = lo > hi
        if crossed.any():
            lo[crossed] = velocity.lo[crossed]
            hi[crossed] = velocity.hi[crossed]
    return Bounds(lo, hi)


class AccelerationError:
    """The acceleration each joint fell short of the plan by, ``ê`` (rad/s²), for eq. 3
    on the realised motion.

    Eqs. 3 and 4 and the braking bound constrain the planned v̇ⱼ, which is what the
    joint does only as far as the controller's model (eq. 1) is right. Under a model
    error the realised acceleration differs from the plan by ``e = (v_k − v_{k−1})/dt −
    v̇_plan,k−1``; a steady ``e`` makes eq. 3 useless — a joint planned to brake at
    11.5 rad/s² that really coasts (``box_heavy``: ``e ≈ −12`` rad/s² on the wrist yaws,
    the unmodelled kilogram of the held box) keeps its speed into its limit, and only
    the braking bound, engaging within millimetres, stops it with a torque step
    (docs/simulation.md, "box_heavy"). Bounding ``v̇ + ê`` instead, i.e. shifting every
    bound on v̇ⱼ by ``−ê``, makes eq. 3 act on the realised motion. ``ê`` is ``e``
    low-passed with ``time_constant`` T (s): ``ê ← ê + dt/(T + dt) · (e − ê)``, so a
    one-period spike (an impact, a simulator contact dropping for a step) moves it by a
    fraction ``dt/(T + dt)`` only. Until two steps are seen ``ê`` is 0.

    Per step :meth:`estimate` is called with the joints' rates at the step's start and
    :meth:`planned` with the accelerations the controller then planned; a step without
    a plan (its QP not solved) leaves ``ê`` as it was."""

    def __init__(self, dt: float, time_constant: float) -> None:
        if not dt > 0:
            raise CompileError(f"control period dt must be positive, got {dt!r} s")
        if not (math.isfinite(time_constant) and time_constant >= 0):
            raise CompileError(
                f"joint-limit acceleration_error_filter must be a finite number ≥ 0 s, "
                f"got {time_constant!r}"
            )
        self.dt = float(dt)
        self.time_constant = float(time_constant)
        self._alpha = self.dt / (self.time_constant + self.dt)
        self._v: FloatArray | None = None
        self._plan: FloatArray | None = None
        #: the current estimate ê (rad/s²), None before two steps
        self.value: FloatArray | None = None

    def estimate(self, v: FloatArray) -> FloatArray | None:
        """Update ``ê`` with the joints' rates ``v`` (rad/s) at this step's start."""
        if self._v is not None and self._plan is not None:
            e = (v - self._v) / self.dt - self._plan
            self.value = e if self.value is None else self.value + self._alpha * (e - self.value)
        self._v = np.array(v, dtype=float)
        self._plan = None
        return self.value

    def planned(self, vdot: FloatArray) -> None:
        """The accelerations planned for the joints at this step (rad/s²)."""
        self._plan = np.array(vdot, dtype=float)


class JointLimitTerm(ConstraintTerm[None]):
    """Eqs. 3 and 4 as a constraint term: bounds on the actuated v̇ⱼ (rad/s²),
    computed each step at the joints' positions and rates (see
    :meth:`JointPositionLimits.bounds` and :func:`combine`), intersected with the
    bounds other terms set. With an ``observer`` (:class:`AccelerationError`) the
    bounds are on the realised acceleration ``v̇ + ê``: every bound shifted by ``−ê``."""

    def __init__(
        self,
        position: JointPositionLimits | None,
        velocity: JointVelocityLimits | None,
        name: str = "joint limits (eqs. 3-4)",
        observer: AccelerationError | None = None,
    ) -> None:
        if position is None and velocity is None:
            raise CompileError(f"{name}: neither position nor velocity limits given")
        super().__init__(name)
        self.position = position
        self.velocity = velocity
        self.observer = observer
        self._declaration = Declaration(bounds=True)

    def declare(self, state: None = None) -> Declaration:
        return self._declaration

    def bounds(self, q: FloatArray, v: FloatArray) -> Bounds:
        """The bounds on v̇ⱼ (rad/s²) at joint positions ``q`` (rad) and rates ``v`` (rad/s)."""
        if self.position is not None:
            return self.position.bounds(q, v, self.velocity)
        return combine(None, self.velocity.bounds(v), len(v))  # type: ignore[union-attr]

    def fill(self, step: Step, rows: TermRows, state: None = None) -> None:
        robot = step.robot
        q, v = robot.joint_positions(step.state), robot.joint_velocities(step.state)
        if self.position is not None:  # self.bounds, without the call on the hot path
            jb = self.position.bounds(q, v, self.velocity)
        else:
            jb = combine(None, self.velocity.bounds(v), len(v))  # type: ignore[union-attr]
        if self.observer is not None:
            e = self.observer.estimate(v)
            if e is not None:
                jb = Bounds(jb.lo - e, jb.hi - e)
        tighten(step.lower, step.upper, step.workspace.actuated, jb.lo, jb.hi)
