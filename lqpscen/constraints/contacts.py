"""Persistent point contacts with linearised friction cones (eqs. 5–6), and
inactive contacts.

A contact is a set of k points ``pᵢ`` (m) fixed in a robot frame, each able to
take a force ``fᵢ ∈ R³`` (N, world axes) from the environment.

Persistent contact (eq. 5), ``J_ci v̇ + J̇_ci v = 0`` for every point. For k ≥ 3
non-collinear points on one rigid body the 3k point rows have rank 6 only, and
they are even inconsistent when the body rotates (centripetal terms
``ω × (ω × rᵢ)`` are not a rigid-body acceleration field), which makes the QP
needlessly hard or infeasible. So such a contact contributes the 6 rows of the
frame instead::

    J_frame v̇ + J̇_frame v = 0    (6 rows: the frame origin's classical
                                   acceleration and the angular acceleration)

which, at the zero body velocity a persistent contact has, is exactly eq. 5 for
every point (``a_i = a_o + α × rᵢ + ω × (ω × rᵢ)`` with ω = 0). Contacts with one
point, two points, or collinear points keep the 3k point rows (rank 3k or 5).

Contact damping ``K`` (1/s, :attr:`ContactSpec.damping`) adds ``K J v`` to the rows::

    J v̇ + J̇ v = −K J v

so that a contact point that moves — a foot that lifted off its edge under a push and
comes down moving, or one that slipped — is brought to rest at the rate K instead of
being held at its velocity (a Baumgarte stabilisation of eq. 5). At rest (``J v = 0``,
a persistent contact as the paper has it) the rows are eq. 5 exactly.

Forces stay per point, so the friction cone is exactly eq. 6: with the
environment's normal ``n`` (world) and tangents ``t₁, t₂``, the cone
``‖f_t‖ ≤ μ f_n`` is replaced by the inscribed pyramid of ``N`` facets::

    (cos θⱼ t₁ + sin θⱼ t₂)ᵀ fᵢ − μ cos(π/N) nᵀ fᵢ ≤ 0,   θⱼ = 2πj/N

(``C fᵢ ≤ 0``; the factor cos(π/N) puts the pyramid's edges inside the true
cone, so a force the QP accepts is never outside the Coulomb cone). For N ≥ 3
these rows imply ``nᵀ fᵢ ≥ 0``: the environment can only push.

The forces enter eq. 1 through ``Σᵢ J_ciᵀ fᵢ = J_frameᵀ W f`` with the wrench
map ``W = [I … I; [r₁]× … [r_k]×]`` (6×3k, ``rᵢ = R pᵢ``), which is the exact
identity ``J_ci = J_lin − [rᵢ]× J_ang``.

An inactive contact has no force variables at all: its force is eliminated as
``f = 0`` (lifting off / no contact, the paper's cases 2 and 3), and its points
are free to move.

:class:`ContactTerm` is one contact as a constraint term
(:mod:`lqpscen.constraints.base`): while active, its acceleration rows as
equalities, its pyramids as inequality rows (constant: written once per
layout), its 3k point forces with their columns ``J_frameᵀ W`` of the force
map; inactive, nothing.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from lqpscen.constraints.base import (
    NOTHING,
    ConstraintTerm,
    Declaration,
    Reading,
    Step,
    TermRows,
    Workspace,
)
from lqpscen.errors import CompileError

FloatArray = NDArray[np.float64]

_EPS = np.zeros((3, 3, 3))
_EPS[0, 1, 2] = _EPS[1, 2, 0] = _EPS[2, 0, 1] = 1.0
_EPS[0, 2, 1] = _EPS[2, 1, 0] = _EPS[1, 0, 2] = -1.0


def skew_stack(r: FloatArray) -> FloatArray:
    """(k, 3, 3) cross-product matrices ``[rᵢ]×`` of the rows of ``r`` (k, 3)."""
    return -np.einsum("abc,kc->kab", _EPS, r)


class FrameKinematics(Protocol):
    """What contacts and closures read from the robot model (``lqpscen.model.Robot``)."""

    def frame_pose(self, name: str) -> object: ...
    def frame_jacobian(self, name: str) -> FloatArray: ...
    def frame_drift(self, name: str) -> FloatArray: ...
    def frame_velocity(self, name: str) -> FloatArray: ...


@dataclass(frozen=True, eq=False)
class ContactSpec:
    """A contact of the robot with the environment (immutable: its run-time
    state is a :class:`ContactState` given at every step).

    ``name`` the contact's name; ``frame`` the robot frame the ``points`` (k×3, m)
    are fixed in; ``friction`` Coulomb coefficient μ; ``facets`` N of the
    linearised cone (≥ 3); ``active`` whether it carries force initially (the
    state of a step that gives it none); ``normal`` the environment's surface
    normal, world axes (normalised here); ``model`` "points" (a force per point,
    eqs. 5–6) or "wrench" (one wrench in the surface's cone,
    :mod:`lqpscen.constraints.wrench_contact`). The arrays are read-only copies.
    """

    name: str
    frame: str
    points: FloatArray
    friction: float = 0.8
    facets: int = 4
    active: bool = True
    normal: FloatArray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    model: str = "points"
    damping: float = 0.0

    def __post_init__(self) -> None:
        if self.model not in ("points", "wrench"):
            raise CompileError(
                f"contact '{self.name}': model must be 'points' or 'wrench', got {self.model!r}"
            )
        points = np.atleast_2d(np.array(self.points, dtype=float))
        normal = np.array(self.normal, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
            raise CompileError(
                f"contact '{self.name}': points must be a non-empty k×3 array, got shape "
                f"{points.shape}"
            )
        if not (np.isfinite(self.friction) and self.friction > 0):
            raise CompileError(
                f"contact '{self.name}': friction must be positive, got {self.friction!r}"
            )
        if int(self.facets) != self.facets or self.facets < 3:
            raise CompileError(
                f"contact '{self.name}': facets must be an integer ≥ 3, got {self.facets!r}"
            )
        if not (np.isfinite(self.damping) and self.damping >= 0):
            raise CompileError(
                f"contact '{self.name}': damping must be finite and ≥ 0, got {self.damping!r}"
            )
        norm = float(np.linalg.norm(normal))
        if normal.shape != (3,) or not norm > 1e-9:
            raise CompileError(f"contact '{self.name}': normal must be a non-zero 3-vector")
        normal = normal / norm
        points.setflags(write=False)
        normal.setflags(write=False)
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "normal", normal)

    @property
    def n_points(self) -> int:
        return int(self.points.shape[0])


class ContactState(NamedTuple):
    """A contact at one control step (``Controller.solve(contacts=…)``):
    ``active`` whether it carries force (eqs. 5–6) or not (f = 0, its points
    free); ``weight`` ≥ 0 multiplies the force regularisation αf of its forces
    (raised before a lift-off so that the load moves to the other contacts
    smoothly)."""

    active: bool
    weight: float = 1.0


def friction_pyramid(friction: float, facets: int, normal: FloatArray) -> FloatArray:
    """``C`` (facets×3) of eq. 6: ``C f ≤ 0`` ⇔ f inside the inscribed pyramid."""
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    seed = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = np.cross(n, seed)
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    theta = 2.0 * np.pi * np.arange(facets) / facets
    tangents = np.cos(theta)[:, None] * t1 + np.sin(theta)[:, None] * t2
    return tangents - friction * np.cos(np.pi / facets) * n


class ContactRows(NamedTuple):
    """One active contact at the current state.

    ``J`` (m×nv), ``drift`` (m,): the acceleration rows ``J v̇ + drift = 0``
    (m = 6, or 3k for point rows); ``force_map`` (nv×3k): ``Σ J_ciᵀ fᵢ = force_map f``;
    ``cone`` (k·N×3k): ``cone f ≤ 0``; ``points`` (k×3) world positions (m).
    """

    J: FloatArray
    drift: FloatArray
    force_map: FloatArray
    cone: FloatArray
    points: FloatArray


class PointContact:
    """Eqs. 5–6 for one :class:`ContactSpec` (see the module docstring)."""

    def __init__(self, spec: ContactSpec) -> None:
        self.spec = spec
        k = spec.n_points
        centred = spec.points - spec.points.mean(axis=0)
        sv = np.linalg.svd(centred, compute_uv=False) if k > 1 else np.zeros(1)
        scale = max(float(np.max(np.abs(centred), initial=0.0)), 1e-12)
        #: 6 frame rows for a planar/volumetric point set, else one 3-row block per point
        self.frame_rows = k >= 3 and int(np.sum(sv > 1e-9 * scale)) >= 2
        self._cone: FloatArray | None = None
        # W = W0 + L·vec(r): the wrench map is affine in the world offsets r (k×3);
        # precomputing W0 and L turns its per-step construction into one product.
        #: the constant part of the wrench map (6×3k)
        self.W0 = np.zeros((6, 3 * k))
        self.W0[:3] = np.tile(np.eye(3), k)
        L = np.zeros((6, 3 * k, k, 3))
        for i in range(k):
            # rows 3..5, columns 3i..3i+2 hold [rᵢ]×: entry (a, b) = −ε_abc rᵢ_c
            L[3:, 3 * i : 3 * i + 3, i, :] = -_EPS
        #: its linear part: vec(W − W0) = L · vec(r), (6·3k × 3k)
        self.L = L.reshape(6 * 3 * k, 3 * k)

    @property
    def n_forces(self) -> int:
        return 3 * self.spec.n_points

    def cone(self) -> FloatArray:
        """Block-diagonal ``kron(I_k, C)`` (k·N × 3k) of eq. 6 (built once: the spec is immutable)."""
        if self._cone is None:
            s = self.spec
            C = friction_pyramid(s.friction, s.facets, s.normal)
            self._cone = np.asarray(np.kron(np.eye(s.n_points), C), dtype=np.float64)
        return self._cone

    def wrench_map(self, r: FloatArray) -> FloatArray:
        """``W = [I … I; [r₁]× … [r_k]×]`` (6×3k) for world offsets ``r`` (k×3)."""
        return self.W0 + (self.L @ r.ravel()).reshape(6, -1)

    def rows(self, robot: FrameKinematics) -> ContactRows:
        """Acceleration rows, force map, cone and world points at the robot's current state."""
        s = self.spec
        pose = robot.frame_pose(s.frame)
        J6 = robot.frame_jacobian(s.frame)
        a6 = robot.frame_drift(s.frame)
        R = pose.rotation  # type: ignore[attr-defined]
        r = s.points @ R.T  # (k, 3) world-aligned offsets from the frame origin
        force_map = J6.T @ self.wrench_map(r)
        if self.frame_rows:
            J, drift = J6, a6
            if s.damping:
                drift = a6 + s.damping * robot.frame_velocity(s.frame)
        else:
            # J_ci = J_lin − [rᵢ]× J_ang ; a_i = a_o + α × rᵢ + ω × (ω × rᵢ)
            sk = skew_stack(r)
            k = s.n_points
            J = (J6[None, :3] - sk @ J6[None, 3:]).reshape(3 * k, -1)
            v6 = robot.frame_velocity(s.frame)
            w = v6[3:]
            drift = (a6[:3] + np.cross(a6[3:], r) + np.cross(w, np.cross(w, r))).reshape(-1)
            if s.damping:  # the points' velocities v_o + ω × rᵢ
                drift = drift + s.damping * (v6[:3] + np.cross(w, r)).reshape(-1)
        return ContactRows(J, drift, force_map, self.cone(), r + pose.translation)  # type: ignore[attr-defined]


