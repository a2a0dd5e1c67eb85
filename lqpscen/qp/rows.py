"""The names of a step's QP rows: which constraint of the language each row is.

A QP (:mod:`lqpscen.solve.problem`) names its variable blocks only; to say *why*
a level failed, its rows must be named too. :func:`name_rows` writes, into each
level's ``meta["rows"]``, the groups of rows of the controller's current layout
(:mod:`lqpscen.qp.layout`), each a JSON object::

    {"name": "r_knee torque bound", "kind": "torque", "section": "in",
     "rows": [start, stop], "unit": "N·m", "scale": 55.5, ...}

``section`` is ``"eq"`` (rows of ``A x = b``), ``"in"`` (rows of
``h_l ≤ G x ≤ h_u``) or ``"bound"`` (a variable bound ``lo ≤ x_j ≤ hi``, with its
own ``lo``/``hi`` since several limits share one bound); ``kind`` is one of

* ``eom`` — the unactuated rows of eq. 1 (N, N·m);
* ``contact`` — a contact's acceleration rows (eq. 5, m/s², rad/s²);
* ``closure`` — a loop closure's rows (eq. 8, m/s², rad/s²);
* ``task`` — a higher level's task equalities ``δ = δ*`` (§4.2);
* ``torque`` — one joint's torque bound (eq. 2), ``τ = G x + offset`` (N·m),
  with its ``limit`` τ_max and ``limit_lo`` τ_min;
* ``cone`` — a contact's friction pyramids (eq. 6, which imply ``f_n ≥ 0``; N);
* ``position`` / ``velocity`` — one joint's position-limit (eq. 3, with the braking
  bound and its cap) and velocity-limit (eq. 4) bounds on v̇ⱼ (rad/s²; shifted by
  −ê when the term has an :class:`~lqpscen.constraints.AccelerationError`), whose
  ``to_unit`` turns an acceleration into the language's unit: ``h²/2`` (rad at the
  horizon) and ``dt`` (rad/s after one period);
* ``term`` — the rows of any other constraint term, by its name.

``scale`` is the size of the group's quantity that counts as "large" (a torque
limit, the robot's weight, g), so that violations of different kinds compare
(:mod:`lqpscen.solve.diagnose`). Called only for a step that is kept (a failure,
``lqpscen explain``): it costs nothing on the steps of a run.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from lqpscen.constraints.closure import ClosureTerm
from lqpscen.constraints.contacts import ContactTerm
from lqpscen.constraints.dynamics import DynamicsTerm
from lqpscen.constraints.joint_limits import Bounds, JointLimitTerm
from lqpscen.errors import CompileError
from lqpscen.solve import QP

#: standard gravity (m/s²): the scale of accelerations
G0 = 9.81


def row_groups(
    controller: Any,
    state: Any,
    qps: Sequence[QP],
    level_names: Sequence[Sequence[str]] | None = None,
) -> list[list[dict[str, Any]]]:
    """The row groups of each of ``qps`` (a step's levels, in order, all built on the
    controller's current layout at ``state``); see the module docstring.
    ``level_names``: the tasks of each level (the step command's), which name the task
    equalities a level passes to the next (else the names in the QPs' ``meta``)."""
    layout = controller.layout
    if layout is None:
        raise CompileError("no step was solved yet: the QP's rows have no layout to name")
    robot = controller.robot
    joints = list(getattr(robot, "joint_names", [f"joint {i}" for i in range(robot.na)]))
    weight = float(getattr(robot, "total_mass", 1.0)) * G0
    groups: list[dict[str, Any]] = []
    m_eq = m_in = 0
    bounded = layout.bounded_torques
    nb = int(bounded.size)
    ws = layout.workspace
    torque_lo, torque_hi, t0 = ws.torque_lower, ws.torque_upper, ws.torque_offset
    for r_i, j in enumerate(bounded):
        groups.append(
            {
                "name": f"{joints[j]} torque bound",
                "kind": "torque",
                "section": "in",
                "rows": [r_i, r_i + 1],
                "unit": "N·m",
                "joint": joints[j],
                "limit": float(torque_hi[j]),
                "limit_lo": float(torque_lo[j]),
                "offset": float(t0[j]),
                "scale": max(float(torque_hi[j]), 1.0),
            }
        )
    m_in = nb
    for term, d in zip(controller.terms, layout.key, strict=True):
        if d.equalities:
            eq = [m_eq, m_eq + d.equalities]
            g: dict[str, Any]
            if isinstance(term, DynamicsTerm):
                g = {"name": "equation of motion (unactuated rows)", "kind": "eom"}
                g |= {"unit": "N", "scale": weight}
            elif isinstance(term, ContactTerm):
                g = {"name": f"contact {term.name}: motion (eq. 5)", "kind": "contact"}
                g |= {"unit": "m/s²", "scale": G0}
            elif isinstance(term, ClosureTerm):
                g = {"name": f"closure {term.name} (eq. 8)", "kind": "closure"}
                g |= {"unit": "m/s²", "scale": G0}
            else:
                g = {"name": term.name, "kind": "term", "unit": "", "scale": 1.0}
            groups.append({**g, "section": "eq", "rows": eq})
        if d.inequalities:
            rows = [m_in, m_in + d.inequalities]
            h: dict[str, Any]
            if isinstance(term, ContactTerm):
                h = {"name": f"contact {term.name}: friction cone", "kind": "cone"}
                h |= {"unit": "N", "scale": weight}
            else:
                h = {"name": term.name, "kind": "term", "unit": "", "scale": 1.0}
            groups.append({**h, "section": "in", "rows": rows})
        m_eq += d.equalities
        m_in += d.inequalities
        if isinstance(term, JointLimitTerm):
            groups += _limit_groups(term, robot, state, layout.workspace.actuated, joints)
    out: list[list[dict[str, Any]]] = []
    for k in range(len(qps)):
        level = list(groups)
        start = m_eq
        for j in range(k):  # the task rows each level above added (§4.2)
            stop = qps[j + 1].n_eq
            if stop > start:
                meta = qps[j].meta
                names = (
                    list(level_names[j])
                    if level_names is not None and j < len(level_names)
                    else [t["name"] for t in meta.get("tasks", [])]
                )
                label = f"level {j} tasks" + (f" ({', '.join(names)})" if names else "")
                level.append(
                    {
                        "name": label,
                        "kind": "task",
                        "section": "eq",
                        "rows": [start, stop],
                        "unit": "m/s², rad/s²",
                        "scale": G0,
                    }
                )
            start = stop
        out.append(level)
    return out


def _limit_groups(
    term: JointLimitTerm, robot: Any, state: Any, actuated: Any, joints: list[str]
) -> list[dict[str, Any]]:
    """One group per joint and limit kind (eqs. 3 and 4), each with its own bounds."""
    q, v = robot.joint_positions(state), robot.joint_velocities(state)
    cols = np.arange(robot.nv)[actuated]
    groups: list[dict[str, Any]] = []
    kinds: list[tuple[str, Any, float, str, Any]] = []
    # with an observer the term bounds v̇ + ê: the QP's bounds are those on v̇ shifted by
    # −ê (the estimate its fill used), and so are the names the diagnosis re-imposes
    e = term.observer.value if term.observer is not None else None

    def shifted(b: Bounds) -> Bounds:
        return b if e is None else Bounds(b.lo - e, b.hi - e)

    # where eq. 3 and eq. 4 leave no v̇ the QP keeps eq. 4 alone (joint_limits.combine):
    # so does the naming, or it would diagnose a conflict the QP does not have
    keep = np.ones(len(joints), dtype=bool)
    if term.position is not None:
        h = term.position.horizon
        pb = term.position.bounds(q, v)
        if term.velocity is not None:
            vb = term.velocity.bounds(v)
            keep = np.maximum(pb.lo, vb.lo) <= np.minimum(pb.hi, vb.hi)
        kinds.append(("position", shifted(pb), 0.5 * h * h, "rad", 0.1))
    if term.velocity is not None:
        vel = term.velocity
        vb = shifted(vel.bounds(v))
        kinds.append(("velocity", vb, vel.dt, "rad/s", np.maximum(vel.v_max, 0.1)))
    for kind, b, to_unit, unit, scale in kinds:
        eq_no = 3 if kind == "position" else 4
        for i, name in enumerate(joints):
            if kind == "position" and not keep[i]:
                continue
            groups.append(
                {
                    "name": f"{name} {kind} limit (eq. {eq_no})",
                    "kind": kind,
                    "section": "bound",
                    "rows": [int(cols[i]), int(cols[i]) + 1],
                    "lo": float(b.lo[i]),
                    "hi": float(b.hi[i]),
                    "unit": unit,
                    "to_unit": to_unit,
                    "joint": name,
                    "scale": float(np.broadcast_to(scale, (len(joints),))[i]),
                }
            )
    return groups


def name_rows(
    controller: Any,
    state: Any,
    qps: Sequence[QP],
    level_names: Sequence[Sequence[str]] | None = None,
) -> None:
    """Write :func:`row_groups` into each QP's ``meta["rows"]``."""
    for qp, groups in zip(qps, row_groups(controller, state, qps, level_names), strict=True):
        qp.meta["rows"] = groups


__all__ = ["G0", "name_rows", "row_groups"]
