"""The figures of one run that a sweep's table holds, from its trace and ``summary.json``.

Every row has (``k`` a trace row, ``n`` rows, ``τ_j`` the commanded torque of joint
``j``, N·m):

``error_final/<task>``     the task's error norm at the last row where it was evaluated
                           (``task/<task>/error``; m, rad or mixed)
``error_rms/<task>``       ``sqrt(mean_k e_k²)`` over the rows where it was evaluated
``torque_step_elsewhere``  the largest torque step ``|τ_j(t_k) − τ_j(t_{k−1})|`` away from
                           the contact events (N·m per control step; summary.json's
                           ``continuity``, :mod:`lqpscen.trace.continuity`)
``torque_step_at_events``  the same within the contact events' windows
``peak_torque``            ``max_{k,j} |τ_j|`` (N·m)
``zmp_margin``             ``min_k`` of the signed distance (m) from the ZMP (``zmp/x|y``) to
                           the edges of the convex hull of the active contacts' points
                           (``contact/<c>/p<i>/x|y``; positive inside the support polygon,
                           negative outside), over the rows where the ZMP is defined
``base_drift``             ``‖(x, y)_base(t_end) − (x, y)_base(0)‖`` (m)

and one column per **named metric** of the sweep file (``[[sweep.metrics]]``), a small
set of kinds, each over a time window ``[t₀ + start, t₀ + end]`` (s) where ``t₀`` is the
firing time of ``event`` (by name; 0 without one) and a missing ``end`` is the run's end:

``torque_step``  the largest torque step in the window; ``region`` ``elsewhere`` (the
                 default: away from the contact events, the paper's §4.3 claim that
                 sliding weights keep the torques continuous), ``at_events`` or ``all``
``peak_torque``  ``max |τ_j|`` in the window (N·m)
``task_error``   ``task``'s error in the window: ``stat`` ``rms`` (default), ``max`` or
                 ``final``

A metric whose window is empty (its event never fired, the run ended before) is NaN.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, model_validator

from lqpscen.maths.hull import convex_hull
from lqpscen.trace.columns import contact_points_of, joints_of, names_with
from lqpscen.trace.continuity import at_event_rows, torque_steps
from lqpscen.trace.reader import Trace

FloatArray = NDArray[np.float64]

#: The kinds of named metric (module docstring).
METRIC_KINDS = ("torque_step", "peak_torque", "task_error")


class MetricSpec(BaseModel):
    """A named metric of a sweep file (module docstring)."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field(pattern=r"^[A-Za-z_][A-Za-z0-9_]*$", description="column name")
    kind: Literal["torque_step", "peak_torque", "task_error"] = Field(description="what")
    event: str | None = Field(default=None, description="window origin: this event's firing")
    start: float = Field(default=0.0, description="window start after the origin (s)")
    end: float | None = Field(default=None, description="window end after the origin (s)")
    region: Literal["elsewhere", "at_events", "all"] = Field(
        default="elsewhere", description="torque_step: which rows"
    )
    task: str | None = Field(default=None, description="task_error: the task")
    stat: Literal["rms", "max", "final"] = Field(default="rms", description="task_error")

    @model_validator(mode="after")
    def _task_for_error(self) -> MetricSpec:
        if self.kind == "task_error" and self.task is None:
            raise ValueError("a task_error metric needs 'task'")
        if self.end is not None and self.end < self.start:
            raise ValueError(f"end ({self.end}) before start ({self.start})")
        return self


def _nan(x: float | None) -> float:
    return math.nan if x is None else float(x)


def _finite(values: FloatArray) -> FloatArray:
    return values[np.isfinite(values)]


def zmp_margins(trace: Trace) -> FloatArray:
    """Per row, the signed distance (m) from the ZMP to the support polygon's edges
    (module docstring); NaN where the ZMP is undefined or no contact is active."""
    n = len(trace)
    out = np.full(n, np.nan)
    if "zmp/x" not in trace or n == 0:
        return out
    zx, zy = trace.array("zmp/x"), trace.array("zmp/y")
    contacts = contact_points_of(trace.columns)
    xs = {c: [trace.array(f"contact/{c}/p{i}/x") for i in idx] for c, idx in contacts.items()}
    ys = {c: [trace.array(f"contact/{c}/p{i}/y") for i in idx] for c, idx in contacts.items()}
    active = {
        c: trace.array(f"contact/{c}/active") if f"contact/{c}/active" in trace else np.ones(n)
        for c in contacts
    }
    for k in np.flatnonzero(np.isfinite(zx) & np.isfinite(zy)):
        pts = [
            (x[k], y[k])
            for c in contacts
            if active[c][k] > 0.5
            for x, y in zip(xs[c], ys[c], strict=True)
        ]
        if len(pts) < 3:
            continue
        hull = convex_hull(np.asarray(pts))
        if len(hull) < 3:
            continue
        out[k] = _signed_distance(hull, zx[k], zy[k])
    return out


