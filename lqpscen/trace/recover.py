"""Recovering a killed run: its journal becomes the ``trace.parquet`` the run did not write.

:func:`recover_run` reads ``RUN/trace.journal`` by the recovery rule of
:mod:`lqpscen.trace.journal` (everything up to the first incomplete or damaged
frame), writes ``RUN/trace.parquet`` from it (the same schema, metadata and columns
as a finished run's, written durably and never over an existing file), then removes
the journal. The cases:

- a journal and no trace: recovered;
- a journal that a live process still writes (its lock is held): refused, the run
  is not dead;
- a trace and a journal whose rows the trace holds (the run was killed after its
  trace was renamed into place, before the journal was removed): the journal is
  a leftover and is removed;
- a trace and a journal that it does not hold: refused, naming both; nothing is
  overwritten;
- a trace and no journal: nothing to do;
- neither: a :class:`TraceError`.

``summary.json`` is the run's, not the trace's: ``lqpscen recover`` writes it
(``lqpscen.commands.recover``).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from lqpscen.errors import TraceError
from lqpscen.trace.durable import fsync_directory
from lqpscen.trace.journal import JOURNAL_FILE, Journal, journal_in_use, read_journal
from lqpscen.trace.reader import TRACE_FILE, Trace
from lqpscen.trace.writer import build_table, write_table_atomically

Action = Literal["recovered", "removed_leftover_journal", "nothing_to_do"]


@dataclass(frozen=True)
class Recovery:
    """What :func:`recover_run` did in ``run``: ``action``, the run's ``trace`` (loaded
    from ``trace_path``), and for a recovery the journal's ``dropped_bytes`` and why
    reading stopped there (``stopped``, empty when nothing was dropped)."""

    run: Path
    action: Action
    trace_path: Path
    trace: Trace
    journal_rows: int = 0
    dropped_bytes: int = 0
    stopped: str = ""


def _holds(trace: Trace, journal: Journal) -> bool:
    """Whether ``trace`` has the journal's columns and metadata and begins with its rows,
    bit for bit (then the journal says nothing the trace does not)."""
    if trace.columns != journal.columns or trace.metadata != journal.metadata:
        return False
    n = len(journal)
    if len(trace) < n:
        return False
    return all(
        trace.array(c)[:n].tobytes() == journal.rows[:, i].tobytes()
        for i, c in enumerate(journal.columns)
    )


def recover_run(run: str | os.PathLike[str]) -> Recovery:
    """Turn ``run``'s journal (a run directory, or the journal in one) into its trace."""
    path = Path(run)
    directory = path.parent if path.name == JOURNAL_FILE and path.is_file() else path
    if not directory.is_dir():
        raise TraceError(f"{run}: no such run directory")
    journal_path, trace_path = directory / JOURNAL_FILE, directory / TRACE_FILE
    has_trace = trace_path.exists()
    if not journal_path.exists():
        if has_trace:
            return Recovery(directory, "nothing_to_do", trace_path, Trace.load(trace_path))
        raise TraceError(
            f"{directory}: neither {TRACE_FILE} nor a journal {JOURNAL_FILE}: nothing to recover"
        )
    if journal_in_use(journal_path):
        journal = read_journal(journal_path)
        pid = f" (pid {journal.pid})" if journal.pid is not None else ""
        raise TraceError(
            f"{journal_path}: a running lqpscen{pid} is writing it; the run is not over "
            "(wait for it, or stop it, then recover)"
        )
    journal = read_journal(journal_path)
    if has_trace:
        trace = Trace.load(trace_path)
        if not _holds(trace, journal):
            raise TraceError(
                f"{directory}: has both {TRACE_FILE} ({len(trace)} rows) and a journal "
                f"{JOURNAL_FILE} ({len(journal)} rows) that is not part of it; move one "
                "of them away, nothing was changed"
            )
        _remove(journal_path)
        return Recovery(
            directory, "removed_leftover_journal", trace_path, trace, journal_rows=len(journal)
        )
    data = journal.columns_data()
    table = build_table(journal.columns, list(data.values()), journal.metadata, journal.events)
    write_table_atomically(table, trace_path, overwrite=False)
    _remove(journal_path)
    return Recovery(
        directory,
        "recovered",
        trace_path,
        Trace.load(trace_path),
        journal_rows=len(journal),
        dropped_bytes=journal.dropped_bytes,
        stopped=journal.stopped,
    )


def _remove(path: Path) -> None:
    path.unlink()
    fsync_directory(path.parent)
