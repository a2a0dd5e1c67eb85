"""Why a QP has no solution: the named constraints that must give, and by how much.

Given a QP whose ``meta["rows"]`` names its groups of rows (:mod:`lqpscen.qp.rows`),
every named row gets slack variables ``s ≥ 0`` on each of its finite sides and the
problem solved is the elastic programme

    minimise    Σ_g (p_g / scale_g) · u_g · Σ_{i∈g} (s⁺ᵢ + s⁻ᵢ)  +  ½ ε ‖x‖²
    subject to  A_i x + s⁺ᵢ − s⁻ᵢ = b_i                   (named equalities)
                G_i x − s⁺ᵢ ≤ h_u,i,   G_i x + s⁻ᵢ ≥ h_l,i   (named inequalities)
                x_j − s⁺ ≤ hi_g,   x_j + s⁻ ≥ lo_g        (named variable bounds)
                the unnamed rows and bounds as they are;   s ≥ 0

— a weighted L1 norm of the violations, solved with PIQP (ε = 1e-9 only makes the
optimum unique). ``u_g`` (the group's ``to_unit``, 1 by default) turns a slack into
the language's unit (a v̇ bound of eq. 3 into rad at the horizon); ``scale_g`` is
the size that counts as large for that quantity (a torque limit, the robot's
weight), so the weights compare relative violations; the priority ``p_g`` of the
group's kind (:data:`PRIORITY`) makes what the physics cannot give — eq. 1 on the
unactuated rows, the contacts' and closures' motion — far dearer than a limit.
The groups whose slack is not zero are the culprits, ranked by their weighted
violation. The elastic problem is always feasible: every named row can give.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import piqp

from lqpscen.errors import SolverError
from lqpscen.solve.problem import QP, FloatArray

#: the price of a unit of relative violation, per kind of group (see the docstring)
PRIORITY: dict[str, float] = {
    "eom": 1e3,
    "contact": 1e2,
    "closure": 1e2,
    "task": 10.0,
    "torque": 1.0,
    "cone": 10.0,
    "position": 1.0,
    "velocity": 1.0,
    "term": 1.0,
}

#: a group is a culprit when its weighted violation exceeds this share of the largest
RELATIVE_TOL = 1e-4
#: ... and this absolute weighted violation
ABSOLUTE_TOL = 1e-6


@dataclass(frozen=True)
class Culprit:
    """One group of rows that had to give: ``amount`` of violation in ``unit`` (summed
    over its rows), ``weighted`` the figure it is ranked by; for a torque bound,
    ``needed`` and ``limit`` (N·m, signed); ``message`` the sentence to print."""

    name: str
    kind: str
    amount: float
    unit: str
    weighted: float
    message: str
    needed: float | None = None
    limit: float | None = None

    def as_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "kind": self.kind,
            "amount": self.amount,
            "unit": self.unit,
            "weighted": self.weighted,
            "needed": self.needed,
            "limit": self.limit,
            "message": self.message,
        }


@dataclass(frozen=True)
class Diagnosis:
    """The culprits of one QP, ranked (largest weighted violation first); ``status``
    of the elastic solve; ``x`` its solution (the original variables)."""

    level: str
    culprits: list[Culprit]
    status: str
    x: FloatArray

    def as_dict(self) -> dict[str, Any]:
        return {
            "level": self.level,
            "status": self.status,
            "culprits": [c.as_dict() for c in self.culprits],
        }


def _fmt(value: float) -> str:
    return f"{value:.3g}" if abs(value) < 10 else f"{value:.1f}"


def _message(
    g: dict[str, Any], amount: float, x: FloatArray, qp: QP
) -> tuple[str, float | None, float | None]:
    kind, name, unit = g["kind"], g["name"], g.get("unit", "")
    if kind == "torque":
        r = g["rows"][0]
        tau = float(qp.G[r] @ x) + float(g["offset"])
        hi, lo = float(g["limit"]), float(g["limit_lo"])
        limit = hi if tau > hi else lo
        return f"{name}: needs {_fmt(tau)} N·m, limit {_fmt(limit)} N·m", tau, limit
    if kind == "cone":
        return f"{name} violated by {_fmt(amount)} N", None, None
    if kind == "eom":
        return f"{name}: needs an external wrench of {_fmt(amount)} N, N·m", None, None
    if kind in ("position", "velocity"):
        what = "at the horizon" if kind == "position" else "after one period"
        return f"{name}: exceeded by {amount:.3g} {unit} {what}", None, None
    return f"{name}: violated by {amount:.3g} {unit}".rstrip(), None, None


def diagnose(qp: QP, eps: float = 1e-9) -> Diagnosis:
    """The culprits of ``qp`` (see the module docstring); raises :class:`SolverError`
    if the QP names no rows or the elastic problem is not solved."""
    groups: list[dict[str, Any]] = list(qp.meta.get("rows", []))
    if not groups:
        raise SolverError(
            f"QP '{qp.name}' names no rows (meta['rows']): nothing to diagnose",
            status="unnamed",
            problem=qp,
        )
    n = qp.n
    x_l, x_u = qp.x_l.copy(), qp.x_u.copy()
    eq_soft = np.zeros(qp.n_eq, dtype=bool)
    in_soft = np.zeros(qp.n_in, dtype=bool)
    # the slack columns: (group index, kind of row, row, sign) for each
    eq_rows: list[tuple[int, int]] = []  # (group, row of A)
    in_rows: list[tuple[int, int]] = []  # (group, row of G)
    bound_rows: list[tuple[int, int, float, float]] = []  # (group, column, lo, hi)
    for gi, g in enumerate(groups):
        a, b = g["rows"]
        if g["section"] == "eq":
            eq_soft[a:b] = True
            eq_rows += [(gi, r) for r in range(a, b)]
        elif g["section"] == "in":
            in_soft[a:b] = True
            in_rows += [(gi, r) for r in range(a, b)]
        else:
            for j in range(a, b):
                x_l[j], x_u[j] = -np.inf, np.inf
                bound_rows.append((gi, j, float(g["lo"]), float(g["hi"])))
    # a named bound freed above keeps the other terms' bounds it does not own
    owned = {j for _, j, _, _ in bound_rows}
    for j in owned:
        los = [lo for _, jj, lo, _ in bound_rows if jj == j]
        his = [hi for _, jj, _, hi in bound_rows if jj == j]
        if qp.x_l[j] > max(los):
            x_l[j] = qp.x_l[j]
        if qp.x_u[j] < min(his):
            x_u[j] = qp.x_u[j]

    def price(gi: int) -> float:
        g = groups[gi]
        return (
            PRIORITY.get(g["kind"], 1.0)
            * float(g.get("to_unit", 1.0))
            / max(float(g.get("scale", 1.0)), 1e-12)
        )

    # slack columns: 2 per named equality, 1 per finite side of the named inequalities
    # and bounds; each with its group and the price of a unit of it
    cols: list[tuple[int, float]] = []
    ns_eq = 2 * len(eq_rows)
    for gi, _r in eq_rows:
        cols += [(gi, price(gi)), (gi, price(gi))]
    side_rows: list[tuple[int, FloatArray, float, float]] = []  # (group, row, lo, hi)
    for gi, r in in_rows:
        side_rows.append((gi, qp.G[r], float(qp.h_l[r]), float(qp.h_u[r])))
    for gi, j, lo, hi in bound_rows:
        e = np.zeros(n)
        e[j] = 1.0
        side_rows.append((gi, e, lo, hi))
    n_side = sum(int(math.isfinite(lo)) + int(math.isfinite(hi)) for _, _, lo, hi in side_rows)
    ns = ns_eq + n_side
    N = n + ns
    # equalities: the unnamed as they are, the named with s⁺ − s⁻
    A = np.zeros((qp.n_eq, N))
    A[:, :n] = qp.A
    for k, (_gi, r) in enumerate(eq_rows):
        A[r, n + 2 * k] = 1.0
        A[r, n + 2 * k + 1] = -1.0
    # inequalities: the unnamed as they are, each finite side of a named row with its slack
    keep = ~in_soft
    G_rows = [np.hstack((qp.G[keep], np.zeros((int(keep.sum()), ns))))]
    h_l = [qp.h_l[keep]]
    h_u = [qp.h_u[keep]]
    c = ns_eq
    for gi, row, lo, hi in side_rows:
        for side, bound in ((1.0, hi), (-1.0, lo)):
            if not math.isfinite(bound):
                continue
            line = np.zeros((1, N))
            line[0, :n] = row
            line[0, n + c] = -side  # G x − s ≤ hi,  G x + s ≥ lo
            G_rows.append(line)
            h_l.append(np.array([-np.inf if side > 0 else bound]))
            h_u.append(np.array([bound if side > 0 else np.inf]))
            cols.append((gi, price(gi)))
            c += 1
    G = np.vstack(G_rows)
    hl, hu = np.concatenate(h_l), np.concatenate(h_u)
    both = np.isneginf(hl) & np.isposinf(hu)
    G, hl, hu = G[~both], hl[~both], hu[~both]
    weights = np.array([p for _, p in cols])
    scale = float(weights.max()) if weights.size else 1.0
    P = eps * np.eye(N)
    P[n:, n:] = 0.0
    P[n:, n:] += eps * np.eye(ns)
    cost = np.zeros(N)
    cost[n:] = weights / scale
    lo_all = np.concatenate((x_l, np.zeros(ns)))
    hi_all = np.concatenate((x_u, np.full(ns, np.inf)))
    solver = piqp.DenseSolver()
    solver.settings.max_iter = 500
    solver.setup(P=P, c=cost, A=A, b=qp.b.copy(), G=G, h_l=hl, h_u=hu, x_l=lo_all, x_u=hi_all)
    status = solver.solve()
    name = getattr(status, "name", str(status)).removeprefix("PIQP_").lower()
    if status != piqp.PIQP_SOLVED:
        raise SolverError(
            f"the elastic problem of QP '{qp.name}' was not solved: status {name}",
            status=name,
            problem=qp,
        )
    z = np.asarray(solver.result.x, dtype=np.float64)
    x, s = z[:n], np.maximum(z[n:], 0.0)
    amount = np.zeros(len(groups))
    weighted = np.zeros(len(groups))
    for k, (gi, p) in enumerate(cols):
        amount[gi] += s[k] * float(groups[gi].get("to_unit", 1.0))
        weighted[gi] += s[k] * p
    top = float(weighted.max()) if weighted.size else 0.0
    culprits = []
    for gi in np.argsort(-weighted, kind="stable"):
        w = float(weighted[gi])
        if w <= max(ABSOLUTE_TOL, RELATIVE_TOL * top):
            break
        g = groups[gi]
        msg, needed, limit = _message(g, float(amount[gi]), x, qp)
        culprits.append(
            Culprit(
                g["name"], g["kind"], float(amount[gi]), g.get("unit", ""), w, msg, needed, limit
            )
        )
    return Diagnosis(qp.name, culprits, name, x)


__all__ = ["PRIORITY", "Culprit", "Diagnosis", "diagnose"]
