"""Comparing two traces channel by channel: the core of ``lqpscen diff`` and golden checks.

For channels ``a`` (the new run) and ``b`` (the reference), sample by sample,
with ``d = |a − b|`` and ``s = max(|a|, |b|)``:

- a sample is *beyond tolerance* when ``d > atol + rtol·s`` (NumPy's ``isclose``
  made symmetric, so ``diff A B`` and ``diff B A`` agree);
- ``max_abs = max d``, ``rms = sqrt(mean d²)``, ``max_rel = max d/s`` (0 where
  both are 0), ``first_beyond`` = time of the first sample beyond tolerance;
- ``score = max d/(atol + rtol·s)``: how many tolerances the worst sample is
  off; reports sort worst first by it, and a channel is within tolerance iff
  ``score ≤ 1``;
- NaN equals NaN (a channel undefined in both runs, such as an inactive
  contact's force, agrees); NaN against a number is an infinite difference.

Traces are comparable when their robots (metadata ``robot``) and joint sets are
the same, every selected channel is in both, and their time bases agree (same
number of steps, times within :data:`TIME_ATOL`). With ``resample=True``, ``b``
is linearly interpolated onto ``a``'s times over the interval both cover. Any
incompatibility raises :class:`IncompatibleTracesError` whose message lists
every difference found, not only the first.

Tolerances: a default ``(atol, rtol)``, per-group overrides (groups of
:data:`lqpscen.trace.columns.GROUPS`) and per-glob overrides (most specific
last); as TOML::

    atol = 1e-6            # default for every channel
    rtol = 1e-6
    [groups.tau]           # N·m
    atol = 1e-3
    rtol = 1e-4
    [channels."tau/l_knee"]
    atol = 1e-2

Resolution for one channel: the last matching ``channels`` glob, else its
group, else the default; a missing ``atol`` or ``rtol`` in an override falls
back to the next level.
"""

from __future__ import annotations

import fnmatch
import math
import os
import tomllib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lqpscen.errors import IncompatibleTracesError, TraceError
from lqpscen.trace.columns import GROUPS, TIME, TIMING_COLUMNS, group_of
from lqpscen.trace.provenance import COMPARED_KEYS
from lqpscen.trace.reader import Trace

#: Two time stamps are the same when they differ by at most this (s).
TIME_ATOL = 1e-9

#: Channel selection of ``lqpscen diff`` when none is given.
DEFAULT_CHANNELS = ("tau",)

#: Every channel of the motion (all but ``time`` and the timing columns).
ALL = "all"


# --- tolerances -----------------------------------------------------------------------


def check_tolerance(value: Any, where: str) -> float:
    """``value`` as a tolerance: a finite number >= 0 (NaN would make every comparison
    pass, infinity every one). Else a :class:`TraceError` naming ``where``; the tolerance
    file, the command's options and the dataclasses below all use this one rule."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise TraceError(f"{where} must be a number, got {value!r}")
    if not math.isfinite(value) or value < 0:
        raise TraceError(f"{where} must be finite and >= 0, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class Tolerance:
    """``atol`` in the channel's unit, ``rtol`` relative (1); ``None`` = inherit."""

    atol: float | None = None
    rtol: float | None = None

    def __post_init__(self) -> None:
        for name in ("atol", "rtol"):
            value = getattr(self, name)
            if value is not None:
                check_tolerance(value, name)


