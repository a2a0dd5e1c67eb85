"""CSV export of a trace (PlotJuggler and spreadsheets open it; Parquet is the source)."""

from __future__ import annotations

import os
from pathlib import Path

import pyarrow as pa
import pyarrow.csv as pacsv

from lqpscen.trace.reader import Trace
from lqpscen.trace.writer import atomic_replace_path


def _field(name: str) -> str:
    """A header field, quoted (RFC 4180) only if it must be."""
    if any(ch in name for ch in ',"\n\r'):
        return '"' + name.replace('"', '""') + '"'
    return name


def export_csv(trace: Trace, path: str | os.PathLike[str]) -> Path:
    """Write ``trace`` as CSV (header = column names, one row per step), atomically.

    Floats are written by Arrow's shortest round-trip formatting, so reading the
    CSV back gives the same float64 values (``nan``, ``inf`` spelled so). Metadata
    and events are not in the CSV.
    """
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    table = trace.to_arrow()
    plain = pa.Table.from_arrays(table.columns, names=table.column_names)
    tmp = atomic_replace_path(out)
    try:
        # Arrow always quotes the header; write it plainly where possible (some tools
        # show the quotes as part of the name).
        with tmp.open("wb") as f:
            header = ",".join(_field(n) for n in table.column_names)
            f.write((header + "\n").encode("utf-8"))
            pacsv.write_csv(plain, f, pacsv.WriteOptions(include_header=False))
        os.replace(tmp, out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return out
