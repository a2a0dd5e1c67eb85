"""Golden traces: pinning a scenario's motion down so that a regression fails CI.

A golden directory holds ``<name>.parquet`` per scenario (a trace without its
timing columns) and one ``tolerances.toml`` (written with
:data:`~lqpscen.trace.diff.DEFAULT_TOLERANCES` the first time a golden trace is
stored there, then the user's to edit).

What a golden failure means
---------------------------
:func:`check_golden` compares a fresh trace with the stored one by
:func:`lqpscen.trace.diff.compare` over every channel group both have
(torques, joint positions and velocities, base, CoM, ZMP, forces, tasks,
frames, objects, contacts; not the solver's status, iterations or timings):

- ``ok``: every channel within tolerance;
- ``beyond``: the motion changed more than the tolerances allow. Either the
  change is intended (a gain, a weight, the controller) — then rewrite the
  golden trace (``lqpscen golden ... --update``, or ``pytest
  --lqpscen-update-golden``) and commit it with the change, reading what the
  update prints — or it is a regression, and the table's first-divergence time
  says when it starts;
- ``incompatible``: the golden trace cannot be compared (other robot, other
  joints, channels added or removed, another duration or control period);
  updating is the only way forward, and the message says exactly what differs;
- ``missing``: no golden trace of that name yet; create it with an update.

Why the defaults are stable across machines
-------------------------------------------
PIQP picks an AVX2 or AVX-512 build at import and BLAS libraries differ; both
change results in the last bits. Measured here: one dense QP solved by the AVX2
and by the generic build differs by 1e-13 relative; in a closed loop of such
QPs (a 6-joint toy, 0.8 s at 1 kHz) the torques differ by up to 1.1e-8 N·m,
because each build stops its iterations at a slightly different point within
the solver's own tolerance. A controller that keeps the robot stable contracts
such differences; an unstable or switching one (contacts making and breaking,
a fall) amplifies them like ``e^{λt}``, and no tolerance survives a long enough
horizon. The default tolerances (1e-3 N·m + 1e-4 relative on torques, 1e-5 rad
on positions, ...) sit five orders of magnitude above the measured build
differences and well below what a 1 % change of a gain does; golden durations
should stay short (one to a few seconds, ending before any contact switch that
is not part of the plan) so that the amplified differences stay
below them. ``tests/trace/test_golden.py`` checks both claims: a QP-controlled
loop solved by PIQP's AVX2 and generic builds passes, a chaotic system
perturbed at 1e-12 passes over a short horizon and fails over a long one.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from lqpscen.errors import IncompatibleTracesError, TraceError
from lqpscen.trace.columns import GROUPS, TIME, TIMING_COLUMNS, group_of
from lqpscen.trace.diff import (
    DEFAULT_TOLERANCES,
    DiffReport,
    Tolerances,
    compare,
    load_tolerances,
)
from lqpscen.trace.reader import Trace
from lqpscen.trace.render import report_text
from lqpscen.trace.writer import atomic_replace_path

TOLERANCE_FILE = "tolerances.toml"
SUFFIX = ".parquet"

#: Groups a golden check never compares: they describe the solver, not the motion.
NOT_COMPARED = ("solver",)

Status = Literal["ok", "beyond", "incompatible", "missing"]

_EXIT = {"ok": 0, "beyond": 1, "missing": 1, "incompatible": 2}


def golden_path(golden_dir: str | os.PathLike[str], name: str) -> Path:
    if not name or "/" in name or "\\" in name or name.startswith("."):
        raise TraceError(f"invalid golden name {name!r} (a plain file stem such as 'stand')")
    return Path(golden_dir) / f"{name}{SUFFIX}"


def golden_tolerances(golden_dir: str | os.PathLike[str]) -> Tolerances:
    """The directory's ``tolerances.toml``, or the defaults if it has none."""
    path = Path(golden_dir) / TOLERANCE_FILE
    return load_tolerances(path) if path.is_file() else DEFAULT_TOLERANCES


def _compared_groups(*traces: Trace) -> list[str]:
    present = {
        group_of(c) for t in traces for c in t.columns if c != TIME and c not in TIMING_COLUMNS
    }
    order = [g for g in GROUPS if g in present] + sorted(present - set(GROUPS))
    return [g for g in order if g not in NOT_COMPARED]


def _channels(groups: Sequence[str]) -> list[str]:
    # Groups outside GROUPS (an unknown prefix) are selected by glob.
    return [g if g in GROUPS else f"{g}/*" for g in groups]


@dataclass(frozen=True)
class GoldenResult:
    """Outcome of one golden check; ``exit_code`` follows ``lqpscen diff`` (0, 1, 2)."""

    name: str
    status: Status
    path: Path
    report: DiffReport | None = None
    message: str = ""

    @property
    def passed(self) -> bool:
        return self.status == "ok"

    @property
    def exit_code(self) -> int:
        return _EXIT[self.status]

    def line(self) -> str:
        """One line for the ``golden`` command's output."""
        if self.status == "ok" and self.report is not None:
            return f"{self.name}: ok ({len(self.report.channels)} channels within tolerance)"
        if self.status == "beyond" and self.report is not None:
            r = self.report
            worst = r.channels[0]
            return (
                f"{self.name}: FAILED, {len(r.beyond)} of {len(r.channels)} channels beyond "
                f"tolerance from t = {r.first_beyond:.4f} s (worst {worst.name}, "
                f"max abs {worst.max_abs:.3g})"
            )
        if self.status == "missing":
            return f"{self.name}: MISSING golden trace {self.path}"
        return f"{self.name}: INCOMPATIBLE with {self.path}"

    def explain(self, top: int = 20) -> str:
        """The line, the details (diff table or what differs) and how to update."""
        parts = [self.line()]
        if self.report is not None and self.status == "beyond":
            parts.append(report_text(self.report, top))
        if self.message:
            parts.append(self.message)
        if self.status != "ok":
            parts.append(
                "if the change is intended, rewrite the golden trace with "
                "`lqpscen golden ... --update` or `pytest --lqpscen-update-golden` "
                "and commit it"
            )
        return "\n".join(parts)