@dataclass(frozen=True)
class Tolerances:
    """Default tolerance plus per-group and per-glob overrides (see the module docstring)."""

    atol: float = 1e-6
    rtol: float = 1e-6
    groups: Mapping[str, Tolerance] = field(default_factory=dict)
    channels: Mapping[str, Tolerance] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_tolerance(self.atol, "atol")
        check_tolerance(self.rtol, "rtol")

    def for_channel(self, column: str) -> tuple[float, float]:
        atol, rtol = self.atol, self.rtol
        group = self.groups.get(group_of(column))
        if group is not None:
            atol = group.atol if group.atol is not None else atol
            rtol = group.rtol if group.rtol is not None else rtol
        for pattern, tol in self.channels.items():
            if fnmatch.fnmatchcase(column, pattern):
                atol = tol.atol if tol.atol is not None else atol
                rtol = tol.rtol if tol.rtol is not None else rtol
        return atol, rtol

    def overridden(
        self,
        atol: float | None = None,
        rtol: float | None = None,
        groups: Mapping[str, Tolerance] | None = None,
    ) -> Tolerances:
        """``--atol``/``--rtol`` replace the default and every group's and glob's value;
        then ``groups`` (``--group-tol``) replace those groups' values."""
        out = self
        if atol is not None or rtol is not None:

            def strip(t: Tolerance) -> Tolerance:
                return Tolerance(
                    None if atol is not None else t.atol, None if rtol is not None else t.rtol
                )

            out = Tolerances(
                atol=atol if atol is not None else self.atol,
                rtol=rtol if rtol is not None else self.rtol,
                groups={g: strip(t) for g, t in self.groups.items()},
                channels={p: strip(t) for p, t in self.channels.items()},
            )
        if groups:
            merged = dict(out.groups)
            for g, t in groups.items():
                old = merged.get(g, Tolerance())
                merged[g] = Tolerance(
                    t.atol if t.atol is not None else old.atol,
                    t.rtol if t.rtol is not None else old.rtol,
                )
            out = replace(out, groups=merged)
        return out

    def to_toml(self, header: str = "") -> str:
        lines = [f"# {h}" if h else "#" for h in header.splitlines()] if header else []
        lines += [f"atol = {self.atol!r}", f"rtol = {self.rtol!r}"]
        for section, items in (("groups", self.groups), ("channels", self.channels)):
            for name, tol in items.items():
                key = name if name.isidentifier() else f'"{name}"'
                lines += ["", f"[{section}.{key}]"]
                if tol.atol is not None:
                    lines.append(f"atol = {tol.atol!r}")
                if tol.rtol is not None:
                    lines.append(f"rtol = {tol.rtol!r}")
        return "\n".join(lines) + "\n"


def _tolerance(table: Any, where: str) -> Tolerance:
    if not isinstance(table, dict):
        raise TraceError(f"{where} must be a table with atol and/or rtol")
    unknown = sorted(set(table) - {"atol", "rtol"})
    if unknown:
        raise TraceError(f"{where}: unknown key '{unknown[0]}' (valid: atol, rtol)")
    return Tolerance(
        check_tolerance(table["atol"], f"{where}.atol") if "atol" in table else None,
        check_tolerance(table["rtol"], f"{where}.rtol") if "rtol" in table else None,
    )


def parse_tolerances(text: str, source: str = "<tolerances>") -> Tolerances:
    """Tolerances from TOML text (format in the module docstring)."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise TraceError(f"{source}: not valid TOML: {exc}") from exc
    unknown = sorted(set(doc) - {"atol", "rtol", "groups", "channels"})
    if unknown:
        raise TraceError(
            f"{source}: unknown key '{unknown[0]}' (valid: atol, rtol, groups, channels)"
        )
    groups = doc.get("groups", {})
    channels = doc.get("channels", {})
    if not isinstance(groups, dict) or not isinstance(channels, dict):
        raise TraceError(f"{source}: 'groups' and 'channels' must be tables")
    bad = sorted(set(groups) - set(GROUPS))
    if bad:
        from lqpscen.errors import unknown_name

        raise TraceError(f"{source}: {unknown_name('channel group', bad[0], GROUPS)}")
    return Tolerances(
        atol=check_tolerance(doc.get("atol", Tolerances.atol), f"{source}: atol"),
        rtol=check_tolerance(doc.get("rtol", Tolerances.rtol), f"{source}: rtol"),
        groups={g: _tolerance(t, f"{source}: groups.{g}") for g, t in groups.items()},
        channels={p: _tolerance(t, f"{source}: channels.{p!r}") for p, t in channels.items()},
    )


def load_tolerances(path: str | os.PathLike[str]) -> Tolerances:
    """Tolerances from a TOML file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise TraceError(f"{p}: cannot read tolerance file: {exc}") from exc
    return parse_tolerances(text, str(p))


