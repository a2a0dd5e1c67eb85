"""A planar contact as one wrench in its cone (6 force variables instead of 3 per point).

Selected per contact (``[contacts.<name>] model = "wrench"``). The contact's points
(≥ 3, on a plane whose normal is the contact's ``normal``) span a rectangle of
half-sizes X, Y along their principal directions t₁, t₂ in that plane, about their
centre c. The variables are the wrench
``w = (f, τ)`` (N, N·m, world axes) the environment exerts at the contact frame's
origin o; it enters eq. 1 as ``J_frameᵀ w`` and the motion rows are the frame's six
(``J_frame v̇ + J̇_frame v = 0``, as for a planar point contact).

In the contact's axes S = [t₁ t₂ n] at c — ``f_l = Sᵀ f``, ``τ_l = Sᵀ (τ − (c − o) × f)``
— the wrench is in the cone of the corner pyramids (Caron, Pham and Nakamura,
"Stability of surface contacts for humanoid robots", 2015), with μ' = μ cos(π/4),
the 4-facet pyramid's inscribed coefficient (facets along ±t₁, ±t₂, whatever the
contact's ``facets``)::

    |f_x| ≤ μ' f_z,  |f_y| ≤ μ' f_z                       (friction, 4 rows)
    |τ_x| ≤ Y f_z,   |τ_y| ≤ X f_z                        (CoP in the rectangle, 4 rows)
    τ_min ≤ τ_z ≤ τ_max                                   (yaw, 8 rows)
    τ_min = −μ'(X+Y) f_z + |Y f_x − μ' τ_x| + |X f_y − μ' τ_y|
    τ_max =  μ'(X+Y) f_z − |Y f_x + μ' τ_x| − |X f_y + μ' τ_y|

16 inequality rows on 6 variables, exactly the Minkowski sum of the four corners'
4-facet pyramids when the points are the rectangle's corners and their pyramids'
facets are along its edges (as a point contact's are for a sole aligned with the
world axes) (so a standing solution
is the point contacts' one up to the force regularisation, which weighs ‖w‖² instead
of Σ‖fᵢ‖²). The solution's wrench is read back as point forces: the least-norm
``fᵢ`` with ``W f = w`` (W the points' wrench map, eq. 1), which carry the same
resultant wrench — what the trace's per-point columns show. The contact's force
block (``f/<name>``) is then the wrench, not point forces: ``cop`` and ``force``
tasks address point forces and refuse such a contact.
"""

from __future__ import annotations

import math

import numpy as np

from lqpscen.constraints.base import Declaration, Reading, Step, TermRows, Workspace
from lqpscen.constraints.contacts import ContactSpec, ContactState, ContactTerm, FloatArray
from lqpscen.errors import CompileError


def wrench_cone(friction: float, half_x: float, half_y: float) -> FloatArray:
    """U (16 × 6) with ``U [f_l; τ_l] ≤ 0`` the cone above, local axes."""
    mu = friction * np.cos(np.pi / 4)
    X, Y = half_x, half_y
    rows = [
        [1, 0, -mu, 0, 0, 0],
        [-1, 0, -mu, 0, 0, 0],
        [0, 1, -mu, 0, 0, 0],
        [0, -1, -mu, 0, 0, 0],
        [0, 0, -Y, 1, 0, 0],
        [0, 0, -Y, -1, 0, 0],
        [0, 0, -X, 0, 1, 0],
        [0, 0, -X, 0, -1, 0],
    ]
    # yaw: τ_z ≥ τ_min and τ_z ≤ τ_max, each as 4 rows over the signs of the |·| terms
    for s1 in (1.0, -1.0):
        for s2 in (1.0, -1.0):
            # τ_min ≤ τ_z ⇔ −μ'(X+Y) f_z + s1 (Y f_x − μ' τ_x) + s2 (X f_y − μ' τ_y) − τ_z ≤ 0
            rows.append([s1 * Y, s2 * X, -mu * (X + Y), -s1 * mu, -s2 * mu, -1.0])
            # τ_z ≤ τ_max ⇔ −μ'(X+Y) f_z + s1 (Y f_x + μ' τ_x) + s2 (X f_y + μ' τ_y) + τ_z ≤ 0
            rows.append([s1 * Y, s2 * X, -mu * (X + Y), s1 * mu, s2 * mu, 1.0])
    return np.asarray(rows, dtype=np.float64)


