"""Reading a trace: :class:`Trace`, from a trace file or a run directory.

A run directory holds ``trace.parquet``, ``summary.json``, ``recording.rrd``
and ``plots/``; :meth:`Trace.load` accepts either the directory or the file.
Anything that is not a complete lqpscen trace raises :class:`TraceError` naming
the path and what is wrong, never a pyarrow exception. Page checksums are
verified where the file has them (every trace lqpscen writes; older files without
them still load): a trace damaged on disk is an error naming the file.

A run directory with a journal but no ``trace.parquet`` is a run that was killed
(or is still running): loading it is an error that names the command that writes
its trace, ``lqpscen recover RUN`` (nothing is written into a run directory by
reading it). A journal file named explicitly is read as far as it is intact
(:func:`lqpscen.trace.journal.read_journal`), e.g. to look at a live run.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from numpy.typing import NDArray

from lqpscen.errors import TraceError, unknown_name
from lqpscen.trace.columns import (
    FORMAT_VERSION,
    META_EVENTS,
    META_FORMAT,
    META_METADATA,
    TIME,
    joints_of,
)
from lqpscen.trace.journal import JOURNAL_FILE, is_journal, read_journal
from lqpscen.trace.writer import build_table, write_table_atomically

TRACE_FILE = "trace.parquet"


def resolve_trace_path(path: str | os.PathLike[str]) -> Path:
    """``path`` itself if it is a file, ``path/trace.parquet`` if it is a run directory."""
    p = Path(path)
    if p.is_dir():
        p = p / TRACE_FILE
        if not p.is_file():
            if (p.parent / JOURNAL_FILE).is_file():
                raise TraceError(
                    f"{path}: run directory has no {TRACE_FILE}, only the journal "
                    f"{JOURNAL_FILE} of a run that was killed (or is still running); "
                    f"write its trace with `lqpscen recover {path}`"
                )
            raise TraceError(f"{path}: run directory has no {TRACE_FILE}")
        return p
    if not p.exists():
        raise TraceError(f"{path}: no such trace file or run directory")
    return p


class Trace:
    """A trace in memory: named float64 columns of equal length, metadata, events.

    Attributes: ``time`` (s), ``columns`` (names in file order), ``metadata``
    (``{str: str}``, also as ``provenance``), ``events`` (list of
    ``{time, event, actions}``), ``path`` (where it was loaded from, if anywhere).
    """

    def __init__(
        self,
        data: Mapping[str, NDArray[np.float64]],
        metadata: Mapping[str, str] | None = None,
        events: Sequence[Mapping[str, Any]] = (),
        path: Path | None = None,
    ) -> None:
        where = f"{path}: " if path else ""
        if TIME not in data:
            raise TraceError(f"{where}trace has no 'time' column")
        self._data: dict[str, NDArray[np.float64]] = {
            k: np.asarray(v, dtype=np.float64) for k, v in data.items()
        }
        n = len(self._data[TIME])
        uneven = [k for k, v in self._data.items() if v.shape != (n,)]
        if uneven:
            raise TraceError(f"{where}columns of another length than 'time' ({n}): {uneven[:5]}")
        dt = np.diff(self._data[TIME])
        if np.any(~(dt > 0)):
            row = int(np.argmax(~(dt > 0))) + 1
            raise TraceError(f"{where}'time' is not strictly increasing at row {row}")
        self.columns: tuple[str, ...] = tuple(self._data)
        self.metadata: dict[str, str] = dict(metadata or {})
        self.events: list[dict[str, Any]] = [dict(e) for e in events]
        self.path = path

    # --- loading -----------------------------------------------------------------

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Trace:
        """Load a trace file or a run directory's ``trace.parquet`` (see the module
        docstring for journals)."""
        file = resolve_trace_path(path)
        if is_journal(file):
            journal = read_journal(file)
            return cls(journal.columns_data(), journal.metadata, journal.events, file)
        try:
            table = pq.read_table(file, page_checksum_verification=True)
        except (pa.ArrowException, OSError, ValueError) as exc:
            if "checksum" in str(exc).lower():
                raise TraceError(
                    f"{file}: corrupt: a page checksum does not match, the file was damaged "
                    f"after it was written: {exc}"
                ) from exc
            raise TraceError(
                f"{file}: not a readable Parquet file (corrupt or truncated?): {exc}"
            ) from exc
        return cls.from_table(table, file)

    @classmethod
    def from_table(cls, table: pa.Table, path: Path | None = None) -> Trace:
        where = str(path) if path else "<table>"
        raw = table.schema.metadata or {}
        meta = {k.decode("utf-8", "replace"): v.decode("utf-8", "replace") for k, v in raw.items()}
        fmt = meta.get(META_FORMAT)
        if fmt is None:
            raise TraceError(
                f"{where}: a Parquet file but not a lqpscen trace (no '{META_FORMAT}' key)"
            )
        if fmt != FORMAT_VERSION:
            raise TraceError(
                f"{where}: lqpscen trace format {fmt!r} is not supported (this lqpscen reads "
                f"{FORMAT_VERSION!r})"
            )
        try:
            metadata = json.loads(meta.get(META_METADATA, "{}"))
            events = json.loads(meta.get(META_EVENTS, "[]"))
        except json.JSONDecodeError as exc:
            raise TraceError(f"{where}: trace metadata is not valid JSON: {exc}") from exc
        if not isinstance(metadata, dict) or not isinstance(events, list):
            raise TraceError(f"{where}: trace metadata has the wrong shape")
        not_float = [f.name for f in table.schema if f.type != pa.float64()]
        if not_float:
            raise TraceError(f"{where}: columns that are not float64: {not_float[:5]}")
        try:
            data = {name: table.column(name).to_numpy() for name in table.column_names}
        except (pa.ArrowException, ValueError) as exc:
            raise TraceError(f"{where}: columns cannot be read: {exc}") from exc
        return cls(data, {str(k): str(v) for k, v in metadata.items()}, events, path)

    # --- access --------------------------------------------------------------------

    @property
    def time(self) -> NDArray[np.float64]:
        return self._data[TIME]

    @property
    def provenance(self) -> dict[str, str]:
        return self.metadata

    def __len__(self) -> int:
        return len(self._data[TIME])

    def __contains__(self, name: object) -> bool:
        return name in self._data

    def array(self, name: str) -> NDArray[np.float64]:
        """One column (a read-only view; copy it to modify)."""
        try:
            out = self._data[name]
        except KeyError:
            where = f" in {self.path}" if self.path else ""
            raise TraceError(unknown_name("trace column", name, self.columns) + where) from None
        view = out.view()
        view.flags.writeable = False
        return view

    def group(self, prefix: str) -> dict[str, NDArray[np.float64]]:
        """Columns under ``prefix`` keyed by the rest of their name: ``group("tau")["l_knee"]``."""
        head = prefix.rstrip("/") + "/"
        return {c[len(head) :]: self.array(c) for c in self.columns if c.startswith(head)}

    @property
    def joints(self) -> list[str]:
        """Joint names: the ``joints`` metadata (JSON list) if present, else the ``q/`` columns."""
        if "joints" in self.metadata:
            try:
                joints = json.loads(self.metadata["joints"])
            except json.JSONDecodeError:
                joints = None
            if isinstance(joints, list):
                return [str(j) for j in joints]
        return joints_of(self.columns, "q") or joints_of(self.columns, "tau")

    @property
    def robot(self) -> str:
        return self.metadata.get("robot", "")

    def subset(self, columns: Sequence[str]) -> Trace:
        """A trace with ``time`` and the given columns only (metadata and events kept)."""
        keep = [TIME, *[c for c in columns if c != TIME]]
        return Trace(
            {c: self._data[c] for c in keep if c in self._data}, self.metadata, self.events
        )

    def to_arrow(self) -> pa.Table:
        arrays = [self._data[c] for c in self.columns]
        return build_table(self.columns, arrays, self.metadata, self.events)

    def to_pandas(self) -> Any:
        """A ``pandas.DataFrame`` (pandas is not a dependency of lqpscen; install it to use this)."""
        try:
            import pandas  # noqa: F401
        except ImportError:
            raise TraceError(
                "Trace.to_pandas needs pandas, which is not installed "
                "(pip install pandas, or use Trace.to_arrow() / Trace.array())"
            ) from None
        return self.to_arrow().to_pandas()

    def write(self, path: str | os.PathLike[str]) -> Path:
        """Write this trace atomically (same format as :class:`~lqpscen.trace.writer.TraceWriter`)."""
        out = Path(path)
        write_table_atomically(self.to_arrow(), out)
        return out