#: Defaults of ``lqpscen diff`` and golden checks, in each group's unit. Chosen
#: to be far above the last-bit differences between PIQP's AVX2 and AVX-512
#: builds and BLAS variants (1e-15 relative per operation, ~1e-12 after a QP
#: solve) amplified by a stable closed loop over a few seconds (see
#: ``lqpscen.trace.golden``), and far below what a 1 % change of a gain or a
#: weight does to the motion (≥ 1e-2 N·m on the torques of the joints involved).
DEFAULT_TOLERANCES = Tolerances(
    atol=1e-6,
    rtol=1e-6,
    groups={
        "tau": Tolerance(atol=1e-3, rtol=1e-4),  # N·m
        "q": Tolerance(atol=1e-5, rtol=0.0),  # rad
        "v": Tolerance(atol=1e-4, rtol=0.0),  # rad/s
        "base": Tolerance(atol=1e-5, rtol=0.0),  # m, quaternion
        "com": Tolerance(atol=1e-5, rtol=0.0),  # m
        "zmp": Tolerance(atol=1e-4, rtol=0.0),  # m
        "forces": Tolerance(atol=1e-2, rtol=1e-4),  # N
        "task": Tolerance(atol=1e-5, rtol=1e-4),  # task error (m/rad), weight, level
        "frame": Tolerance(atol=1e-5, rtol=0.0),  # m
        "object": Tolerance(atol=1e-5, rtol=0.0),  # m, quaternion
        "contact": Tolerance(atol=1e-5, rtol=0.0),  # m, active flag
        "solver": Tolerance(atol=0.5, rtol=0.0),  # status code, iterations: exact
        "push": Tolerance(atol=1e-5, rtol=0.0),  # N, N·m (as given), m (point)
    },
)


# --- channel selection and alignment ------------------------------------------------


def _motion_columns(columns: Iterable[str]) -> list[str]:
    return [c for c in columns if c != TIME and c not in TIMING_COLUMNS]


def parse_channels(spec: str | Sequence[str]) -> list[str]:
    """``"tau,q"`` or ``["tau", "q/l_*"]`` → tokens (group names, ``all`` or globs)."""
    tokens = spec.split(",") if isinstance(spec, str) else list(spec)
    out = [t.strip() for t in tokens if t.strip()]
    if not out:
        raise IncompatibleTracesError(
            f"no channels selected (groups: {', '.join([*GROUPS, ALL])}, or glob patterns)"
        )
    return out


def select_channels(columns: Sequence[str], tokens: Sequence[str]) -> dict[str, list[str]]:
    """Token → the columns it selects among ``columns`` (in column order)."""
    motion = _motion_columns(columns)
    out: dict[str, list[str]] = {}
    for token in tokens:
        if token == ALL:
            out[token] = motion
        elif token in GROUPS:
            out[token] = [c for c in motion if group_of(c) == token]
        else:
            out[token] = [c for c in columns if c != TIME and fnmatch.fnmatchcase(c, token)]
    return out


def _listing(names: Sequence[str], limit: int = 8) -> str:
    shown = ", ".join(names[:limit])
    return shown + (f" and {len(names) - limit} more" if len(names) > limit else "")


def _time_base(t: NDArray[np.float64]) -> str:
    if len(t) == 0:
        return "0 steps"
    dt = f", dt {np.median(np.diff(t)):.6g} s" if len(t) > 1 else ""
    return f"{len(t)} steps over [{t[0]:.6g}, {t[-1]:.6g}] s{dt}"


@dataclass(frozen=True)
class Alignment:
    """The common time base; ``resampled`` when B (or A) must be interpolated onto it."""

    time: NDArray[np.float64]
    resampled: bool