def check_golden(
    trace: Trace,
    golden_dir: str | os.PathLike[str],
    name: str,
    tolerances: Tolerances | None = None,
) -> GoldenResult:
    """Compare ``trace`` with ``<golden_dir>/<name>.parquet`` (see the module docstring).

    ``tolerances`` default to the directory's ``tolerances.toml``, else
    :data:`DEFAULT_TOLERANCES`. A golden file that is unreadable raises
    :class:`TraceError`; every other outcome is a :class:`GoldenResult`.
    """
    path = golden_path(golden_dir, name)
    if not path.exists():
        return GoldenResult(name, "missing", path, message=f"no golden trace at {path}")
    golden = Trace.load(path)
    tol = tolerances if tolerances is not None else golden_tolerances(golden_dir)
    try:
        report = compare(trace, golden, _channels(_compared_groups(trace, golden)), tol)
    except IncompatibleTracesError as exc:
        return GoldenResult(name, "incompatible", path, message=str(exc))
    return GoldenResult(name, "ok" if report.within else "beyond", path, report)


def _summary(trace: Trace) -> str:
    t = trace.time
    span = f"[{t[0]:.6g}, {t[-1]:.6g}] s" if len(t) else "no steps"
    return f"{len(t)} steps over {span}, {len(trace.columns) - 1} channels"


def update_golden(trace: Trace, golden_dir: str | os.PathLike[str], name: str) -> str:
    """(Re)write ``<golden_dir>/<name>.parquet`` atomically; returns what changed, as text.

    The stored trace drops the timing columns (they differ on every run). The
    directory's ``tolerances.toml`` is created with the defaults if missing.
    """
    directory = Path(golden_dir)
    path = golden_path(directory, name)
    stored = trace.subset([c for c in trace.columns if c not in TIMING_COLUMNS])
    lines: list[str] = []
    if not path.exists():
        lines.append(f"{name}: created golden trace {path} ({_summary(stored)})")
    else:
        try:
            old = Trace.load(path)
        except TraceError as exc:
            old = None
            lines.append(f"{name}: replaced unreadable golden trace {path} ({exc})")
        if old is not None:
            lines += _changes(name, path, stored, old, golden_tolerances(directory))
    directory.mkdir(parents=True, exist_ok=True)
    stored.write(path)
    tol_path = directory / TOLERANCE_FILE
    if not tol_path.exists():
        tmp = atomic_replace_path(tol_path)
        tmp.write_text(
            DEFAULT_TOLERANCES.to_toml(
                "Tolerances of the golden traces in this directory (lqpscen.trace.diff).\n"
                "A channel fails when |new - golden| > atol + rtol * max(|new|, |golden|).\n"
                "Units are each group's: N·m (tau), rad (q), rad/s (v), m, N (forces)."
            ),
            encoding="utf-8",
        )
        os.replace(tmp, tol_path)
        lines.append(f"wrote default tolerances to {tol_path}")
    return "\n".join(lines)


def _changes(name: str, path: Path, new: Trace, old: Trace, tol: Tolerances) -> list[str]:
    groups = _compared_groups(new, old)
    try:
        exact = compare(new, old, _channels(groups), Tolerances(atol=0.0, rtol=0.0))
    except IncompatibleTracesError as exc:
        return [f"{name}: replaced incompatible golden trace {path} ({_summary(new)}); {exc}"]
    changed = exact.beyond
    if not changed:
        return [f"{name}: unchanged, bit-identical to {path}"]
    within = compare(new, old, _channels(groups), tol)
    lines = [
        f"{name}: updated {path}: {len(changed)} of {len(exact.channels)} channels changed, "
        f"{len(within.beyond)} beyond tolerance"
    ]
    for c in within.channels[:10]:
        if c.max_abs == 0:
            break
        first = f", first beyond at {c.first_beyond:.4f} s" if c.first_beyond is not None else ""
        lines.append(f"  {c.name}: max abs {c.max_abs:.3g}{first}")
    for p in within.provenance:
        lines.append(f"  provenance {p.key}: {p.b!r} -> {p.a!r}")
    return lines


def run_golden(
    trace: Trace,
    golden_dir: str | os.PathLike[str],
    name: str,
    update: bool = False,
    tolerances: Tolerances | None = None,
) -> tuple[GoldenResult | None, str]:
    """What the ``golden`` command does for one scenario's trace.

    Returns ``(result, text)``: when checking, the result and its one-line
    verdict plus the diff table if it failed; when updating, ``None`` and the
    text of what changed.
    """
    if update:
        return None, update_golden(trace, golden_dir, name)
    result = check_golden(trace, golden_dir, name, tolerances)
    return result, result.line() if result.passed else result.explain()
