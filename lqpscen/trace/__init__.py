"""The columnar trace of a run: its format, writer, reader, diff and golden checks.

Column names and metadata keys: :mod:`lqpscen.trace.columns`; every row is built by
:class:`TraceRecorder` (:mod:`lqpscen.trace.recorder`); while a run goes its trace
streams to a journal (:mod:`lqpscen.trace.journal`), from which :func:`recover_run`
writes a killed run's trace. Every run's torque continuity (``summary.json``'s
``continuity``) is measured on its trace by :func:`continuity_of`
(:mod:`lqpscen.trace.continuity`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from lqpscen.lazy import lazy_exports

if TYPE_CHECKING:
    from lqpscen.trace.continuity import Continuity, continuity_of
    from lqpscen.trace.diff import (
        DEFAULT_TOLERANCES,
        DiffReport,
        Tolerance,
        Tolerances,
        compare,
        load_tolerances,
    )
    from lqpscen.trace.export import export_csv
    from lqpscen.trace.golden import GoldenResult, check_golden, run_golden, update_golden
    from lqpscen.trace.journal import JOURNAL_FILE, read_journal
    from lqpscen.trace.provenance import collect_provenance
    from lqpscen.trace.reader import TRACE_FILE, Trace
    from lqpscen.trace.recorder import TraceRecorder, TraceSchema
    from lqpscen.trace.recover import Recovery, recover_run
    from lqpscen.trace.writer import TraceWriter

#: where each name of the package lives; imported on first use (PEP 562), so that a
#: module that needs one part of the trace (a run writing its trace) does not import
#: the others (the golden checks and their rich console, the diff)
_WHERE = {
    "Continuity": "continuity",
    "continuity_of": "continuity",
    "DEFAULT_TOLERANCES": "diff",
    "DiffReport": "diff",
    "Tolerance": "diff",
    "Tolerances": "diff",
    "compare": "diff",
    "load_tolerances": "diff",
    "export_csv": "export",
    "GoldenResult": "golden",
    "check_golden": "golden",
    "run_golden": "golden",
    "update_golden": "golden",
    "JOURNAL_FILE": "journal",
    "read_journal": "journal",
    "collect_provenance": "provenance",
    "TRACE_FILE": "reader",
    "Trace": "reader",
    "TraceRecorder": "recorder",
    "TraceSchema": "recorder",
    "Recovery": "recover",
    "recover_run": "recover",
    "TraceWriter": "writer",
}


__getattr__, __dir__ = lazy_exports(
    globals(), {name: f"lqpscen.trace.{module}" for name, module in _WHERE.items()}
)

__all__ = [
    "DEFAULT_TOLERANCES",
    "JOURNAL_FILE",
    "TRACE_FILE",
    "Continuity",
    "DiffReport",
    "GoldenResult",
    "Recovery",
    "Tolerance",
    "Tolerances",
    "Trace",
    "TraceRecorder",
    "TraceSchema",
    "TraceWriter",
    "check_golden",
    "collect_provenance",
    "compare",
    "continuity_of",
    "export_csv",
    "load_tolerances",
    "read_journal",
    "recover_run",
    "run_golden",
    "update_golden",
]