def check_compatible(
    a: Trace, b: Trace, channels: Sequence[str], resample: bool = False
) -> tuple[list[str], Alignment]:
    """The channels to compare and the time alignment, or every incompatibility at once."""
    problems: list[str] = []
    if a.robot and b.robot and a.robot != b.robot:
        problems.append(f"different robots: A is '{a.robot}', B is '{b.robot}'")
    ja, jb = a.joints, b.joints
    only_a = [j for j in ja if j not in set(jb)]
    only_b = [j for j in jb if j not in set(ja)]
    if only_a or only_b:
        parts = []
        if only_a:
            parts.append(f"only in A: {_listing(only_a)}")
        if only_b:
            parts.append(f"only in B: {_listing(only_b)}")
        problems.append(f"different joint sets ({'; '.join(parts)})")

    tokens = parse_channels(channels)
    sel_a = select_channels(a.columns, tokens)
    sel_b = select_channels(b.columns, tokens)
    selected: list[str] = []
    chosen: set[str] = set()
    for token in tokens:
        in_a, in_b = sel_a[token], sel_b[token]
        if not in_a and not in_b:
            kind = "group" if token in GROUPS or token == ALL else "pattern"
            problems.append(
                f"{kind} '{token}' selects no channel in either trace (groups: "
                f"{', '.join([*GROUPS, ALL])}; or a glob such as 'tau/l_*')"
            )
            continue
        set_a, set_b = set(in_a), set(in_b)
        miss_b = [c for c in in_a if c not in set_b]
        miss_a = [c for c in in_b if c not in set_a]
        if miss_b:
            problems.append(f"channels missing from B: {_listing(miss_b)}")
        if miss_a:
            problems.append(f"channels missing from A: {_listing(miss_a)}")
        for c in in_a:
            if c in set_b and c not in chosen:
                chosen.add(c)
                selected.append(c)

    ta, tb = a.time, b.time
    same_base = len(ta) == len(tb) and bool(np.all(np.abs(ta - tb) <= TIME_ATOL))
    time = ta
    if not same_base:
        if not resample:
            problems.append(
                f"different time bases: A has {_time_base(ta)}, B has {_time_base(tb)} "
                "(use --resample to compare over the common interval)"
            )
        else:
            lo = max(ta[0], tb[0]) if len(ta) and len(tb) else 0.0
            hi = min(ta[-1], tb[-1]) if len(ta) and len(tb) else -1.0
            time = ta[(ta >= lo - TIME_ATOL) & (ta <= hi + TIME_ATOL)]
            if len(time) == 0:
                problems.append(
                    f"time bases do not overlap: A has {_time_base(ta)}, B has {_time_base(tb)}"
                )
    if problems:
        where = f"{a.path or 'A'} vs {b.path or 'B'}"
        raise IncompatibleTracesError(
            f"cannot compare {where}:\n" + "\n".join(f"  - {p}" for p in problems)
        )
    return selected, Alignment(time=time, resampled=not same_base)


def _aligned(trace: Trace, column: str, alignment: Alignment) -> NDArray[np.float64]:
    values = trace.array(column)
    if not alignment.resampled:
        return values
    # The trace whose times are the common base (A) keeps its samples exactly;
    # the other is interpolated (np.interp would spread a NaN neighbour).
    mask = (trace.time >= alignment.time[0] - TIME_ATOL) & (
        trace.time <= alignment.time[-1] + TIME_ATOL
    )
    own = trace.time[mask]
    if len(own) == len(alignment.time) and np.all(np.abs(own - alignment.time) <= TIME_ATOL):
        return values[mask]
    return np.interp(alignment.time, trace.time, values)


# --- statistics ---------------------------------------------------------------------


@dataclass(frozen=True)
class ChannelDiff:
    """Differences of one channel (units: the channel's; ``first_beyond``/``worst_time`` in s)."""

    name: str
    group: str
    max_abs: float
    rms: float
    max_rel: float
    score: float
    first_beyond: float | None
    n_beyond: int
    worst_time: float | None
    atol: float
    rtol: float

    @property
    def within(self) -> bool:
        return self.n_beyond == 0


