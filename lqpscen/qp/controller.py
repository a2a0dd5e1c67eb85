"""The LQP controller: weighted (eq. 12, §4.1) and hierarchical (§4.2) QPs,
assembled from the robot's current state, the tasks and the constraints.

Variables of every QP: ``x = (v̇ ∈ R^nv, f)`` where ``f`` stacks the point
forces of the active contacts (3 per point, N, world axes) and the forces of
the active loop closures (3 or 6 each). τ is not a variable: it is eliminated
through the actuated rows of eq. 1, ``τ = T x + t₀``
(:mod:`lqpscen.constraints.dynamics`), and recovered from the solution.

Constraints (in every level): the base rows of eq. 1 and the contact (eq. 5)
and closure (eq. 8) acceleration rows as equalities; torque bounds (eq. 2)
through ``T x + t₀`` and the friction pyramids (eq. 6) as inequality rows; the
joint position (eq. 3) and velocity (eq. 4) limits as bounds on v̇ⱼ.

Cost of a level, written ``½ xᵀPx + cᵀx`` up to a constant::

    Σᵢ ‖√wᵢ ∘ (Jᵢ v̇ + J̇ᵢ v − v̇desᵢ)‖² + ατ ‖τ‖² + αf Σ_c w_c ‖f_c‖² + αv ‖v̇‖²

(wᵢ a task weight, a scalar or one per row; w_c a contact's or closure's
force weight). In weighted mode all tasks of all levels are in one QP. In
hierarchical mode level k's QP holds its own tasks, and the optimal task
residuals of every level above it as equalities ``δ = δ*`` (§4.2). Those rows,
``Jᵢ v̇ = Jᵢ v̇*``, are redundant with each other and with the physical
equalities as soon as tasks overlap (a posture and a hand task, a foot task
and its contact); they are therefore reduced to the new directions they
constrain (the rows projected off the equalities already present, and an
orthonormal basis of those when they are rank-deficient), which is the same
affine set without the rank deficiency that slows an interior-point solver
down and makes the screening's Schur complement singular.

Speed (issue 3 item 8, measured with ``tools/bench_step.py``): τ eliminated
(62 instead of 94 variables for the iCub on two feet); 6 rows per planar
contact instead of 3 per point; joint limits as variable bounds; constant
parts (cone rows, layout) cached while the set of active contacts is
unchanged; the rows of A, the torque map T and G filled into one copy of a
per-layout buffer whose constant parts (zeros, cone rows, bound templates) are
built once (:class:`_Layout`), so a step makes few, large numpy calls (about
2 µs each here, whatever their size); one solver per level updated in place;
and the solver's active-set
screening (:mod:`lqpscen.solve.piqp_solver`), which answers most steps with one
KKT solve. Every one of these is exact: the tests check the original eqs. 1–8.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import lapack

from lqpscen.constraints.closure import ClosureSpec, LoopClosure
from lqpscen.constraints.contacts import ContactSpec, InactiveContact, PointContact
from lqpscen.constraints.dynamics import EquationOfMotion, TorqueMap
from lqpscen.constraints.joint_limits import (
    JointPositionLimits,
    JointVelocityLimits,
    combine,
)
from lqpscen.constraints.torque_limits import TorqueBounds
from lqpscen.errors import CompileError, unknown_name
from lqpscen.solve import QP, Solver, SolverSettings

FloatArray = NDArray[np.float64]
Weight = float | FloatArray
MODES: tuple[str, ...] = ("weighted", "hierarchical")


class TermLike(Protocol):
    """A task at one instant (``lqpscen.tasks.TaskTerm``): cost ``‖J v̇ + drift − vdot_des‖²``."""

    @property
    def J(self) -> FloatArray: ...
    @property
    def drift(self) -> FloatArray: ...
    @property
    def vdot_des(self) -> FloatArray: ...


Level = Sequence[tuple[TermLike, Weight]]


class RobotLike(Protocol):
    """What the controller reads from ``lqpscen.model.Robot`` after ``update(state)``."""

    nv: int
    na: int
    n_base: int
    M: FloatArray
    h: FloatArray
    S: FloatArray

    @property
    def limits(self) -> Any: ...
    def joint_positions(self, state: Any) -> FloatArray: ...
    def joint_velocities(self, state: Any) -> FloatArray: ...
    def frame_pose(self, name: str) -> Any: ...
    def frame_jacobian(self, name: str) -> FloatArray: ...
    def frame_drift(self, name: str) -> FloatArray: ...
    def frame_velocity(self, name: str) -> FloatArray: ...
    def point_jacobian(self, frame: str, offset: FloatArray | None = None) -> FloatArray: ...
    def point_drift(self, frame: str, offset: FloatArray | None = None) -> FloatArray: ...


@dataclass(frozen=True)
class ControllerSettings:
    """``mode`` weighted | hierarchical; ``dt`` control period (s); ``horizon``
    h of eq. 3 (s); ``joint_limits`` / ``velocity_limits`` / ``torque_limits``
    switch eqs. 3 / 4 / 2; ``torque_regularisation`` ατ (1/(N·m)² in units of
    the task costs) and ``force_regularisation`` αf (1/N²);
    ``acceleration_regularisation`` αv (s⁴/rad²) adds αv‖v̇‖²: ατ‖τ‖² alone
    barely sees the accelerations of light distal joints (‖S M v̇‖ with inertias
    of 10⁻³ kg·m²), which leaves the Hessian with eigenvalues near 10⁻¹⁰ in
    levels without a posture task and costs PIQP many iterations; a tiny αv
    bounds them away from zero without changing what the tasks achieve.
    ``braking_time`` (s): the joints' braking deceleration for the viability
    bound that keeps eq. 3 from overshooting is ``v_max / braking_time``
    (default: the horizon h; see :class:`JointPositionLimits`).
    ``solver`` the PIQP settings, shared by every level."""

    mode: Literal["weighted", "hierarchical"] = "weighted"
    dt: float = 1e-3
    horizon: float = 0.15
    joint_limits: bool = True
    velocity_limits: bool = True
    torque_limits: bool = True
    torque_regularisation: float = 1e-4
    force_regularisation: float = 1e-5
    acceleration_regularisation: float = 1e-6
    braking_time: float | None = None
    solver: SolverSettings = field(default_factory=SolverSettings)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise CompileError(
                f"{unknown_name('controller mode', str(self.mode), MODES)}; "
                f"valid modes: {', '.join(MODES)}"
            )
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise CompileError(f"control period dt must be positive, got {self.dt!r} s")
        for key in (
            "torque_regularisation",
            "force_regularisation",
            "acceleration_regularisation",
        ):
            value = getattr(self, key)
            if not (np.isfinite(value) and value >= 0):
                raise CompileError(f"{key} must be a finite number ≥ 0, got {value!r}")


class LevelReport(NamedTuple):
    """How one QP level went: ``status``, PIQP ``iterations``, ``solve_ms``
    (update + solve, wall), ``cost`` (the level's full objective, constant
    included), ``task_cost`` (its weighted task residuals only), QP sizes."""

    name: str
    status: str
    iterations: int
    solve_ms: float
    cost: float
    task_cost: float
    n: int
    n_eq: int
    n_in: int


@dataclass
class Solution:
    """The controller's answer at one state.

    ``vdot`` (nv,) rad/s² (base: m/s², rad/s²); ``tau`` (na,) N·m;
    ``contact_forces`` name → (k, 3) N, world axes, zeros for inactive contacts;
    ``contact_points`` name → (k, 3) world positions (m) of active contacts;
    ``closure_forces`` name → (3,) or (6,) (N, N·m), zeros for inactive ones;
    ``generalised_forces`` (nv,) ``Σ Jᵀ f`` of all of them; ``levels``
    per-level reports; ``qps`` the problems solved, in level order; ``x`` the
    last level's solution; ``assemble_ms`` assembly time (all levels, wall).
    """

    vdot: FloatArray
    tau: FloatArray
    contact_forces: dict[str, FloatArray]
    contact_points: dict[str, FloatArray]
    closure_forces: dict[str, FloatArray]
    generalised_forces: FloatArray
    levels: list[LevelReport]
    qps: list[QP]
    x: FloatArray
    assemble_ms: float

    @property
    def solve_ms(self) -> float:
        return float(sum(r.solve_ms for r in self.levels))

    @property
    def iterations(self) -> int:
        return int(sum(r.iterations for r in self.levels))


class _Layout(NamedTuple):
    """The variable layout for one set of active contacts and closures, and the
    constant parts of every step's matrices for it.

    The rows of one step's constraint matrix are stacked in one buffer ``K``
    (``m_eq + na + m_cone`` × n): the base rows of eq. 1, the contact/closure
    acceleration rows, the torque map T, the cone rows. A = ``K[:m_eq]``,
    T = ``K[m_eq : m_eq + na]`` and (all torques bounded) G = ``K[m_eq:]`` are
    views, so the step fills one copy of ``K_template`` (zeros and the constant
    cone rows) in place instead of stacking blocks."""

    key: tuple[object, ...]
    n: int
    blocks: dict[str, slice]
    contacts: tuple[tuple[str, PointContact], ...]
    closures: tuple[tuple[str, LoopClosure], ...]
    sizes: NDArray[np.intp]
    cone_G: FloatArray
    cone_lo: FloatArray
    cone_hi: FloatArray
    m_eq: int  # base rows + acceleration rows
    acc_rows: tuple[slice, ...]  # rows of K of each contact, then each closure
    force_cols: tuple[slice, ...]  # columns of Φ (and of x − nv) of each, same order
    K_template: FloatArray
    h_l_template: FloatArray  # torque rows (−τ_max, + t₀ subtracted per step) then cones
    h_u_template: FloatArray
    x_template: FloatArray  # (2, n): −inf / +inf, the bounds of free variables


class _Physics(NamedTuple):
    """Everything that is the same in every level of one control step."""

    n: int
    blocks: dict[str, slice]
    A: FloatArray
    b: FloatArray
    G: FloatArray
    h_l: FloatArray
    h_u: FloatArray
    x_l: FloatArray
    x_u: FloatArray
    P_reg: FloatArray
    c_reg: FloatArray
    k_reg: float  # constant of the regularisation: ατ ‖t₀‖²
    torque: TorqueMap
    Phi: FloatArray
    points: dict[str, FloatArray]


class Controller:
    """Builds and solves the LQP of every control step for one robot.

    Build once with the robot, its contacts and closures and the settings;
    then, at every step, ``robot.update(state)``, evaluate the tasks, and call
    :meth:`solve` with ``levels`` — a list of levels, each a list of
    ``(TaskTerm, weight)``. Contacts and closures are mutable at run time
    (``controller.contacts[name].active`` / ``.weight``, same for
    ``closures``); one PIQP solver per level persists and is updated in place
    while the QP dimensions stay the same.
    """

    def __init__(
        self,
        robot: RobotLike,
        contacts: Sequence[ContactSpec] = (),
        closures: Sequence[ClosureSpec] = (),
        settings: ControllerSettings | None = None,
    ) -> None:
        self.robot = robot
        self.settings = settings if settings is not None else ControllerSettings()
        s = self.settings
        self.contacts: dict[str, ContactSpec] = {}
        self._contact_models: dict[str, PointContact] = {}
        for spec in contacts:
            if spec.name in self.contacts:
                raise CompileError(f"contact '{spec.name}' is defined twice")
            self.contacts[spec.name] = spec
            self._contact_models[spec.name] = PointContact(spec)
        self.closures: dict[str, ClosureSpec] = {}
        self._closure_models: dict[str, LoopClosure] = {}
        for cspec in closures:
            if cspec.name in self.closures or cspec.name in self.contacts:
                raise CompileError(f"closure '{cspec.name}' reuses the name of another constraint")
            self.closures[cspec.name] = cspec
            self._closure_models[cspec.name] = LoopClosure(cspec)

        lim = robot.limits
        # Actuated rows of v from the selection S (τ order), the others unactuated:
        # a free-flyer's 6, and later those of held objects joined to the model.
        S = np.asarray(robot.S)
        act = np.argmax(S, axis=1)
        if (
            S.shape != (robot.na, robot.nv)
            or not np.array_equal(S[np.arange(len(act)), act], np.ones(len(act)))
            or np.count_nonzero(S) != len(act)
            or len(set(act.tolist())) != len(act)
        ):
            raise CompileError("the robot's actuation matrix S must select distinct velocity rows")
        unact = np.setdiff1d(np.arange(robot.nv), act)
        nb = robot.nv - robot.na
        # slices when the layout is the usual one (base first), index arrays otherwise
        contiguous = np.array_equal(act, np.arange(nb, robot.nv))
        self._actuated: slice | NDArray[np.intp] = slice(nb, robot.nv) if contiguous else act
        self._unactuated: slice | NDArray[np.intp] = slice(0, nb) if contiguous else unact
        self._n_unactuated = nb
        self.eom = EquationOfMotion(robot.nv, actuated=act)
        self.torque_bounds = TorqueBounds(lim.tau_max) if s.torque_limits else None
        braking_time = s.horizon if s.braking_time is None else s.braking_time
        if not (np.isfinite(braking_time) and braking_time > 0):
            raise CompileError(f"braking_time must be positive, got {braking_time!r} s")
        self.position_limits = (
            JointPositionLimits(
                lim.q_min, lim.q_max, s.horizon, s.dt, braking=lim.v_max / braking_time
            )
            if s.joint_limits
            else None
        )
        self.velocity_limits = JointVelocityLimits(lim.v_max, s.dt) if s.velocity_limits else None
        self._solvers: dict[str, Solver] = {}
        self._layout_cache: _Layout | None = None
        self._force_diag_cache: tuple[_Layout, tuple[float, ...], FloatArray] | None = None

    # ------------------------------------------------------------------ public API
    def set_contact(
        self, name: str, *, active: bool | None = None, weight: float | None = None
    ) -> None:
        """Activate/deactivate a contact or change its force weight."""
        if name not in self.contacts:
            raise CompileError(unknown_name("contact", name, self.contacts))
        if active is not None:
            self.contacts[name].active = bool(active)
        if weight is not None:
            if not (np.isfinite(weight) and weight >= 0):
                raise CompileError(f"contact '{name}': weight must be ≥ 0, got {weight!r}")
            self.contacts[name].weight = float(weight)

    def set_closure(
        self, name: str, *, active: bool | None = None, weight: float | None = None
    ) -> None:
        """Activate/deactivate a loop closure or change its force weight."""
        if name not in self.closures:
            raise CompileError(unknown_name("closure", name, self.closures))
        if active is not None:
            self.closures[name].active = bool(active)
        if weight is not None:
            if not (np.isfinite(weight) and weight >= 0):
                raise CompileError(f"closure '{name}': weight must be ≥ 0, got {weight!r}")
            self.closures[name].weight = float(weight)

    def build(
        self,
        state: Any,
        levels: Sequence[Level],
        *,
        names: Sequence[Sequence[str]] | None = None,
        meta: Mapping[str, Any] | None = None,
    ) -> list[QP]:
        """The QPs of this step, in level order (for ``lqpscen compile --save``).

        In hierarchical mode level k+1's QP depends on level k's solution, so the
        levels are solved in turn; a level that fails raises ``SolverError``
        with its QP attached."""
        return self.solve(state, levels, names=names, meta=meta).qps

    def solve(
        self,
        state: Any,
        levels: Sequence[Level],
        *,
        names: Sequence[Sequence[str]] | None = None,
        meta: Mapping[str, Any] | None = None,
    ) -> Solution:
        """Solve this step's QP(s) at ``state`` (the robot must be updated at it).

        ``names`` (optional, same nesting as ``levels``) are the tasks' names,
        stored with their weights in each QP's ``meta["tasks"]``; ``meta`` is
        copied into every QP's ``meta`` (e.g. ``{"time": t}``)."""
        t_start = time.perf_counter()
        phys = self._physics(state)
        nv = self.robot.nv
        solve_s = 0.0
        reports: list[LevelReport] = []
        qps: list[QP] = []
        base_meta = dict(meta or {})

        if self.settings.mode == "weighted":
            flat = [term for level in levels for term in level]
            Jt, dt, w = _stack_tasks(flat, nv)
            if names is not None:
                base_meta["tasks"] = _task_meta([n for level in names for n in level], flat)
            qp = self._level_qp(phys, Jt, dt, w, phys.A, phys.b, "weighted", base_meta, last=True)
            res = self._solver("weighted").solve(qp)
            solve_s += res.solve_time
            x = res.x
            reports.append(self._report(qp, res, Jt, dt, w, phys))
            qps.append(qp)
        else:
            if not levels:
                raise CompileError("hierarchical mode needs at least one level of tasks")
            A, b = phys.A, phys.b
            x = np.zeros(phys.n)
            for k, level in enumerate(levels):
                Jt, dt, w = _stack_tasks(level, nv)
                name = f"level {k}"
                level_meta = {**base_meta, "index": k}
                if names is not None:
                    level_meta["tasks"] = _task_meta(names[k], level)
                qp = self._level_qp(
                    phys, Jt, dt, w, A, b, name, level_meta, last=k + 1 == len(levels)
                )
                res = self._solver(name).solve(qp)
                solve_s += res.solve_time
                x = res.x
                reports.append(self._report(qp, res, Jt, dt, w, phys))
                qps.append(qp)
                if k + 1 < len(levels) and Jt.shape[0] > 0:
                    # δ = δ*: this level's task rows, reduced to the new directions
                    E = np.zeros((Jt.shape[0], phys.n))
                    E[:, :nv] = Jt
                    new = _independent_rows(E, A)
                    if new.shape[0]:
                        A = np.vstack((A, new))
                        b = np.concatenate((b, new @ x))

        solution = self._solution(x, phys, reports, qps)
        solution.assemble_ms = (time.perf_counter() - t_start - solve_s) * 1e3
        return solution

    # ------------------------------------------------------------------ assembly
    def _solver(self, name: str) -> Solver:
        solver = self._solvers.get(name)
        if solver is None:
            solver = Solver(self.settings.solver, name)
            self._solvers[name] = solver
        return solver

    def eom_residual(self, solution: Solution) -> float:
        """Largest |M v̇ + h − Sᵀτ − Σ Jᵀ f| (N, N·m) of ``solution`` at the robot's
        current state: eq. 1 over every row, a check for logs and the compiler."""
        r = self.robot
        res = self.eom.residual(
            r.M, r.h, r.S, solution.vdot, solution.tau, solution.generalised_forces
        )
        return float(np.max(np.abs(res)))

    @property
    def solvers(self) -> dict[str, Solver]:
        """The persistent solver of each level (read-only use: setup counts)."""
        return dict(self._solvers)

    def _layout(self) -> _Layout:
        """Variable layout and the constant parts of the constraints for the current
        set of active contacts/closures (rebuilt only when that set or a cone changes)."""
        nv = self.robot.nv
        key: list[object] = []
        for name, spec in self.contacts.items():
            if spec.active:
                key.append((name, float(spec.friction), int(spec.facets), spec.normal.tobytes()))
        for name, cspec in self.closures.items():
            if cspec.active:
                key.append((name, int(cspec.dofs)))
        tkey = tuple(key)
        if self._layout_cache is not None and self._layout_cache.key == tkey:
            return self._layout_cache
        blocks: dict[str, slice] = {"vdot": slice(0, nv)}
        contacts: list[tuple[str, PointContact]] = []
        closures: list[tuple[str, LoopClosure]] = []
        sizes: list[int] = []
        cones: list[FloatArray] = []
        acc_rows: list[slice] = []
        force_cols: list[slice] = []
        nb = self._n_unactuated
        offset, row = nv, nb
        for name, spec in self.contacts.items():
            if spec.active:
                model = self._contact_models[name]
                contacts.append((name, model))
                blocks[f"f/{name}"] = slice(offset, offset + model.n_forces)
                force_cols.append(slice(offset - nv, offset - nv + model.n_forces))
                m_rows = 6 if model.frame_rows else model.n_forces
                acc_rows.append(slice(row, row + m_rows))
                row += m_rows
                sizes.append(model.n_forces)
                cones.append(model.cone())
                offset += model.n_forces
        for name, cspec in self.closures.items():
            if cspec.active:
                cmodel = self._closure_models[name]
                closures.append((name, cmodel))
                blocks[f"closure/{name}"] = slice(offset, offset + cmodel.n_forces)
                force_cols.append(slice(offset - nv, offset - nv + cmodel.n_forces))
                acc_rows.append(slice(row, row + cmodel.n_forces))
                row += cmodel.n_forces
                sizes.append(cmodel.n_forces)
                offset += cmodel.n_forces
        n, m_eq = offset, row
        m_cone = sum(c.shape[0] for c in cones)
        cone_G = np.zeros((m_cone, n), order="F")
        r, col = 0, nv
        for cone in cones:
            cone_G[r : r + cone.shape[0], col : col + cone.shape[1]] = cone
            r += cone.shape[0]
            col += cone.shape[1]
        na = nv - nb
        K = np.zeros((m_eq + na + m_cone, n))
        K[m_eq + na :] = cone_G
        cone_lo, cone_hi = np.full(m_cone, -np.inf), np.zeros(m_cone)
        if self.torque_bounds is not None:
            tmax = self.torque_bounds.tau_max[self.torque_bounds.finite_rows]
            h_l_t = np.concatenate((-tmax, cone_lo))
            h_u_t = np.concatenate((tmax, cone_hi))
        else:
            h_l_t, h_u_t = cone_lo, cone_hi
        x_t = np.empty((2, n))
        x_t[0], x_t[1] = -np.inf, np.inf
        layout = _Layout(
            tkey, n, blocks, tuple(contacts), tuple(closures),
            np.array(sizes, dtype=np.intp), cone_G, cone_lo, cone_hi,
            m_eq, tuple(acc_rows), tuple(force_cols), K, h_l_t, h_u_t, x_t,
        )  # fmt: skip
        self._layout_cache = layout
        return layout

    def _force_diagonal(self, lay: _Layout) -> FloatArray:
        """``2 αf w_c`` per force variable, cached while the weights are unchanged
        (they move only during transitions such as a lift-off)."""
        weights = tuple(
            [m.spec.weight for _, m in lay.contacts] + [m.spec.weight for _, m in lay.closures]
        )
        cached = self._force_diag_cache
        if cached is not None and cached[0] is lay and cached[1] == weights:
            return cached[2]
        diag = (2.0 * self.settings.force_regularisation) * np.repeat(
            np.asarray(weights, dtype=float), lay.sizes
        )
        self._force_diag_cache = (lay, weights, diag)
        return diag

    def _physics(self, state: Any) -> _Physics:
        """Everything of eq. 1–8 and the regularisation at the current state, filled
        into one copy of the layout's constant buffers (see :class:`_Layout`)."""
        robot, s = self.robot, self.settings
        nv = robot.nv
        act, unact = self._actuated, self._unactuated
        lay = self._layout()
        n, m_eq, nb = lay.n, lay.m_eq, self._n_unactuated
        na = nv - nb
        nf = n - nv
        K = lay.K_template.copy()
        b = np.empty(m_eq)
        Phi = np.empty((nv, nf))
        points: dict[str, FloatArray] = {}
        k = 0
        for name, model in lay.contacts:
            rows, cols = lay.acc_rows[k], lay.force_cols[k]
            points[name] = model.fill(robot, K[rows, :nv], b[rows], Phi[:, cols])
            k += 1
        for _, cmodel in lay.closures:
            rows, cols = lay.acc_rows[k], lay.force_cols[k]
            crow = cmodel.rows(robot)
            K[rows, :nv] = crow.J
            np.negative(crow.drift, out=b[rows])
            Phi[:, cols] = crow.J.T
            k += 1
        M, h = robot.M, robot.h
        # the base rows of eq. 1, [M_b, −Φ_b] x = −h_b, and τ = T x + t₀ with T = [S M, −S Φ]
        tr = slice(m_eq, m_eq + na)
        K[:nb, :nv] = M[unact]
        K[tr, :nv] = M[act]
        if nf:
            np.negative(Phi[unact], out=K[:nb, nv:])
            np.negative(Phi[act], out=K[tr, nv:])
        np.negative(h[unact], out=b[:nb])
        A = K[:m_eq]
        T = K[tr]
        t0 = h[act].copy()  # a copy: the robot overwrites h in place at every update
        torque = TorqueMap(T, t0)

        tb = self.torque_bounds
        h_l = lay.h_l_template.copy()
        h_u = lay.h_u_template.copy()
        if tb is None:
            G = K[m_eq + na :]
        elif tb.all_finite:
            G = K[m_eq:]
            h_l[:na] -= t0
            h_u[:na] -= t0
        else:
            r = tb.finite_rows
            G = np.vstack((T[r], lay.cone_G))
            t0r = t0[r]
            h_l[: r.size] -= t0r
            h_u[: r.size] -= t0r

        xb = lay.x_template.copy()
        x_l, x_u = xb[0], xb[1]
        if self.position_limits is not None or self.velocity_limits is not None:
            qj = robot.joint_positions(state)
            vj = robot.joint_velocities(state)
            if self.position_limits is not None:
                jb = self.position_limits.bounds(qj, vj, self.velocity_limits)
            else:
                jb = combine(None, self.velocity_limits.bounds(vj), na)  # type: ignore[union-attr]
            x_l[act] = jb.lo
            x_u[act] = jb.hi

        # ατ ‖T x + t₀‖² + αf Σ w_c ‖f_c‖² + αv ‖v̇‖², as ½xᵀPx + cᵀx + k
        a_tau = s.torque_regularisation
        TT = T.T
        P_reg = TT @ T
        P_reg *= 2.0 * a_tau
        flat = P_reg.reshape(-1)
        if s.acceleration_regularisation:
            flat[: nv * n : n + 1] += 2.0 * s.acceleration_regularisation
        if nf:
            flat[nv * n + nv :: n + 1] += self._force_diagonal(lay)
        c_reg = TT @ t0
        c_reg *= 2.0 * a_tau
        return _Physics(
            n, lay.blocks, A, b, G, h_l, h_u, x_l, x_u, P_reg, c_reg,
            float(a_tau * (t0 @ t0)), torque, Phi, points,
        )  # fmt: skip

    def _level_qp(
        self,
        phys: _Physics,
        Jt: FloatArray,
        dt: FloatArray,
        w: FloatArray,
        A: FloatArray,
        b: FloatArray,
        name: str,
        meta: dict[str, Any],
        last: bool = False,
    ) -> QP:
        nv = self.robot.nv
        # the last (or only) level may take the regularisation's arrays themselves
        P = phys.P_reg if last else phys.P_reg.copy()
        c = phys.c_reg if last else phys.c_reg.copy()
        if Jt.shape[0]:
            # 2 (Jᵀ W J) and 2 Jᵀ W d with the 2 folded into W: scaling by 2 is exact
            Jw = Jt * (2.0 * w)[:, None]
            P[:nv, :nv] += Jt.T @ Jw
            c[:nv] += Jw.T @ dt
        meta = {**meta, "level": name, "mode": self.settings.mode}
        meta["cost_constant"] = float(phys.k_reg + dt @ (w * dt))
        return QP(
            P, c, A, b, phys.G, phys.h_l, phys.h_u, phys.x_l, phys.x_u,
            blocks=dict(phys.blocks), meta=meta,
        )  # fmt: skip

    def _report(
        self,
        qp: QP,
        res: Any,
        Jt: FloatArray,
        dt: FloatArray,
        w: FloatArray,
        phys: _Physics,
    ) -> LevelReport:
        nv = self.robot.nv
        delta = Jt @ res.x[:nv] + dt
        return LevelReport(
            qp.name,
            res.status,
            res.iterations,
            res.solve_time * 1e3,
            float(res.objective + qp.meta["cost_constant"]),
            float(delta @ (w * delta)),
            qp.n,
            qp.n_eq,
            qp.n_in,  # the assembly never builds rows with two infinite bounds
        )

    def _solution(
        self, x: FloatArray, phys: _Physics, reports: list[LevelReport], qps: list[QP]
    ) -> Solution:
        nv = self.robot.nv
        T, t0 = phys.torque
        tau = T @ x + t0
        contact_forces: dict[str, FloatArray] = {}
        for name, spec in self.contacts.items():
            sl = phys.blocks.get(f"f/{name}")
            contact_forces[name] = (
                x[sl].reshape(-1, 3).copy() if sl is not None else InactiveContact(spec).forces()
            )
        closure_forces: dict[str, FloatArray] = {}
        for name, cspec in self.closures.items():
            sl = phys.blocks.get(f"closure/{name}")
            closure_forces[name] = x[sl].copy() if sl is not None else np.zeros(cspec.dofs)
        return Solution(
            vdot=x[:nv].copy(),
            tau=tau,
            contact_forces=contact_forces,
            contact_points=phys.points,
            closure_forces=closure_forces,
            generalised_forces=phys.Phi @ x[nv:],
            levels=reports,
            qps=qps,
            x=x,
            assemble_ms=0.0,
        )


