"""The ``com_support`` constraint kind: the centre of mass inside the support polygon.

Language (``[constraints.<name>]``, ``kind = "com_support"``)::

    [constraints.balance]
    kind = "com_support"
    margin = 0.02          # m, kept between the CoM's projection and the polygon's edges
    horizon = 0.15         # s; omitted: the joint limits' horizon h (eq. 3)

The support polygon is the convex hull of the world x-y positions of the points of
every *active* contact (``lqpscen.maths.hull``) — the feet, and a hand on a table
when it is a contact — at the current state. With ``a_j`` the outward unit normal of
edge j and ``b_j = a_jᵀ x`` on it, the polygon shrunk by the margin is
``a_jᵀ x ≤ b_j − margin``. Like the joint position limits (eq. 3) the CoM's
projection is constrained where it will be after the anticipation horizon h::

    a_jᵀ (c + h ċ + ½ h² c̈) ≤ b_j − margin,   c̈ = J_com v̇ + J̇_com v   (x, y rows)

one inequality row per edge over v̇: ``G = ½ h² a_jᵀ J_com,xy``. For contacts whose
normals are vertical this is the static-equilibrium region of the CoM, so it keeps
the robot balanced by construction; a hand contact on a table enlarges it, which
lets the CoM — and the other hand — go farther. The rows are declared once, as many
as there are contact points in all (the most edges a hull can have); the rows of
absent edges are void (``−1 ≤ 0 x ≤ 1``). Fewer than three points (no polygon) make
every row void.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import Field

from lqpscen.constraints.base import ConstraintTerm, Declaration, Step, TermRows, Workspace
from lqpscen.constraints.contacts import ContactSpec
from lqpscen.errors import CompileError
from lqpscen.maths.hull import convex_hull
from lqpscen.spec.kinds import Checks, ConstraintKind, register_constraint_kind
from lqpscen.spec.models import ConstraintSpec
from lqpscen.spec.source import Key


class ComSupportSpec(ConstraintSpec):
    """The CoM's x-y projection inside the support polygon of the active contacts,
    shrunk by ``margin`` (m), anticipated over ``horizon`` (s)."""

    kind: Literal["com_support"] = Field(default="com_support", description="constraint kind")
    margin: float = Field(default=0.01, ge=0, le=0.5, description="margin to the edges (m)")
    horizon: float | None = Field(
        default=None, gt=0, le=5.0, description="anticipation h (s); omitted: the joint limits'"
    )


class ComSupport(ConstraintTerm[None]):
    """The CoM support polygon as inequality rows over v̇ (module docstring)."""

    def __init__(
        self, name: str, contacts: list[ContactSpec], *, margin: float, horizon: float
    ) -> None:
        super().__init__(name)
        if not (np.isfinite(horizon) and horizon > 0):
            raise CompileError(f"constraint '{name}': horizon must be positive, got {horizon!r}")
        self.contacts = tuple(contacts)
        self.margin, self.horizon = float(margin), float(horizon)
        self.rows = max(1, sum(c.n_points for c in self.contacts))
        #: the polygon of the last fill (k, 2), counter-clockwise; empty when none
        self.polygon = np.zeros((0, 2))

    def declare(self, state: None = None) -> Declaration:
        return Declaration(inequalities=self.rows)

    def constants(self, workspace: Workspace, rows: TermRows) -> None:
        rows.lower[...] = -1.0
        rows.upper[...] = 1.0

    def support_points(self, robot: Any, workspace: Workspace) -> np.ndarray:
        """World positions (k, 3) of the points of the contacts active in this layout."""
        out = []
        for c in self.contacts:
            if f"f/{c.name}" in workspace.blocks:
                pose = robot.frame_pose(c.frame)
                out.append(c.points @ pose.rotation.T + pose.translation)
        return np.concatenate(out) if out else np.zeros((0, 3))

    def fill(self, step: Step, rows: TermRows, state: None = None) -> None:
        robot, ws = step.robot, step.workspace
        G = rows.G
        G[:, : ws.nv] = 0.0
        rows.lower[...] = -1.0
        rows.upper[...] = 1.0
        points = self.support_points(robot, ws)
        hull = convex_hull(points) if len(points) else np.zeros((0, 2))
        self.polygon = hull
        if len(hull) < 3:
            return
        edges = np.roll(hull, -1, axis=0) - hull
        normals = np.stack((edges[:, 1], -edges[:, 0]), axis=1)  # outward for CCW
        normals /= np.linalg.norm(normals, axis=1)[:, None]
        b = np.einsum("ij,ij->i", normals, hull) - self.margin
        h = self.horizon
        c, cd = robot.com()[:2], robot.com_velocity()[:2]
        J, drift = robot.com_jacobian()[:2], robot.com_drift()[:2]
        m = len(hull)
        G[:m, : ws.nv] = (0.5 * h * h) * (normals @ J)
        rows.lower[:m] = -np.inf
        rows.upper[:m] = b - normals @ (c + h * cd + 0.5 * h * h * drift)


def _check(spec: ComSupportSpec, key: Key, checks: Checks) -> None:
    if not checks.scenario.contacts:
        checks.err(key, "com_support needs contacts: the support polygon is theirs", at_key=True)


def _build(name: str, spec: ComSupportSpec, ctx: Any) -> ComSupport:
    horizon = spec.horizon if spec.horizon is not None else ctx.horizon
    return ComSupport(name, list(ctx.contacts.values()), margin=spec.margin, horizon=horizon)


KIND = register_constraint_kind(
    ConstraintKind(name="com_support", spec=ComSupportSpec, build=_build, check=_check)
)