@dataclass(frozen=True)
class GroupSummary:
    group: str
    channels: int
    beyond: int
    max_abs: float
    worst: str
    first_beyond: float | None

    @property
    def within(self) -> bool:
        return self.beyond == 0


@dataclass(frozen=True)
class ProvenanceDiff:
    key: str
    a: str
    b: str


@dataclass(frozen=True)
class EventDiff:
    """The i-th fired event of A and of B (``None`` when that run has fewer events)."""

    index: int
    a: dict[str, Any] | None
    b: dict[str, Any] | None

    def describe(self) -> str:
        def one(e: dict[str, Any] | None) -> str:
            return "none" if e is None else f"'{e.get('event', '')}' at {float(e['time']):.4f} s"

        return f"event #{self.index}: A {one(self.a)}, B {one(self.b)}"


def event_diffs(a: Trace, b: Trace) -> list[EventDiff]:
    """Events that differ by name, actions, or time (beyond :data:`TIME_ATOL`), pairwise
    in firing order. Informational: their effect on the motion is in the channels."""
    out = []
    for i in range(max(len(a.events), len(b.events))):
        ea = a.events[i] if i < len(a.events) else None
        eb = b.events[i] if i < len(b.events) else None
        if ea is not None and eb is not None:
            same = (
                ea.get("event") == eb.get("event")
                and ea.get("actions") == eb.get("actions")
                and abs(float(ea["time"]) - float(eb["time"])) <= TIME_ATOL
            )
            if same:
                continue
        out.append(EventDiff(i, ea, eb))
    return out


