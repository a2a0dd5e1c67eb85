"""The columnar trace of a run: its format, writer, reader, diff and golden checks.

Column names and metadata keys: :mod:`lqpscen.trace.columns`; every row is built by
:class:`TraceRecorder` (:mod:`lqpscen.trace.recorder`).
"""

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
from lqpscen.trace.provenance import collect_provenance
from lqpscen.trace.reader import TRACE_FILE, Trace
from lqpscen.trace.recorder import TraceRecorder, TraceSchema
from lqpscen.trace.writer import TraceWriter

__all__ = [
    "DEFAULT_TOLERANCES",
    "TRACE_FILE",
    "DiffReport",
    "GoldenResult",
    "Tolerance",
    "Tolerances",
    "Trace",
    "TraceRecorder",
    "TraceSchema",
    "TraceWriter",
    "check_golden",
    "collect_provenance",
    "compare",
    "export_csv",
    "load_tolerances",
    "run_golden",
    "update_golden",
]