def _task_meta(
    names: Sequence[str], terms: Sequence[tuple[TermLike, Weight]]
) -> list[dict[str, Any]]:
    """``[{name, rows, weight}]`` for a QP's ``meta`` (JSON-serialisable)."""
    if len(names) != len(terms):
        raise CompileError(f"{len(names)} task names given for {len(terms)} tasks")
    return [
        {
            "name": str(n),
            "rows": len(t.drift),
            "weight": float(w) if np.ndim(w) == 0 else np.asarray(w, dtype=float).tolist(),
        }
        for n, (t, w) in zip(names, terms, strict=True)
    ]


def _stack_tasks(
    terms: Sequence[tuple[TermLike, Weight]], nv: int
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """All tasks of a level as one ``(J, drift − vdot_des, w)`` with per-row weights."""
    if not terms:
        return np.zeros((0, nv)), np.zeros(0), np.zeros(0)
    if len(terms) == 1:  # a level of one task (common in a cascade): nothing to stack
        term = terms[0][0]
        J = np.asarray(term.J)
        d = term.drift - term.vdot_des
    else:
        J = np.concatenate([t.J for t, _ in terms])
        d = np.concatenate([t.drift for t, _ in terms])
        d -= np.concatenate([t.vdot_des for t, _ in terms])
    if J.ndim != 2 or J.shape[1] != nv:
        raise CompileError(f"task Jacobians have {J.shape[-1]} columns, the robot has nv = {nv}")
    weights = [wt for _, wt in terms]
    if all(isinstance(wt, float | int) for wt in weights):
        # scalar weights (the usual case): checked in Python, one repeat builds the rows
        if not all(0.0 <= wt < np.inf for wt in weights):  # also refuses NaN
            raise CompileError(f"task weights must be finite and ≥ 0, got {weights}")
        sizes = [len(t.drift) for t, _ in terms]
        return J, d, np.repeat(np.array(weights, dtype=float), sizes)
    w = np.concatenate(
        [np.broadcast_to(np.asarray(wt, dtype=float), (len(t.drift),)) for t, wt in terms]
    )
    if not w.min() >= 0.0 or not np.isfinite(w.max()):
        raise CompileError(f"task weights must be finite and ≥ 0, got {weights}")
    return J, d, w


def _row_basis(A: FloatArray, rtol: float = 1e-10) -> FloatArray:
    """Orthonormal basis (r×n) of the row space of ``A`` (SVD)."""
    if A.shape[0] == 0:
        return np.zeros((0, A.shape[1]))
    _, sv, Vt = np.linalg.svd(A, full_matrices=False)
    keep = sv > rtol * max(float(sv[0]), 1.0)
    return np.asarray(Vt[keep], dtype=np.float64)


def _independent_rows(E: FloatArray, B: FloatArray, rtol: float = 1e-9) -> FloatArray:
    """Rows R with ``{x : B x = B x*, R x = R x*} = {x : B x = B x*, E x = E x*}``
    and ``[B; R]`` of full row rank.

    ``E' = E − E Bᵀ (B Bᵀ)⁻¹ B`` is E with its components along B's rows removed.
    When E' has full row rank (the usual case: tasks of different levels act on
    different things) E itself is returned; otherwise an orthonormal basis of
    the row space of E' (eigendecomposition of E'E'ᵀ). Cholesky factorisations
    decide the ranks cheaply; a rank-deficient B falls back to SVDs."""
    m = E.shape[0]
    if m == 0:
        return E
    if B.shape[0]:
        L, info = lapack.dpotrf(B @ B.T, lower=1, clean=0)
        if info != 0:  # B itself rank-deficient: orthonormalise it first
            Q = _row_basis(B)
            Ep = E - (E @ Q.T) @ Q
        else:
            Z, info = lapack.dpotrs(L, B @ E.T, lower=1)
            Ep = E - Z.T @ B
    else:
        Ep = E
    H = Ep @ Ep.T
    scale = max(float(np.abs(E).max()), 1.0) ** 2
    Lh, info = lapack.dpotrf(H, lower=1, clean=0)
    if info == 0 and float(np.abs(Lh.diagonal()).min()) ** 2 > rtol * scale * E.shape[1]:
        return E
    lam, U = np.linalg.eigh(H)
    keep = lam > rtol * scale * E.shape[1]
    return np.asarray((U[:, keep].T @ Ep) / np.sqrt(lam[keep])[:, None], dtype=np.float64)
