"""Torque continuity of a run, from its trace: the figures of ``summary.json``'s ``continuity``.

The paper's claim (§4.3, §5.2) is that sliding task weights keep the torques
continuous, so that they jump only where the physics changes: when the box is lifted
and put down, or a foot lands or leaves. These figures measure it on any trace, with
``k`` a row (one control step, period ``dt``), ``τ_j`` the commanded torque
(``tau/<joint>``, N·m) and ``v_j`` the joint velocity (``v/<joint>``, rad/s):

**Torque step** at row ``k ≥ 1`` on joint ``j``: ``|τ_j(t_k) − τ_j(t_{k−1})|`` (N·m per
control step), dated ``t_k`` (the step whose torque jumped).

**Velocity reversal** at row ``1 ≤ k ≤ n − 2`` on joint ``j``: with
``d₁ = v_j(t_k) − v_j(t_{k−1})`` and ``d₂ = v_j(t_{k+1}) − v_j(t_k)``, a one-sample spike
when ``d₁`` and ``d₂`` have opposite signs (``d₁·d₂ < 0``); its size is
``min(|d₁|, |d₂|)`` (rad/s), dated ``t_k``, and 0 when the signs do not oppose. The
smaller magnitude is what makes it a spike: a velocity that jumps and stays (after a
torque step) has one large and one small difference, and a smooth extremum has two
tiny ones (``≈ |v̈|·dt²``), so neither counts; a sample that goes out and comes back
by ``s`` has size ``≈ s``.

**At an event** means within :data:`EVENT_WINDOW_STEPS` rows (± 2 control steps) of an
*instant* where the physics changes: a row where a contact switches (its
``contact/<name>/active`` column changes value), or the row of a fired event (the
trace's ``lqpscen.events``) with a grasp or a release action (a ``release … (not
held)``, which lets go of nothing, is not one), or a row where a push starts or stops
(its ``push/<name>/force_*`` or ``torque_*`` columns become non-zero or zero), or a row
where a *held* object's contact with the environment starts or ends (below). Every
row while a push acts is at an event too: the window is the push's duration ± 2
control steps. A push is an external impulse spread over its duration (0.1 s in the
bundled scenarios), physically an impact as a grasp is; the controller does not model
the force, so the contact changes and tracking errors it causes while it acts are its
own consequences, not a discontinuity of the controller. The recovery after the push
ends is not exempt: a torque step there (a foot landing after the push) counts
elsewhere. Every other row is **elsewhere**.

**Held objects' contacts.** A grasped object is part of the controller's model (a loop
closure, eq. 8): while it is held, the object meeting the table or the ground is a
contact of the robot's closed chain with the environment — an instant as a foot
landing is, one the controller does not plan (the box's corner touching the table at
the set-down, ``docs/simulation.md``). The trace records the simulator's contact force
on each free object from every body but the robot (``env_force/<object>/x|y|z``,
:mod:`lqpscen.trace.columns`); the contact is *on* at a row where that force's norm
exceeds :data:`HELD_CONTACT_FORCE` and *off* elsewhere (NaN, a trace without the
columns: off), and an instant is a row ``k`` where it switches (rows ``k − 1`` and
``k`` differ) while the object is held at either row. An object is held from the row
of a grasp up to the row before its release (the ``lqpscen.events``' grasp actions
``grasp <object>.<point> with <hand> …`` and release actions ``release <object> (…)``,
which let go of every hand; or mappings in the scenario's forms, ``{"grasp": {"point":
"box.left_handle", …}}`` or naming the ``object``, ``{"release": "box"}``, lists of
them). An object that is *not* held gives no instant, however hard it lands: the
robot's chain is not in that contact (the look's ball hitting the ground, the box
settling on the table before the grasp or dropped after the release), and a torque
step it is followed by is the controller's answer to what it observes — the gaze
following the ball that stops dead (``docs/simulation.md``, look) — which counts
elsewhere.

**Noisy sensing.** When the controller reads a noisy measured state (the trace's
``sensed/v/<joint>`` columns, :mod:`lqpscen.control.sensing`), eq. 11's feedback
passes the noise to the torques at every step, so the torque steps measure the noise,
not the controller's continuity: ``sensing_noise`` is then the joint-velocity noise
estimated from the trace (rad/s: the median absolute second difference of
``sensed/v − v`` over rows and joints, divided by 0.6745·√6, which is σ for white
Gaussian noise and ignores the smooth error of a measurement delay and the rare
reversal), and ``goal_applies`` is False when it exceeds :data:`NOISE_FLOOR`. The
figures and ``meets_goal`` are reported unchanged — the goal is for noise-free runs;
compare a noisy run with its noise-free twin.

Per figure and region: the largest value, its time and joint (the first in time, then
in column order, on a tie), and how many rows have some joint beyond the goal; the
goals (:data:`TORQUE_STEP_GOAL`, :data:`VELOCITY_REVERSAL_GOAL`) are for elsewhere —
at an event the torques may jump (§5.2), the count there is for information. A
difference with a NaN sample (a torque the trace does not have) is left out and
counted as ``undefined``; a trace of one row has no torque step, one of fewer than
three rows no reversal, and a region without rows has no largest value (``None``).

Everything is vectorised over the ``(rows, joints)`` arrays, so measuring every run costs
milliseconds once its trace is loaded (``tools/continuity.py --json`` reports it).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lqpscen.trace.columns import joints_of, names_with
from lqpscen.trace.reader import Trace

FloatArray = NDArray[np.float64]

#: Goal for the largest torque step elsewhere (N·m per control step).
TORQUE_STEP_GOAL = 1.0

#: Goal for the largest velocity reversal elsewhere (rad/s).
VELOCITY_REVERSAL_GOAL = 0.05

#: Half-width of the window around an instant, in control steps (rows).
EVENT_WINDOW_STEPS = 2

#: A held object's contact with the environment is on above this force (N, the norm of
#: ``env_force/<object>``). A contact that starts by an impact needs no threshold (the
#: box_heavy set-down: 0 to 355 N in one control step); one that ends by unloading
#: does (a lift: the table's share of the box's weight decays smoothly to zero over
#: ≈ 0.14 s as the hands take it, its last rows a few hundredths of a newton), and a
#: contact point DART keeps within its error allowance may hold any tiny force. 0.5 N,
#: under 2 % of the lightest object held in the bundled scenarios (the 3 kg box,
#: 29.4 N), dates such an end where the environment stops carrying a real share of the
#: load (docs/simulation.md, box_heavy).
HELD_CONTACT_FORCE = 0.5

#: Above this estimated joint-velocity noise (rad/s) the sensing is noisy and the goals
#: do not apply (module docstring); a noise-free run estimates 0 (no delay) or the
#: second difference of a delayed smooth velocity, |v⃛| dt² ≪ 1e-4.
NOISE_FLOOR = 1e-4


@dataclass(frozen=True)
class Peak:
    """The largest value of a figure over a region: ``value`` (None: the region has no
    row), its ``time`` (s) and ``joint``, and ``over_goal``, the rows where some joint
    exceeds the goal."""

    value: float | None
    time: float | None
    joint: str | None
    over_goal: int

    def to_dict(self) -> dict[str, Any]:
        return {
            "max": self.value,
            "time": self.time,
            "joint": self.joint,
            "over_goal": self.over_goal,
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Peak:
        return cls(d.get("max"), d.get("time"), d.get("joint"), int(d.get("over_goal", 0)))


@dataclass(frozen=True)
class Figure:
    """One figure (torque step or velocity reversal) split at the instants: ``goal``,
    ``unit``, the peaks ``elsewhere`` and ``at_events``, and the ``undefined``
    (row, joint) differences left out for a NaN sample."""

    goal: float
    unit: str
    elsewhere: Peak
    at_events: Peak
    undefined: int

    @property
    def meets_goal(self) -> bool:
        v = self.elsewhere.value
        return v is None or v <= self.goal

    def to_dict(self) -> dict[str, Any]:
        return {
            "goal": self.goal,
            "unit": self.unit,
            "meets_goal": self.meets_goal,
            "elsewhere": self.elsewhere.to_dict(),
            "at_events": self.at_events.to_dict(),
            "undefined": self.undefined,
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Figure:
        return cls(
            float(d["goal"]),
            str(d["unit"]),
            Peak.from_dict(d["elsewhere"]),
            Peak.from_dict(d["at_events"]),
            int(d.get("undefined", 0)),
        )


@dataclass(frozen=True)
class Instant:
    """A row where the physics changes: its ``time`` (s), ``row`` and ``what``."""

    time: float
    row: int
    what: str


@dataclass(frozen=True)
class Continuity:
    """The figures of one trace (module docstring); :meth:`to_dict` is ``summary.json``'s
    ``continuity``."""

    torque_step: Figure
    velocity_reversal: Figure
    instants: tuple[Instant, ...]
    rows: int
    window_steps: int = EVENT_WINDOW_STEPS
    sensing_noise: float | None = None

    @property
    def meets_goal(self) -> bool:
        """Both figures within their goals elsewhere."""
        return self.torque_step.meets_goal and self.velocity_reversal.meets_goal

    @property
    def goal_applies(self) -> bool:
        """False for a run whose sensing is noisy (module docstring)."""
        return self.sensing_noise is None or self.sensing_noise <= NOISE_FLOOR

    def to_dict(self) -> dict[str, Any]:
        return {
            "meets_goal": self.meets_goal,
            "goal_applies": self.goal_applies,
            "sensing_noise": self.sensing_noise,
            "rows": self.rows,
            "window_steps": self.window_steps,
            "instants": [{"time": i.time, "row": i.row, "what": i.what} for i in self.instants],
            "torque_step": self.torque_step.to_dict(),
            "velocity_reversal": self.velocity_reversal.to_dict(),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Continuity:
        """Back from :meth:`to_dict` (e.g. a ``summary.json``'s ``continuity``)."""
        return cls(
            Figure.from_dict(d["torque_step"]),
            Figure.from_dict(d["velocity_reversal"]),
            tuple(
                Instant(float(i["time"]), int(i["row"]), str(i["what"]))
                for i in d.get("instants", [])
            ),
            int(d["rows"]),
            int(d.get("window_steps", EVENT_WINDOW_STEPS)),
            None if d.get("sensing_noise") is None else float(d["sensing_noise"]),
        )


# --- instants ------------------------------------------------------------------------


def _physical_action(action: Any) -> str | None:
    """The text of a grasp or release action, else None. Actions are the loop's texts
    (``grasp box.left_handle with l_hand (weld, 3.0 mm apart)``, ``release box (l_hand)``);
    a mapping ``{"grasp": …}`` / ``{"release": …}`` counts too."""
    if isinstance(action, Mapping):
        for key in ("grasp", "release"):
            if key in action:
                return key
        return None
    text = str(action)
    head = text.split(" ", 1)[0]
    if head not in ("grasp", "release") or "(not held)" in text:
        return None
    return text.split(" (", 1)[0]


def _held_change(action: Any) -> list[tuple[str, bool]]:
    """``(object, held after)`` of each object a grasp (True) or release (False) action
    changes: ``grasp box.left_handle with l_hand (…)`` grasps ``box`` (the point's
    object), ``release box (l_hand)`` releases it; mappings too, in the scenario's forms
    (``{"grasp": {"hand": …, "point": "box.left_handle"}}``, ``{"release": "box"}``, a
    list of either) or naming the ``object``. A ``release … (not held)`` changes nothing."""
    if isinstance(action, Mapping):
        out: list[tuple[str, bool]] = []
        for key in ("grasp", "release"):
            value = action.get(key)
            items = value if isinstance(value, list | tuple) else [value]
            for item in items:
                if isinstance(item, Mapping):
                    item = item.get("object", item.get("point"))
                if isinstance(item, str) and item:
                    out.append((item.split(".", 1)[0], key == "grasp"))
        return out
    parts = str(action).split(" ")
    if len(parts) < 2 or parts[0] not in ("grasp", "release") or "(not held)" in str(action):
        return []
    return [(parts[1].split(".", 1)[0], parts[0] == "grasp")]


def held_rows(trace: Trace) -> dict[str, NDArray[np.bool_]]:
    """Per object grasped in the trace's events, the ``(n,)`` mask of the rows where it
    is held: from the row of a grasp up to the row before its release (module
    docstring)."""
    time = trace.time
    n = len(time)
    changes: dict[str, list[tuple[int, bool]]] = {}
    for ev in trace.events:
        try:
            t = float(ev["time"])
        except (KeyError, TypeError, ValueError):
            continue
        if not math.isfinite(t) or n == 0:
            continue
        for action in ev.get("actions", ()) or ():
            for obj, grasped in _held_change(action):
                changes.setdefault(obj, []).append((_row_of(time, t), grasped))
    out: dict[str, NDArray[np.bool_]] = {}
    for obj, rows in changes.items():
        # held from a grasp's row on, not from a release's; the later action of a row wins
        state = np.full(n, -1, dtype=np.int8)
        for row, grasped in sorted(rows, key=lambda r: r[0]):
            state[row] = 1 if grasped else 0
        filled = np.maximum.accumulate(np.where(state >= 0, np.arange(n), -1))
        out[obj] = np.where(filled >= 0, state[np.maximum(filled, 0)] == 1, False)
    return out


def held_contact_rows(trace: Trace, obj: str) -> NDArray[np.bool_]:
    """``(n,)`` mask of the rows where ``obj``'s contact with the environment is on:
    ``‖env_force/<obj>‖ >`` :data:`HELD_CONTACT_FORCE` (NaN, or no such columns: off)."""
    if f"env_force/{obj}/x" not in trace.columns:
        return np.zeros(len(trace.time), dtype=bool)
    f = np.column_stack([trace.array(f"env_force/{obj}/{a}") for a in "xyz"])
    with np.errstate(invalid="ignore"):
        return np.sqrt(np.sum(f * f, axis=1)) > HELD_CONTACT_FORCE


def _row_of(time: FloatArray, t: float) -> int:
    """The row nearest to ``t``."""
    i = int(np.searchsorted(time, t))
    if i >= len(time):
        return len(time) - 1
    if i > 0 and t - time[i - 1] < time[i] - t:
        return i - 1
    return i


def instants(trace: Trace) -> tuple[Instant, ...]:
    """The rows where the physics changes (module docstring), in time order."""
    time = trace.time
    n = len(time)
    found: dict[tuple[int, str], Instant] = {}
    if n == 0:
        return ()
    for ev in trace.events:
        try:
            t = float(ev["time"])
        except (KeyError, TypeError, ValueError):
            continue
        if not math.isfinite(t):
            continue
        for action in ev.get("actions", ()) or ():
            what = _physical_action(action)
            if what is not None:
                row = _row_of(time, t)
                found.setdefault((row, what), Instant(float(time[row]), row, what))
    for name in names_with(trace.columns, "contact", "active"):
        active = trace.array(f"contact/{name}/active")
        before, after = active[:-1], active[1:]
        with np.errstate(invalid="ignore"):
            switched = (before != after) & ~np.isnan(before) & ~np.isnan(after)
        for k in np.flatnonzero(switched) + 1:
            what = f"contact {name} {'on' if after[k - 1] > 0.5 else 'off'}"
            found.setdefault((int(k), what), Instant(float(time[k]), int(k), what))
    for name in names_with(trace.columns, "push", "force_x"):
        # a push starts or stops: an external force steps, like a grasp's
        wrench = np.column_stack(
            [trace.array(f"push/{name}/{q}_{a}") for q in ("force", "torque") for a in "xyz"]
        )
        on = np.any(wrench != 0.0, axis=1)
        for k in np.flatnonzero(on[:-1] != on[1:]) + 1:
            what = f"push {name} {'on' if on[k] else 'off'}"
            found.setdefault((int(k), what), Instant(float(time[k]), int(k), what))
    for obj, held in held_rows(trace).items():
        # a held object meets or leaves the environment: a contact of the robot's chain
        on = held_contact_rows(trace, obj)
        switched = (on[:-1] != on[1:]) & (held[:-1] | held[1:])
        for k in np.flatnonzero(switched) + 1:
            what = f"held {obj} contact {'on' if on[k] else 'off'}"
            found.setdefault((int(k), what), Instant(float(time[k]), int(k), what))
    return tuple(sorted(found.values(), key=lambda i: (i.row, i.what)))


def push_rows(trace: Trace) -> NDArray[np.bool_]:
    """``(n,)`` mask of the rows where some push acts (a non-zero force or torque)."""
    on = np.zeros(len(trace.time), dtype=bool)
    for name in names_with(trace.columns, "push", "force_x"):
        for q in ("force", "torque"):
            for a in "xyz":
                on |= trace.array(f"push/{name}/{q}_{a}") != 0.0
    return on


def at_event_rows(
    trace: Trace,
    found: Sequence[Instant] | None = None,
    window: int = EVENT_WINDOW_STEPS,
) -> NDArray[np.bool_]:
    """``(n,)`` mask of the rows at events: within ``window`` rows of an instant
    (``found``, default :func:`instants`) or while a push acts (module docstring)."""
    found = instants(trace) if found is None else found
    return near_instants(len(trace.time), [i.row for i in found], window) | push_rows(trace)


def sensing_noise(trace: Trace) -> float | None:
    """The joint-velocity measurement noise estimated from the trace (rad/s, module
    docstring), or None when the trace has no measured state."""
    pairs = [
        (trace.array(f"sensed/v/{j}"), trace.array(f"v/{j}"))
        for j in joints_of(trace.columns, "v")
        if f"sensed/v/{j}" in trace.columns
    ]
    if not pairs or len(trace.time) < 3:
        return None
    err = np.stack([m - v for m, v in pairs], axis=1)
    d2 = np.abs(np.diff(err, n=2, axis=0))
    d2 = d2[np.isfinite(d2)]
    if not d2.size:
        return None
    return float(np.median(d2) / (0.6745 * math.sqrt(6.0)))


def near_instants(
    n: int, rows: Sequence[int], window: int = EVENT_WINDOW_STEPS
) -> NDArray[np.bool_]:
    """``(n,)`` mask of the rows within ``window`` rows of one of ``rows``."""
    mask = np.zeros(n, dtype=bool)
    if n == 0 or not rows:
        return mask
    # +1 at the start of each window, −1 past its end: the running sum is > 0 inside one
    edges = np.zeros(n + 1, dtype=np.int64)
    r = np.asarray(rows, dtype=np.int64)
    np.add.at(edges, np.clip(r - window, 0, n), 1)
    np.add.at(edges, np.clip(r + window + 1, 0, n), -1)
    return np.cumsum(edges[:n]) > 0


# --- the figures ---------------------------------------------------------------------


def _stack(trace: Trace, kind: str) -> tuple[list[str], FloatArray]:
    joints = joints_of(trace.columns, kind)
    if not joints:
        return [], np.zeros((len(trace), 0))
    return joints, np.stack([trace.array(f"{kind}/{j}") for j in joints], axis=1)


def _peaks(
    values: FloatArray,
    rows: NDArray[np.intp],
    at_event: NDArray[np.bool_],
    time: FloatArray,
    joints: Sequence[str],
    goal: float,
) -> tuple[Peak, Peak]:
    """Peaks elsewhere and at events of ``values`` (m × joints; NaN left out), whose
    i-th line belongs to row ``rows[i]``; ``at_event`` is the mask over the trace's rows."""
    filled = np.where(np.isnan(values), -np.inf, values)
    per_row = filled.max(axis=1, initial=-np.inf)
    out = []
    for region in (~at_event[rows], at_event[rows]):
        if not region.any() or not values.shape[1]:
            out.append(Peak(None, None, None, 0))
            continue
        sub = np.where(region[:, None], filled, -np.inf)
        flat = int(np.argmax(sub))  # first in time, then in column order, on a tie
        i, j = divmod(flat, sub.shape[1])
        best = float(sub[i, j])
        over = int(np.count_nonzero(region & (per_row > goal)))
        if not math.isfinite(best):  # every difference of the region is undefined
            out.append(Peak(None, None, None, over))
            continue
        out.append(Peak(best, float(time[rows[i]]), joints[j], over))
    return out[0], out[1]


def torque_steps(tau: FloatArray) -> FloatArray:
    """``(n − 1, joints)``: ``|τ(t_k) − τ(t_{k−1})|`` for rows k = 1 … n − 1 (NaN kept)."""
    return np.abs(np.diff(tau, axis=0))


def velocity_reversals(v: FloatArray) -> FloatArray:
    """``(n − 2, joints)``: the reversal size at rows k = 1 … n − 2 (module docstring),
    0 where the two differences do not have opposite signs, NaN where one is NaN."""
    d = np.diff(v, axis=0)
    d1, d2 = d[:-1], d[1:]
    with np.errstate(invalid="ignore"):
        size = np.where(d1 * d2 < 0, np.minimum(np.abs(d1), np.abs(d2)), 0.0)
    return np.where(np.isnan(d1) | np.isnan(d2), np.nan, size)


def continuity_of(trace: Trace, window: int = EVENT_WINDOW_STEPS) -> Continuity:
    """The continuity figures of ``trace`` (definitions in the module docstring)."""
    time = trace.time
    n = len(time)
    found = instants(trace)
    at_event = at_event_rows(trace, found, window)

    tau_joints, tau = _stack(trace, "tau")
    steps = torque_steps(tau) if n >= 2 else np.zeros((0, len(tau_joints)))
    torque = _figure(steps, TORQUE_STEP_GOAL, "N·m", at_event, time, tau_joints)

    v_joints, v = _stack(trace, "v")
    spikes = velocity_reversals(v) if n >= 3 else np.zeros((0, len(v_joints)))
    reversal = _figure(spikes, VELOCITY_REVERSAL_GOAL, "rad/s", at_event, time, v_joints)
    return Continuity(torque, reversal, found, n, window, sensing_noise(trace))


def _figure(
    values: FloatArray,
    goal: float,
    unit: str,
    at_event: NDArray[np.bool_],
    time: FloatArray,
    joints: Sequence[str],
) -> Figure:
    """The figure of ``values`` (m × joints, NaN where undefined), whose i-th line belongs
    to row i + 1 of the trace."""
    rows = np.arange(1, 1 + len(values), dtype=np.intp)
    return Figure(
        goal,
        unit,
        *_peaks(values, rows, at_event, time, joints, goal),
        undefined=int(np.count_nonzero(np.isnan(values))),
    )


# --- text ----------------------------------------------------------------------------


def _fmt_value(x: float | None, unit: str) -> str:
    if x is None:
        return "-"
    return f"{x:.3g} {unit}"


def describe_peak(peak: Peak, unit: str) -> str:
    """``0.42 N·m at 3.2100 s (l_knee)``, or ``-`` without a value."""
    if peak.value is None:
        return "-"
    return f"{_fmt_value(peak.value, unit)} at {peak.time:.4f} s ({peak.joint})"


def figure_lines(c: Continuity) -> list[tuple[str, str]]:
    """(label, text) rows of one run's figures, in the order :func:`side_by_side` prints."""
    ts, vr = c.torque_step, c.velocity_reversal
    return [
        ("torque step, elsewhere", describe_peak(ts.elsewhere, ts.unit)),
        (f"  steps > {ts.goal:g} {ts.unit}", str(ts.elsewhere.over_goal)),
        ("torque step, at events", describe_peak(ts.at_events, ts.unit)),
        ("reversal, elsewhere", describe_peak(vr.elsewhere, vr.unit)),
        (f"  reversals > {vr.goal:g} {vr.unit}", str(vr.elsewhere.over_goal)),
        ("reversal, at events", describe_peak(vr.at_events, vr.unit)),
        (f"instants (±{c.window_steps} steps)", str(len(c.instants))),
        (
            "meets goal",
            ("yes" if c.meets_goal else "NO") + ("" if c.goal_applies else " (noisy sensing: n/a)"),
        ),
    ]


def side_by_side(runs: Sequence[tuple[str, Continuity]]) -> str:
    """The figures of several runs as a plain-text table, one column per run."""
    if not runs:
        return ""
    cols = [figure_lines(c) for _, c in runs]
    labels = [label for label, _ in cols[0]]
    header = ["continuity", *[name for name, _ in runs]]
    table = [header] + [[labels[i], *[col[i][1] for col in cols]] for i in range(len(labels))]
    widths = [max(len(r[j]) for r in table) for j in range(len(header))]
    lines = [
        "  ".join(cell.ljust(w) for cell, w in zip(r, widths, strict=True)).rstrip() for r in table
    ]
    return "\n".join(lines)