class ContactTerm(ConstraintTerm[ContactState]):
    """Eqs. 5–6 for one :class:`ContactSpec` as a constraint term (see the
    module docstring); its per-step input is a :class:`ContactState`."""

    group = "contact"

    def __init__(self, spec: ContactSpec) -> None:
        super().__init__(spec.name)
        self.spec = spec
        self.model = PointContact(spec)
        n_forces = self.model.n_forces
        self._declaration = Declaration(
            equalities=6 if self.model.frame_rows else n_forces,
            inequalities=spec.n_points * int(spec.facets),
            forces=n_forces,
            block=f"f/{spec.name}",
        )
        self._points = np.zeros((spec.n_points, 3))
        # the wrench map with its constant folded in, W = L_aug · (vec(r), 1), so that
        # fill() builds it with one product into a preallocated buffer
        k = spec.n_points
        self._L_aug = np.hstack((self.model.L, self.model.W0.reshape(-1, 1)))
        self._r_aug = np.ones(3 * k + 1)
        self._W = np.empty((6, 3 * k))
        # views of those buffers, made once: r (k×3, world-aligned offsets) and vec(W)
        self._r = self._r_aug[: 3 * k].reshape(k, 3)
        self._W_flat = self._W.reshape(-1)

    def is_active(self, state: ContactState | None) -> bool:
        """Whether the contact carries force with this input (None: ``spec.active``)."""
        return bool(self.spec.active if state is None else state.active)

    def declare(self, state: ContactState | None) -> Declaration:
        active = self.spec.active if state is None else state.active
        return self._declaration if active else NOTHING

    def constants(self, workspace: Workspace, rows: TermRows) -> None:
        # C f ≤ 0 per point (eq. 6): the cone depends on μ, N and n only
        rows.G[:, rows.columns] = self.model.cone()
        rows.upper[...] = 0.0

    def fill(self, step: Step, rows: TermRows, state: ContactState | None) -> None:
        """:meth:`PointContact.rows` written into the layout (the controller's hot
        path): the v̇ columns of ``rows.A`` ← J, ``rows.b`` ← −drift (the right-hand
        side of ``J v̇ = −drift``), ``rows.force_map`` ← ``J_frameᵀ W``; the world
        points are kept for :meth:`read`. The same values as :meth:`PointContact.rows`
        (bit for bit with frame rows; point rows to rounding, computed with a few
        products of the wrench map instead of cross products per point)."""
        robot, s = step.robot, self.spec
        J_out = rows.A[:, : step.workspace.nv]
        pose = robot.frame_pose(s.frame)
        J6 = robot.frame_jacobian(s.frame)
        k = s.n_points
        r = self._r
        np.matmul(s.points, pose.rotation.T, out=r)
        W = self._W
        np.matmul(self._L_aug, self._r_aug, out=self._W_flat)
        np.matmul(J6.T, W, out=rows.force_map)
        b = rows.b
        if self.model.frame_rows:
            J_out[...] = J6
            np.negative(robot.frame_drift(s.frame), out=b)
            if s.damping:
                b -= s.damping * robot.frame_velocity(s.frame)
        else:
            # the point rows through the wrench map, whose transpose stacks
            # [I, −[rᵢ]×] per point: J_ci = J_lin − [rᵢ]× J_ang = (Wᵀ J₆)ᵢ and
            # a_o + α × rᵢ = (Wᵀ a₆)ᵢ; with ω × (ω × rᵢ) = ω (ω·rᵢ) − rᵢ |ω|²,
            # −b = the points' accelerations a_o + α × rᵢ + ω × (ω × rᵢ)
            np.matmul(W.T, J6, out=J_out)
            v6 = robot.frame_velocity(s.frame)
            w = v6[3:]
            drift = W.T @ robot.frame_drift(s.frame)
            acc = drift.reshape(k, 3)
            acc += np.multiply.outer(r @ w, w)
            acc -= (w @ w) * r
            if s.damping:  # the points' velocities v_o + ω × rᵢ = (Wᵀ v₆)ᵢ
                drift += s.damping * (W.T @ v6)
            np.negative(drift, out=b)
        self._points = r + pose.translation

    def force_weight(self, state: ContactState | None) -> float:
        if state is None:
            return 1.0
        weight = float(state.weight)
        if not 0.0 <= weight < np.inf:  # also refuses NaN
            raise CompileError(f"contact '{self.name}': weight must be ≥ 0, got {state.weight!r}")
        return weight

    def read(self, forces: FloatArray | None, state: ContactState | None) -> Reading:
        """(k, 3) point forces (N, world axes) and the points' world positions (m)
        of this step; zero forces and no points when inactive."""
        if forces is None:
            return Reading(np.zeros((self.spec.n_points, 3)))
        return Reading(forces.reshape(-1, 3).copy(), self._points)