class WrenchContactTerm(ContactTerm):
    """One planar contact with a wrench in its cone (module docstring)."""

    def __init__(self, spec: ContactSpec) -> None:
        super().__init__(spec)
        if not self.model.frame_rows:
            raise CompileError(
                f"contact '{spec.name}': a wrench contact needs ≥ 3 non-collinear points"
            )
        self._declaration = Declaration(
            equalities=6, inequalities=16, forces=6, block=f"f/{spec.name}"
        )
        # the cone is affine in the half-sizes: U(X, Y) = U₀ + X U_X + Y U_Y (exactly,
        # up to rounding), so fill() builds it with two scaled adds into a buffer
        U0 = wrench_cone(spec.friction, 0.0, 0.0)
        self._U0 = U0
        self._UX = wrench_cone(spec.friction, 1.0, 0.0) - U0
        self._UY = wrench_cone(spec.friction, 0.0, 1.0) - U0
        self._U = np.empty((16, 6))
        self._T = np.zeros((6, 6))
        self._skew_c = np.zeros((3, 3))
        # an orthonormal basis (a, b = n × a) of the plane normal to n (world, constant)
        n = np.asarray(spec.normal, dtype=np.float64)
        seed = np.eye(3)[int(np.argmin(np.abs(n)))]
        a = seed - (seed @ n) * n
        a /= np.linalg.norm(a)
        self._plane = np.stack((a, np.cross(n, a)), axis=1)  # 3 × 2
        # least-norm point forces of a wrench, body axes (eq. 1's W at the points in
        # the frame): world forces are R · pinv(W_body) · [Rᵀ f; Rᵀ τ], as W(R p) =
        # diag(R, R) W(p) diag(Rᵀ, …) and rotations keep norms
        self._pinv_body = np.linalg.pinv(self.model.wrench_map(np.asarray(spec.points)))
        self._R = np.eye(3)
        self._S = np.empty((3, 3))
        self._S[:, 2] = n

    def constants(self, workspace: Workspace, rows: TermRows) -> None:
        rows.upper[...] = 0.0

    def axes(self, centred: FloatArray) -> tuple[FloatArray, FloatArray]:
        """S = [t₁ t₂ n] (world ← local) and the points in (t₁, t₂): n the contact's
        normal, t₁ the principal direction of the points (centred, world) in the plane
        normal to n (the major axis of their 2 × 2 second moment, in closed form)."""
        a, b = self._plane[:, 0], self._plane[:, 1]
        uv = centred @ self._plane  # k × 2, in (a, b)
        C = uv.T @ uv
        theta = 0.5 * math.atan2(2.0 * float(C[0, 1]), float(C[0, 0] - C[1, 1]))
        c, s = math.cos(theta), math.sin(theta)
        t1, t2 = c * a + s * b, c * b - s * a  # t₂ = n × t₁ (b = n × a, n × b = −a)
        S = self._S
        S[:, 0], S[:, 1] = t1, t2
        rot = np.array([[c, -s], [s, c]])
        return S, uv @ rot

    def fill(self, step: Step, rows: TermRows, state: ContactState | None) -> None:
        robot, s = step.robot, self.spec
        pose = robot.frame_pose(s.frame)
        J6 = robot.frame_jacobian(s.frame)
        rows.A[:, : step.workspace.nv] = J6
        np.negative(robot.frame_drift(s.frame), out=rows.b)
        if s.damping:  # J v̇ + J̇ v = −K J v, as for point contacts (lqpscen.constraints.contacts)
            b = rows.b
            b -= s.damping * robot.frame_velocity(s.frame)
        rows.force_map[...] = J6.T
        k = s.n_points
        r = self._r_aug[: 3 * k].reshape(k, 3)
        np.matmul(s.points, pose.rotation.T, out=r)  # world offsets from o
        self._points = r + pose.translation
        centre = r.sum(axis=0) * (1.0 / k)
        S, local = self.axes(r - centre)
        absl = np.abs(local)
        half_x, half_y = absl.max(axis=0)
        U = self._U
        np.multiply(self._UX, half_x, out=U)
        U += self._U0
        U += half_y * self._UY
        # [f_l; τ_l] = T w with T = [Sᵀ 0; −Sᵀ[c]× Sᵀ] (c = centre − o, world)
        T, K = self._T, self._skew_c
        St = S.T
        T[:3, :3] = St
        T[3:, 3:] = St
        K[0, 1], K[0, 2], K[1, 2] = -centre[2], centre[1], -centre[0]
        K[1, 0], K[2, 0], K[2, 1] = centre[2], -centre[1], centre[0]
        np.matmul(St, K, out=T[3:, :3])
        np.negative(T[3:, :3], out=T[3:, :3])
        rows.G[:, rows.columns] = U @ T
        rows.lower[...] = -np.inf
        self._R[...] = pose.rotation

    def read(self, forces: FloatArray | None, state: ContactState | None) -> Reading:
        """Equivalent point forces (k, 3): the least-norm ones with the solved wrench."""
        if forces is None:
            return Reading(np.zeros((self.spec.n_points, 3)))
        R = self._R
        local = forces.reshape(2, 3) @ R  # rows Rᵀ f, Rᵀ τ
        f = (self._pinv_body @ local.reshape(-1)).reshape(-1, 3) @ R.T
        return Reading(f, self._points)


def contact_term(spec: ContactSpec) -> ContactTerm:
    """The term of a contact: per-point forces (eqs. 5–6), or one wrench in its cone."""
    return WrenchContactTerm(spec) if spec.model == "wrench" else ContactTerm(spec)
