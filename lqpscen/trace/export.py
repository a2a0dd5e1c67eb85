"""CSV export of a trace (PlotJuggler and spreadsheets open it; Parquet is the source).

An export never destroys what it exports: the output may not be (by any path:
symlinks, ``..``, a hard link) one of the run's sources, :func:`run_sources`
(``trace.parquet``, the journal, ``summary.json``), and an existing file is only
replaced when asked (``overwrite``). The CSV is written under a unique temporary
name, fsync'd and renamed (:mod:`lqpscen.trace.durable`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import BinaryIO

import pyarrow as pa
import pyarrow.csv as pacsv

from lqpscen.errors import TraceError
from lqpscen.trace.durable import write_atomically
from lqpscen.trace.journal import JOURNAL_FILE
from lqpscen.trace.reader import TRACE_FILE, Trace

#: The files of a run directory that the rest derives from: never an export's output.
SOURCE_FILES: tuple[str, ...] = (TRACE_FILE, JOURNAL_FILE, "summary.json")


def run_sources(trace_file: str | os.PathLike[str]) -> list[Path]:
    """The sources an export must not overwrite: ``trace_file`` and the
    :data:`SOURCE_FILES` beside it (its run directory's), whether they exist or not."""
    file = Path(trace_file)
    return [file, *(file.parent / name for name in SOURCE_FILES if name != file.name)]


def _same(a: Path, b: Path) -> bool:
    """Whether ``a`` and ``b`` name the same file: same resolved path (symlinks,
    ``..``) or, both existing, the same inode (hard links, case-insensitive names)."""
    try:
        if a.resolve() == b.resolve():
            return True
    except (OSError, RuntimeError):  # a symlink loop: it names no file
        return False
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist
        return False


def check_target(target: str | os.PathLike[str], sources: list[Path]) -> None:
    """A :class:`TraceError` naming ``target`` if it is a directory or one of ``sources``."""
    out = Path(target)
    for source in sources:
        if _same(out, source):
            raise TraceError(
                f"{out}: is the run's source {source} (an export never overwrites its "
                "source); choose another output file"
            )
    if out.is_dir():
        raise TraceError(f"{out}: is a directory; give the output file's name")


def _field(name: str) -> str:
    """A header field, quoted (RFC 4180) only if it must be."""
    if any(ch in name for ch in ',"\n\r'):
        return '"' + name.replace('"', '""') + '"'
    return name


def export_csv(trace: Trace, path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
    """Write ``trace`` as CSV (header = column names, one row per step), atomically.

    Floats are written by Arrow's shortest round-trip formatting, so reading the
    CSV back gives the same float64 values (``nan``, ``inf`` spelled so). Metadata
    and events are not in the CSV. ``path`` may not be one of the run's sources
    (:func:`run_sources` of ``trace.path``) and is replaced only with ``overwrite``;
    either refusal is a :class:`TraceError` naming it.
    """
    out = Path(path)
    if trace.path is not None:
        check_target(out, run_sources(trace.path))
    elif out.is_dir():
        raise TraceError(f"{out}: is a directory; give the output file's name")
    if not overwrite and os.path.lexists(out):
        raise TraceError(f"{out}: exists; not overwritten (--overwrite replaces it)")
    table = trace.to_arrow()
    plain = pa.Table.from_arrays(table.columns, names=table.column_names)

    def write(f: BinaryIO) -> None:
        # Arrow always quotes the header; write it plainly where possible (some tools
        # show the quotes as part of the name).
        header = ",".join(_field(n) for n in table.column_names)
        f.write((header + "\n").encode("utf-8"))
        pacsv.write_csv(plain, f, pacsv.WriteOptions(include_header=False))

    return write_atomically(out, write, overwrite=overwrite)
