"""The LQP controller: weighted (eq. 12, §4.1) and hierarchical (§4.2) QPs,
assembled from the robot's current state, the tasks and the constraint terms.

Variables of every QP: ``x = (v̇ ∈ R^nv, f)`` where ``f`` stacks the force
variables of the terms that have some: the point forces of the active contacts
(3 per point, N, world axes) and the forces of the active loop closures (3 or
6 each). τ is not a variable: it is eliminated through the actuated rows of
eq. 1, ``τ = T x + t₀`` (:mod:`lqpscen.constraints.dynamics`), and recovered
from the solution.

Constraints, in every level, are the terms of :mod:`lqpscen.constraints`, in
this order: eq. 1 (base rows; the torque map), the contacts (eqs. 5–6), the
closures (eq. 8), torque bounds (eq. 2), joint position and velocity limits
(eqs. 3–4, as bounds on v̇ⱼ), then any extra terms given. The layout is built
from their declarations (:mod:`lqpscen.qp.layout`), the cost of a level is
:mod:`lqpscen.qp.assembly`, the cascade :mod:`lqpscen.qp.cascade`.

The per-step input is immutable: :meth:`Controller.solve` takes each contact's
:class:`~lqpscen.constraints.contacts.ContactState` and each closure's
:class:`~lqpscen.constraints.closure.ClosureState`; the specs never change.

Speed (measured with ``tools/bench_step.py``): τ eliminated (62 instead of 94
variables for the iCub on two feet); 6 rows per planar contact instead of 3 per
point; joint limits as variable bounds; the layout and the constant parts of
its rows (cones, torque bounds) kept while the structure is unchanged; every
step's rows written into one per-layout buffer and copied out once, so a step
makes few, large numpy calls (about 2 µs each here, whatever their size); one
solver per level updated in place; the kinematic rows' full-rank decision kept
while a perturbation bound proves it (:class:`~lqpscen.qp.reduction.KinematicRows`);
and the solver's active-set screening (:mod:`lqpscen.solve.piqp_solver`), which
answers most steps with one KKT solve. Every one of these is exact: the tests check the original eqs. 1–8.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from lqpscen.constraints.base import NOTHING, ConstraintTerm, Declaration
from lqpscen.constraints.closure import ClosureSpec, ClosureState, ClosureTerm
from lqpscen.constraints.contacts import ContactSpec, ContactState, ContactTerm
from lqpscen.constraints.dynamics import (
    DynamicsTerm,
    EquationOfMotion,
    actuated_rows,
)
from lqpscen.constraints.joint_limits import (
    AccelerationError,
    JointLimitTerm,
    JointPositionLimits,
    JointVelocityLimits,
)
from lqpscen.constraints.torque_limits import TorqueBounds, TorqueLimitTerm
from lqpscen.constraints.wrench_contact import contact_term
from lqpscen.errors import CompileError, unknown_name
from lqpscen.qp.assembly import Level, regularisation, solve_weighted
from lqpscen.qp.cascade import solve_cascade
from lqpscen.qp.layout import Constraints, Layout
from lqpscen.qp.reduction import KinematicRows
from lqpscen.qp.settings import MODES, ControllerSettings
from lqpscen.qp.solution import LevelReport, Solution
from lqpscen.solve import QP, Solver

FloatArray = NDArray[np.float64]
_NONE: Mapping[str, Any] = MappingProxyType({})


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


class Controller:
    """Builds and solves the LQP of every control step for one robot.

    Build once with the robot, its contacts and closures (immutable specs), the
    settings and any extra constraint ``terms``; then, at every step,
    ``robot.update(state)``, evaluate the tasks, and call :meth:`solve` with
    ``levels`` — a list of levels, each a list of ``(TaskTerm, weight)`` — and
    this step's contact and closure states. One PIQP solver per level persists
    and is updated in place while the QP dimensions stay the same.
    """

    def __init__(
        self,
        robot: RobotLike,
        contacts: Sequence[ContactSpec] = (),
        closures: Sequence[ClosureSpec] = (),
        settings: ControllerSettings | None = None,
        *,
        terms: Sequence[ConstraintTerm[Any]] = (),
    ) -> None:
        self.robot = robot
        self.settings = settings if settings is not None else ControllerSettings()
        s = self.settings
        act = actuated_rows(robot.S, robot.na, robot.nv)
        self.eom = EquationOfMotion(robot.nv, actuated=act)
        dynamics = DynamicsTerm(self.eom)
        lim = robot.limits
        built: list[ConstraintTerm[Any]] = [dynamics]
        built += [contact_term(spec) for spec in contacts]
        built += [ClosureTerm(spec) for spec in closures]
        self.torque_bounds = TorqueBounds(lim.tau_max) if s.torque_limits else None
        if self.torque_bounds is not None:
            built.append(TorqueLimitTerm(self.torque_bounds))
        braking_time = s.horizon if s.braking_time is None else s.braking_time
        if not (np.isfinite(braking_time) and braking_time > 0):
            raise CompileError(f"braking_time must be positive, got {braking_time!r} s")
        self.position_limits = (
            JointPositionLimits(
                lim.q_min,
                lim.q_max,
                s.horizon,
                s.dt,
                braking=lim.v_max / braking_time,
                damping=s.joint_limit_damping,
            )
            if s.joint_limits
            else None
        )
        self.velocity_limits = JointVelocityLimits(lim.v_max, s.dt) if s.velocity_limits else None
        #: eq. 3 on the realised acceleration (None: on the planned one, as published)
        self.acceleration_error = (
            AccelerationError(s.dt, s.acceleration_error_filter)
            if s.acceleration_error_filter is not None
            else None
        )
        if self.position_limits is not None or self.velocity_limits is not None:
            built.append(
                JointLimitTerm(
                    self.position_limits, self.velocity_limits, observer=self.acceleration_error
                )
            )
        self._terms: tuple[ConstraintTerm[Any], ...] = (*built, *terms)

        seen: set[str] = set()
        for term in self._terms:
            if term.name in seen:
                raise CompileError(
                    f"constraint '{term.name}' is defined twice (contacts, closures and extra "
                    "terms share one namespace)"
                )
            seen.add(term.name)
        self.contacts: Mapping[str, ContactSpec] = MappingProxyType(
            {t.name: t.spec for t in self._terms if isinstance(t, ContactTerm)}
        )
        self.closures: Mapping[str, ClosureSpec] = MappingProxyType(
            {t.name: t.spec for t in self._terms if isinstance(t, ClosureTerm)}
        )
        #: per-step input slots: name → index of its term, for contacts and closures
        self._slots: dict[str, dict[str, int]] = {"contact": {}, "closure": {}}
        for i, term in enumerate(self._terms):
            if term.group:
                self._slots[term.group][term.name] = i
        self._no_inputs: tuple[object, ...] = (None,) * len(self._terms)
        # a declaration is a function of the input alone: terms without an input
        # are declared once, the others at every step
        self._declared = [NOTHING if t.group else t.declare(None) for t in self._terms]
        self._varying = tuple(i for i, t in enumerate(self._terms) if t.group)
        #: the terms read back into the solution every step, with their group, and
        #: the extra terms (which may have forces of their own)
        self._grouped = tuple((i, t.group) for i, t in enumerate(self._terms) if t.group)
        self._extra = tuple(range(len(built), len(self._terms)))
        self._solve_levels = solve_weighted if s.mode == "weighted" else solve_cascade
        self._actuated = dynamics.actuated
        self._unactuated = dynamics.unactuated
        self._solvers: dict[str, Solver] = {}
        self._layout: Layout | None = None
        #: the kinematic rows' reduction, its rank decision kept while provably valid
        self._kinematic = KinematicRows()

    # ------------------------------------------------------------------ public API
    @property
    def terms(self) -> tuple[ConstraintTerm[Any], ...]:
        """Every constraint term, in the order of their rows and force blocks."""
        return self._terms

    @property
    def solvers(self) -> dict[str, Solver]:
        """The persistent solver of each level (read-only use: setup counts)."""
        return dict(self._solvers)

    @property
    def layout(self) -> Layout | None:
        """The layout of the last step solved (None before the first)."""
        return self._layout

    def build(
        self,
        state: Any,
        levels: Sequence[Level],
        contacts: Mapping[str, ContactState] | None = None,
        closures: Mapping[str, ClosureState] | None = None,
        *,
        names: Sequence[Sequence[str]] | None = None,
        meta: Mapping[str, Any] | None = None,
    ) -> list[QP]:
        """The QPs of this step, in level order (for ``lqpscen compile --save``).

        In hierarchical mode level k+1's QP depends on level k's solution, so the
        levels are solved in turn; a level that fails raises ``SolverError``
        with its QP attached."""
        return self.solve(state, levels, contacts, closures, names=names, meta=meta).qps

    def solve(
        self,
        state: Any,
        levels: Sequence[Level],
        contacts: Mapping[str, ContactState] | None = None,
        closures: Mapping[str, ClosureState] | None = None,
        *,
        names: Sequence[Sequence[str]] | None = None,
        meta: Mapping[str, Any] | None = None,
    ) -> Solution:
        """Solve this step's QP(s) at ``state`` (the robot must be updated at it).

        ``contacts`` / ``closures``: this step's state of each contact / closure
        by name; a name left out takes its spec's initial state (``active``,
        force weight 1), an unknown name raises :class:`CompileError`.
        ``names`` (optional, same nesting as ``levels``) are the tasks' names,
        stored with their weights in each QP's ``meta["tasks"]``; ``meta`` is
        copied into every QP's ``meta`` (e.g. ``{"time": t}``)."""
        t_start = time.perf_counter()
        inputs = self._inputs(contacts, closures)
        terms = self._terms
        declared = self._declared.copy()
        for i in self._varying:
            declared[i] = terms[i].declare(inputs[i])
        key = tuple(declared)
        layout = self._layout
        if layout is None or layout.key != key:
            layout = self._new_layout(key)
        cons = layout.fill(terms, inputs, self.robot, state)
        reduced = self._kinematic(cons.A, cons.b, cons.nv)
        if reduced is not None:  # over-constraining contacts (seated on a chair)
            cons = cons._replace(A=reduced[0], b=reduced[1])
        s = self.settings
        weights = []
        for i in layout.force_terms:
            weights.append(terms[i].force_weight(inputs[i]))
        reg = regularisation(
            cons,
            s.torque_regularisation,
            s.acceleration_regularisation,
            layout.force_diagonal(tuple(weights), s.force_regularisation),
        )
        x, reports, qps, solve_s = self._solve_levels(
            cons, reg, levels, names, dict(meta or {}), self._solver
        )
        solution = self._solution(x, cons, layout, inputs, reports, qps)
        if self.acceleration_error is not None:
            self.acceleration_error.planned(solution.vdot[self._actuated])
        solution.assemble_ms = (time.perf_counter() - t_start - solve_s) * 1e3
        return solution

    def eom_residual(self, solution: Solution) -> float:
        """Largest |M v̇ + h − Sᵀτ − Σ Jᵀ f| (N, N·m) of ``solution`` at the robot's
        current state: eq. 1 over every row, a check for logs and the compiler."""
        r = self.robot
        res = self.eom.residual(
            r.M, r.h, r.S, solution.vdot, solution.tau, solution.generalised_forces
        )
        return float(np.max(np.abs(res)))

    # ------------------------------------------------------------------ internals
    def _inputs(
        self,
        contacts: Mapping[str, ContactState] | None,
        closures: Mapping[str, ClosureState] | None,
    ) -> Sequence[object]:
        """Each term's input of this step (None: its spec's initial state)."""
        if not contacts and not closures:
            return self._no_inputs
        inputs = list(self._no_inputs)
        for given, kind in ((contacts, "contact"), (closures, "closure")):
            if given:
                slots = self._slots[kind]
                for name, value in given.items():
                    i = slots.get(name)
                    if i is None:
                        valid = ", ".join(slots) or "none"
                        raise CompileError(
                            f"{unknown_name(kind, name, slots)}; valid {kind}s: {valid}"
                        )
                    inputs[i] = value
        return inputs

    def _new_layout(self, declarations: tuple[Declaration, ...]) -> Layout:
        """The layout for these declarations (built when they change)."""
        r = self.robot
        layout = Layout(self._terms, declarations, r.nv, self._actuated, self._unactuated, r.na)
        self._layout = layout
        self._kinematic.reset()
        return layout

    def _solver(self, name: str) -> Solver:
        solver = self._solvers.get(name)
        if solver is None:
            solver = Solver(self.settings.solver, name)
            self._solvers[name] = solver
        return solver

    def _solution(
        self,
        x: FloatArray,
        cons: Constraints,
        layout: Layout,
        inputs: Sequence[object],
        reports: list[LevelReport],
        qps: list[QP],
    ) -> Solution:
        """The solution from the last level's ``x``: every term reads its forces."""
        nv = cons.nv
        T, t0 = cons.torque
        contact_forces: dict[str, FloatArray] = {}
        contact_points: dict[str, FloatArray] = {}
        closure_forces: dict[str, FloatArray] = {}
        forces: dict[str, FloatArray] = {}
        terms, columns = self._terms, layout.columns
        for i, group in self._grouped:
            term, cols = terms[i], columns[i]
            reading = term.read(None if cols is None else x[cols], inputs[i])
            if group == "contact":
                contact_forces[term.name] = reading.forces
                if reading.points is not None:
                    contact_points[term.name] = reading.points
            else:
                closure_forces[term.name] = reading.forces
        for i in self._extra:
            cols = columns[i]
            if cols is not None:
                forces[terms[i].name] = terms[i].read(x[cols], inputs[i]).forces
        return Solution(
            vdot=x[:nv].copy(),
            tau=T @ x + t0,
            contact_forces=contact_forces,
            contact_points=contact_points,
            closure_forces=closure_forces,
            generalised_forces=cons.force_map @ x[nv:],
            levels=reports,
            qps=qps,
            x=x,
            assemble_ms=0.0,
            forces=forces,
        )


__all__ = ["MODES", "Controller", "ControllerSettings", "LevelReport", "RobotLike", "Solution"]