def _signed_distance(hull: FloatArray, x: float, y: float) -> float:
    """Distance from (x, y) to the nearest edge of the counter-clockwise polygon ``hull``,
    positive inside, negative outside."""
    a = hull
    b = np.roll(hull, -1, axis=0)
    e = b - a
    length = np.hypot(e[:, 0], e[:, 1])
    # inward normal of a CCW edge is (-e_y, e_x); its distance from the edge line
    inside = (-(e[:, 1]) * (x - a[:, 0]) + e[:, 0] * (y - a[:, 1])) / length
    if np.all(inside >= 0):
        return float(inside.min())
    # outside: the distance to the nearest point of the boundary, negative
    p = np.array([x, y])
    s = np.clip(np.einsum("ij,ij->i", p - a, e) / length**2, 0.0, 1.0)
    nearest = a + s[:, None] * e
    return -float(np.min(np.hypot(*(nearest - p).T)))


def standard_metrics(trace: Trace, summary: Mapping[str, Any]) -> dict[str, float]:
    """The columns every row has (module docstring)."""
    out: dict[str, float] = {}
    for task in names_with(trace.columns, "task", "error"):
        e = _finite(trace.array(f"task/{task}/error"))
        out[f"error_final/{task}"] = float(e[-1]) if len(e) else math.nan
        out[f"error_rms/{task}"] = float(np.sqrt(np.mean(e**2))) if len(e) else math.nan
    steps = ((summary.get("continuity") or {}).get("torque_step")) or {}
    out["torque_step_elsewhere"] = _nan((steps.get("elsewhere") or {}).get("max"))
    out["torque_step_at_events"] = _nan((steps.get("at_events") or {}).get("max"))
    tau = _torques(trace)
    out["peak_torque"] = float(np.nanmax(np.abs(tau))) if tau.size else math.nan
    margins = _finite(zmp_margins(trace))
    out["zmp_margin"] = float(margins.min()) if len(margins) else math.nan
    if "base/x" in trace and len(trace):
        bx, by = trace.array("base/x"), trace.array("base/y")
        out["base_drift"] = float(math.hypot(bx[-1] - bx[0], by[-1] - by[0]))
    else:
        out["base_drift"] = math.nan
    return out


def _torques(trace: Trace) -> FloatArray:
    joints = joints_of(trace.columns, "tau")
    if not joints or not len(trace):
        return np.zeros((len(trace), 0))
    return np.stack([trace.array(f"tau/{j}") for j in joints], axis=1)


def _window(trace: Trace, spec: MetricSpec) -> NDArray[np.bool_] | None:
    """The rows of the metric's window, or None when its event never fired."""
    t0 = 0.0
    if spec.event is not None:
        fired = [float(e["time"]) for e in trace.events if e.get("event") == spec.event]
        if not fired:
            return None
        t0 = fired[0]
    t = trace.time
    lo = t0 + spec.start
    hi = math.inf if spec.end is None else t0 + spec.end
    eps = 1e-9
    return (t >= lo - eps) & (t <= hi + eps)


def named_metric(trace: Trace, spec: MetricSpec) -> float:
    """The value of one named metric (module docstring)."""
    rows = _window(trace, spec)
    if rows is None or not rows.any():
        return math.nan
    if spec.kind == "task_error":
        col = f"task/{spec.task}/error"
        if col not in trace:
            return math.nan
        e = trace.array(col)[rows]
        e = _finite(e)
        if not len(e):
            return math.nan
        if spec.stat == "final":
            return float(e[-1])
        if spec.stat == "max":
            return float(e.max())
        return float(np.sqrt(np.mean(e**2)))
    tau = _torques(trace)
    if not tau.shape[1]:
        return math.nan
    if spec.kind == "peak_torque":
        return float(np.nanmax(np.abs(tau[rows])))
    # torque_step at row k (k ≥ 1) is dated t_k: the rows of the window from the second on
    steps = torque_steps(tau)
    sel = rows[1:].copy()
    if spec.region != "all":
        at = at_event_rows(trace)[1:]
        sel &= at if spec.region == "at_events" else ~at
    if not sel.any():
        return math.nan
    vals = steps[sel]
    return float(np.nanmax(vals)) if np.isfinite(vals).any() else math.nan


def row_metrics(
    trace: Trace, summary: Mapping[str, Any], named: Sequence[MetricSpec]
) -> dict[str, float]:
    """Every metric column of one run's row."""
    out = standard_metrics(trace, summary)
    for m in named:
        out[m.name] = named_metric(trace, m)
    return out
