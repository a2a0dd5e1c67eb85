"""What the pushes of a run did, from its trace: ``summary.json``'s ``disturbances``.

A push is found by its columns ``push/<name>/force_*`` and ``torque_*``
(:mod:`lqpscen.trace.columns`): it is *active* on the rows where its force or torque is
not zero. For each push that acted, with ``c`` the CoM (``com/x|y``, m) and ``ċ`` its
horizontal velocity (central differences of ``c`` over the rows, m/s):

- ``start`` / ``end`` (s): the first active row's time and the last one's plus a
  control period; ``impulse`` (N·s, world, 3): ``Σ f dt`` over the rows (the trace
  records each step's mean force, so this is the impulse the simulator applied);
- the *window* after it: from ``start`` to the next push's start or the end of the
  trace, whichever comes first;
- ``velocity_before`` (m/s, 2): the mean of ``ċ`` over :data:`BEFORE` s before
  ``start`` (the rows there; the first row's velocity if there are none);
- ``max_com_excursion`` (m): ``max ‖c(t) − c(start)‖`` over the window (horizontal);
- ``min_zmp_margin`` (m): the smallest signed distance of the ZMP (``zmp/x|y``) to the
  support polygon (:func:`lqpscen.walk.support.signed_distance`, positive inside)
  over the window from ``start``; the polygon is the convex hull of the points
  (``contact/<name>/p<i>``) of the contacts that carry at least :data:`LOADED` of the
  row's total normal force (``contact/<name>/fz``); rows without a ZMP are left out;
  None when no row has one;
- ``recovery_time`` (s after ``end``): the first time from which
  ``‖ċ − velocity_before‖ ≤ tolerance`` (:data:`VELOCITY_TOLERANCE`) holds on every row
  to the end of the window — the CoM back to its pre-push motion; None if it never
  settles within the window;
- ``recovered``: the robot did not fail (fall, lose a contact, …) before the end of the
  window — the run's failure time is given by the caller — and the CoM settled
  (``recovery_time`` is not None).

A robot in motion (a walk) moves its CoM anyway and its velocity sways with its steps:
the figures above would measure the motion, not the push. Given ``com_task``, a task
whose error is the CoM's distance from its reference (``task/<com_task>/error``, m: a
``com`` task, or a walk's CoM), the excursion and the recovery are measured against that
reference instead (``reference = "task:<name>"`` in the figures):

- ``max_com_excursion``: the largest error over the window;
- ``recovery_time``: from the push's end to the first time from which the error stays
  within :data:`ERROR_TOLERANCE` of its mean over the :data:`BEFORE` s before the push,
  to the end of the window.

A push that never acted in the trace (its event did not fire, or the run stopped
first) is listed with ``applied = False`` and no figures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lqpscen.trace.columns import contact_points_of, names_with
from lqpscen.trace.reader import Trace
from lqpscen.walk.support import convex_hull, signed_distance

FloatArray = NDArray[np.float64]

#: How long before a push its CoM velocity is averaged (s).
BEFORE = 0.1
#: Tolerance of the CoM velocity's return to its pre-push value (m/s).
VELOCITY_TOLERANCE = 0.02
#: Tolerance of the CoM's return to its reference, against a CoM task (m).
ERROR_TOLERANCE = 0.005
#: Share of a row's total normal force from which a contact is in the support polygon.
LOADED = 0.02


@dataclass(frozen=True)
class Disturbance:
    """One push's figures (module docstring); times in s, lengths in m, N·s, m/s."""

    name: str
    applied: bool
    start: float | None = None
    end: float | None = None
    impulse: tuple[float, float, float] | None = None
    window_end: float | None = None
    velocity_before: tuple[float, float] | None = None
    max_com_excursion: float | None = None
    min_zmp_margin: float | None = None
    recovery_time: float | None = None
    recovered: bool | None = None
    #: what excursion and recovery are measured against: "pre-push velocity" or
    #: "task:<name>" (the CoM's reference, module docstring)
    reference: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """The figures as JSON values; times rounded to the ns (they are sums of steps)."""
        times = ("start", "end", "window_end", "recovery_time")
        return {
            k: (list(v) if isinstance(v, tuple) else round(v, 9) if k in times and v else v)
            for k, v in self.__dict__.items()
        }


def push_names(trace: Trace) -> list[str]:
    """The pushes a trace records, in column order."""
    return names_with(trace.columns, "push", "force_x")