@dataclass(frozen=True)
class DiffReport:
    """Result of :func:`compare`: channels worst first, groups, provenance differences."""

    channels: list[ChannelDiff]
    groups: list[GroupSummary]
    provenance: list[ProvenanceDiff]
    time: tuple[float, float, int]  # first, last, number of samples compared
    resampled: bool
    a: str = "A"
    b: str = "B"
    events: list[EventDiff] = field(default_factory=list)

    @property
    def within(self) -> bool:
        return all(c.within for c in self.channels)

    @property
    def beyond(self) -> list[ChannelDiff]:
        return [c for c in self.channels if not c.within]

    @property
    def first_beyond(self) -> float | None:
        times = [c.first_beyond for c in self.channels if c.first_beyond is not None]
        return min(times) if times else None

    def channel(self, name: str) -> ChannelDiff:
        for c in self.channels:
            if c.name == name:
                return c
        from lqpscen.errors import unknown_name

        raise TraceError(unknown_name("compared channel", name, [c.name for c in self.channels]))

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (non-finite numbers as the strings ``"inf"``/``"nan"``)."""

        def num(x: float | None) -> float | str | None:
            if x is None:
                return None
            if math.isfinite(x):
                return x
            return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")

        return {
            "a": self.a,
            "b": self.b,
            "within_tolerance": self.within,
            "first_beyond": num(self.first_beyond),
            "time": {"first": self.time[0], "last": self.time[1], "samples": self.time[2]},
            "resampled": self.resampled,
            "groups": [
                {
                    "group": g.group,
                    "channels": g.channels,
                    "beyond": g.beyond,
                    "max_abs": num(g.max_abs),
                    "worst": g.worst,
                    "first_beyond": num(g.first_beyond),
                }
                for g in self.groups
            ],
            "channels": [
                {
                    "name": c.name,
                    "group": c.group,
                    "max_abs": num(c.max_abs),
                    "rms": num(c.rms),
                    "max_rel": num(c.max_rel),
                    "score": num(c.score),
                    "first_beyond": num(c.first_beyond),
                    "n_beyond": c.n_beyond,
                    "worst_time": num(c.worst_time),
                    "atol": c.atol,
                    "rtol": c.rtol,
                }
                for c in self.channels
            ],
            "provenance": [{"key": p.key, "a": p.a, "b": p.b} for p in self.provenance],
            "events": [{"index": e.index, "a": e.a, "b": e.b} for e in self.events],
        }


def channel_diff(
    name: str,
    time: NDArray[np.float64],
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    atol: float,
    rtol: float,
) -> ChannelDiff:
    """Statistics of one channel (definitions in the module docstring)."""
    both_nan = np.isnan(a) & np.isnan(b)
    with np.errstate(invalid="ignore", over="ignore"):
        d = np.where(both_nan, 0.0, np.abs(a - b))
        d = np.where(np.isnan(d), np.inf, d)  # NaN against a number
        s = np.where(both_nan, 0.0, np.fmax(np.abs(a), np.abs(b)))
        bound = atol + rtol * s
        rel = np.divide(d, s, out=np.zeros_like(d), where=s > 0)
        ratio = np.divide(d, bound, out=np.where(d > 0, np.inf, 0.0), where=bound > 0)
    beyond = d > bound
    n = len(d)
    if n == 0:
        return ChannelDiff(name, group_of(name), 0.0, 0.0, 0.0, 0.0, None, 0, None, atol, rtol)
    worst = int(np.argmax(ratio))
    n_beyond = int(beyond.sum())
    with np.errstate(over="ignore"):
        rms = float(np.sqrt(np.mean(d * d)))
    return ChannelDiff(
        name=name,
        group=group_of(name),
        max_abs=float(d.max()),
        rms=rms,
        max_rel=float(rel.max()),
        score=float(ratio[worst]),
        first_beyond=float(time[int(np.argmax(beyond))]) if n_beyond else None,
        n_beyond=n_beyond,
        worst_time=float(time[worst]) if d[worst] > 0 else None,
        atol=atol,
        rtol=rtol,
    )


def provenance_diffs(a: Trace, b: Trace) -> list[ProvenanceDiff]:
    """Provenance keys whose values differ (:data:`COMPARED_KEYS` first, then the others;
    the scenario text itself is left out, its hash says whether it changed)."""
    keys = list(COMPARED_KEYS)
    keys += sorted((set(a.metadata) | set(b.metadata)) - set(keys) - {"scenario_text"})
    out = []
    for key in keys:
        va, vb = a.metadata.get(key), b.metadata.get(key)
        if va is None and vb is None:
            continue
        if va != vb:
            absent = "(absent)"
            out.append(
                ProvenanceDiff(key, absent if va is None else va, absent if vb is None else vb)
            )
    return out


def compare(
    a: Trace,
    b: Trace,
    channels: str | Sequence[str] = DEFAULT_CHANNELS,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
    resample: bool = False,
) -> DiffReport:
    """Compare ``a`` against the reference ``b``; raises :class:`IncompatibleTracesError`."""
    selected, alignment = check_compatible(a, b, parse_channels(channels), resample)
    time = alignment.time
    diffs = []
    for name in selected:
        atol, rtol = tolerances.for_channel(name)
        diffs.append(
            channel_diff(
                name, time, _aligned(a, name, alignment), _aligned(b, name, alignment), atol, rtol
            )
        )
    diffs.sort(key=lambda c: (-c.score, -c.max_abs, c.name))
    groups: dict[str, list[ChannelDiff]] = {}
    for c in diffs:
        groups.setdefault(c.group, []).append(c)
    summaries = []
    for g, members in groups.items():
        worst = members[0]  # already sorted worst first
        firsts = [c.first_beyond for c in members if c.first_beyond is not None]
        summaries.append(
            GroupSummary(
                group=g,
                channels=len(members),
                beyond=sum(not c.within for c in members),
                max_abs=max(c.max_abs for c in members),
                worst=worst.name,
                first_beyond=min(firsts) if firsts else None,
            )
        )
    span = (float(time[0]), float(time[-1]), len(time)) if len(time) else (0.0, 0.0, 0)
    return DiffReport(
        channels=diffs,
        groups=summaries,
        provenance=provenance_diffs(a, b),
        time=span,
        resampled=alignment.resampled,
        a=str(a.path or "A"),
        b=str(b.path or "B"),
        events=event_diffs(a, b),
    )
