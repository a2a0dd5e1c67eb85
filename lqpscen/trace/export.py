"""CSV export of a trace (PlotJuggler and spreadsheets open it; Parquet is the source)."""

from __future__ import annotations

import os
from pathlib import Path

import pyarrow as pa
import pyarrow.csv as pacsv

from lqpscen.trace.reader import Trace
from lqpscen.trace.writer import atomic_replace_path


def export_csv(trace: Trace, path: str | os.PathLike[str]) -> Path:
    """Write ``trace`` as CSV (header = column names, one row per step), atomically.

    Floats are written by Arrow's shortest round-trip formatting, so reading the
    CSV back gives the same float64 values. Metadata and events are not in the CSV.
    """
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    table = trace.to_arrow()
    plain = pa.Table.from_arrays(table.columns, names=table.column_names)
    tmp = atomic_replace_path(out)
    try:
        pacsv.write_csv(plain, tmp)
        os.replace(tmp, out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return out