def disturbances_of(
    trace: Trace,
    *,
    failed_at: float | None = None,
    tolerance: float = VELOCITY_TOLERANCE,
    com_task: str | None = None,
) -> list[Disturbance]:
    """Each push's figures (module docstring); ``failed_at``: when the run failed (s),
    None if it did not; ``com_task``: a task whose error is the CoM's distance from its
    reference (ignored when the trace has no such column)."""
    names = push_names(trace)
    if not names:
        return []
    t = trace.time
    n = len(t)
    dt = float(t[1] - t[0]) if n > 1 else 0.0
    active: dict[str, NDArray[np.bool_]] = {}
    for name in names:
        wrench = np.column_stack(
            [trace.array(f"push/{name}/{q}_{a}") for q in ("force", "torque") for a in "xyz"]
        )
        active[name] = np.any(wrench != 0.0, axis=1)
    starts = {k: int(np.argmax(a)) for k, a in active.items() if a.any()}
    com = np.column_stack([trace.array("com/x"), trace.array("com/y")]) if n else np.zeros((0, 2))
    vel = np.gradient(com, dt, axis=0) if n > 1 else np.zeros_like(com)
    margins = _zmp_margins(trace, min(starts.values())) if starts else np.zeros(0)
    error_column = f"task/{com_task}/error"
    error = trace.array(error_column) if com_task and error_column in trace else None
    out: list[Disturbance] = []
    for name in names:
        if name not in starts:
            out.append(Disturbance(name, False))
            continue
        i0 = starts[name]
        i1 = int(n - np.argmax(active[name][::-1]))  # one past the last active row
        later = [i for k, i in starts.items() if k != name and i > i0]
        iw = min(later, default=n)  # one past the window's last row
        impulse = tuple(
            float(trace.array(f"push/{name}/force_{a}")[i0:i1].sum() * dt) for a in "xyz"
        )
        before = (t >= t[i0] - BEFORE - 1e-12) & (np.arange(n) < i0)
        v0 = vel[before].mean(axis=0) if before.any() else vel[0]
        if error is None:
            reference = "pre-push velocity"
            excursion = float(np.max(np.linalg.norm(com[i0:iw] - com[i0], axis=1)))
            off = np.linalg.norm(vel[i1:iw] - v0, axis=1) > tolerance
        else:
            reference = f"task:{com_task}"
            e = np.nan_to_num(error, nan=np.inf)  # a task not evaluated has not recovered
            e0 = float(np.mean(error[before])) if before.any() else float(error[i0])
            excursion = float(np.max(e[i0:iw]))
            off = e[i1:iw] > e0 + ERROR_TOLERANCE
        window_margins = margins[i0:iw]
        finite = window_margins[np.isfinite(window_margins)]
        margin = float(finite.min()) if finite.size else None
        recovery: float | None
        if i1 >= iw:
            recovery = None
        elif not off.any():
            recovery = 0.0
        else:
            last_off = i1 + int(len(off) - 1 - np.argmax(off[::-1]))
            recovery = None if last_off + 1 >= iw else float(t[last_off + 1] - (t[i1 - 1] + dt))
        window_end = float(t[iw - 1] + dt)
        stayed_up = failed_at is None or failed_at >= window_end - 1e-9
        out.append(
            Disturbance(
                name,
                True,
                start=float(t[i0]),
                end=float(t[i1 - 1] + dt),
                impulse=(impulse[0], impulse[1], impulse[2]),
                window_end=window_end,
                velocity_before=(float(v0[0]), float(v0[1])),
                max_com_excursion=excursion,
                min_zmp_margin=margin,
                recovery_time=recovery,
                recovered=bool(stayed_up and recovery is not None),
                reference=reference,
            )
        )
    return out


def _zmp_margins(trace: Trace, first: int = 0) -> FloatArray:
    """Per row from ``first`` on, the ZMP's signed distance to the loaded contacts'
    support polygon (m); NaN where the ZMP or the polygon is undefined (and before)."""
    n = len(trace)
    out = np.full(n, math.nan)
    if "zmp/x" not in trace:
        return out
    zmp = np.column_stack([trace.array("zmp/x"), trace.array("zmp/y")])
    contacts = contact_points_of(trace.columns)
    if not contacts:
        return out
    fz = {c: trace.array(f"contact/{c}/fz") for c in contacts}
    points = {
        c: np.stack(
            [np.column_stack([trace.array(f"contact/{c}/p{i}/{a}") for a in "xy"]) for i in idx],
            axis=1,
        )
        for c, idx in contacts.items()
    }  # (rows, points, 2)
    total = np.sum([np.maximum(f, 0.0) for f in fz.values()], axis=0)
    for k in range(first, n):
        if not np.all(np.isfinite(zmp[k])) or total[k] <= 0.0:
            continue
        loaded = [points[c][k] for c in contacts if fz[c][k] >= LOADED * total[k]]
        if not loaded:
            continue
        pts = np.concatenate(loaded, axis=0)
        if not np.all(np.isfinite(pts)):
            continue
        out[k] = signed_distance(zmp[k], convex_hull(pts))
    return out
