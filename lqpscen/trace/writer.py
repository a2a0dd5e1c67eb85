"""Writing a trace from the control loop: cheap appends, one atomic write at the end.

Rows go into preallocated row-major chunks (``chunk_rows × ncols`` float64), so
an append is one contiguous copy of ``ncols`` numbers (2–3 µs per row of 178
columns here; a column-major chunk made it a strided copy, several times slower)
and never reallocates what was written before. Pass rows as float64 arrays in
column order from the loop: a dict row costs a lookup per value (about 55 µs for
178 values). :meth:`TraceWriter.write` concatenates the filled part of the
chunks into a Parquet file under a temporary name in the destination directory
fsync'd, and renames it, so a reader never sees a half-written file and a power
cut leaves the old file or the new one (:mod:`lqpscen.trace.durable`). It may be
called at any time (a run that stops early writes what it has) and more than once.

Parquet pages carry CRC checksums (``write_page_checksum``), which the reader
verifies: a trace damaged on disk is an error, not different numbers.
"""

from __future__ import annotations

import json
import os
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from numpy.typing import ArrayLike, NDArray

from lqpscen.errors import TraceError, unknown_name
from lqpscen.trace.columns import FORMAT_VERSION, META_EVENTS, META_FORMAT, META_METADATA, TIME
from lqpscen.trace.durable import unique_temp_path, write_atomically


def atomic_replace_path(path: Path) -> Path:
    """A fresh temporary sibling of ``path`` (same directory, so :func:`os.replace` is
    atomic), unique per process and call (:func:`lqpscen.trace.durable.unique_temp_path`)."""
    return unique_temp_path(path)


def write_table_atomically(
    table: pa.Table, path: Path, compression: str = "zstd", *, overwrite: bool = True
) -> None:
    """Write ``table`` to ``path`` as Parquet with page checksums, through a unique
    temporary name, fsync'd, and a rename (:func:`lqpscen.trace.durable.write_atomically`)."""
    write_atomically(
        path,
        lambda f: pq.write_table(table, f, compression=compression, write_page_checksum=True),
        overwrite=overwrite,
    )


def _check_event(event: Mapping[str, Any]) -> dict[str, Any]:
    missing = [k for k in ("time", "event", "actions") if k not in event]
    if missing:
        raise TraceError(
            f"trace event {dict(event)!r} lacks {', '.join(missing)} "
            "(an event is {time, event, actions})"
        )
    out = dict(event)
    out["time"] = float(out["time"])
    try:
        json.dumps(out)
    except TypeError as exc:
        raise TraceError(f"trace event {out!r} is not JSON-serialisable: {exc}") from exc
    return out


def build_table(
    columns: Sequence[str],
    arrays: Sequence[NDArray[np.float64]],
    metadata: Mapping[str, str],
    events: Sequence[Mapping[str, Any]],
) -> pa.Table:
    """The Arrow table of a trace: float64 columns and the lqpscen schema metadata."""
    schema_meta = {
        META_FORMAT: FORMAT_VERSION,
        META_METADATA: json.dumps(dict(metadata), sort_keys=True),
        META_EVENTS: json.dumps([dict(e) for e in events], allow_nan=True),
    }
    schema = pa.schema([pa.field(c, pa.float64()) for c in columns], metadata=schema_meta)
    return pa.Table.from_arrays([pa.array(a, type=pa.float64()) for a in arrays], schema=schema)


class EventLog(list[dict[str, Any]]):
    """The events that fired, ``{time, event, actions}`` each; checked on append."""

    def append(self, event: Mapping[str, Any]) -> None:  # type: ignore[override]
        super().append(_check_event(event))


class TraceWriter:
    """Collects one row per control step and writes the trace file.

    ``columns`` are the trace's column names (see :mod:`lqpscen.trace.columns`),
    ``time`` among them; ``metadata`` the run's provenance and description
    (``{str: str}``, typically :func:`~lqpscen.trace.provenance.collect_provenance`).
    Missing values (a dict row without some column) are NaN.
    """

    def __init__(
        self,
        columns: Sequence[str],
        metadata: Mapping[str, str],
        *,
        chunk_rows: int = 4096,
    ) -> None:
        self.columns: tuple[str, ...] = tuple(columns)
        counts = Counter(self.columns)
        dupes = sorted(c for c, n in counts.items() if n > 1)
        if dupes:
            raise TraceError(f"trace columns repeat: {', '.join(dupes)}")
        if TIME not in counts:
            raise TraceError("trace columns must include 'time'")
        bad = [k for k, v in metadata.items() if not isinstance(k, str) or not isinstance(v, str)]
        if bad:
            raise TraceError(f"trace metadata must map str to str; offending keys: {bad}")
        if chunk_rows < 1:
            raise TraceError(f"chunk_rows must be positive, got {chunk_rows}")
        self.metadata: dict[str, str] = dict(metadata)
        self.events: EventLog = EventLog()
        self.index: dict[str, int] = {c: i for i, c in enumerate(self.columns)}
        self._chunk_rows = chunk_rows
        self._shape = (len(self.columns),)
        self._chunks: list[NDArray[np.float64]] = []
        self._chunk: NDArray[np.float64]  # the last of _chunks, being filled
        self._filled = 0  # rows filled in the last chunk
        self._new_chunk()

    def _new_chunk(self) -> None:
        self._chunk = np.full((self._chunk_rows, len(self.columns)), np.nan)
        self._chunks.append(self._chunk)
        self._filled = 0

    def __len__(self) -> int:
        return (len(self._chunks) - 1) * self._chunk_rows + self._filled

    def append(self, row: ArrayLike | Mapping[str, float]) -> None:
        """Append one row: an array in column order, or a ``{column: value}`` dict.

        A float64 array of the right length takes the fast path (about 1 µs);
        a dict costs a lookup per value.
        """
        if self._filled == self._chunk_rows:
            self._new_chunk()
        j = self._filled
        # The fast path tests the exact type first: isinstance against the
        # Mapping ABC alone costs about as much as the copy.
        if type(row) is np.ndarray and row.shape == self._shape:
            self._chunk[j] = row
        elif isinstance(row, Mapping):
            chunk, index = self._chunk, self.index
            for name, value in row.items():
                i = index.get(name)
                if i is None:
                    raise TraceError(unknown_name("trace column", name, self.columns))
                chunk[j, i] = value
        else:
            values = np.asarray(row, dtype=np.float64)
            if values.shape != self._shape:
                raise TraceError(
                    f"trace row has shape {values.shape}, expected ({len(self.columns)},)"
                )
            self._chunk[j] = values
        self._filled = j + 1

    def add_event(self, time: float, event: str, actions: Sequence[Any]) -> None:
        """Record an event that fired (same as ``events.append({time, event, actions})``)."""
        self.events.append({"time": time, "event": event, "actions": list(actions)})

    def data(self) -> NDArray[np.float64]:
        """The rows written so far, ``ncols × nrows`` (a copy, one contiguous row per column)."""
        full = self._chunks[:-1] + [self._chunks[-1][: self._filled]]
        return np.ascontiguousarray(np.concatenate(full, axis=0).T)

    def to_table(self) -> pa.Table:
        data = self.data()
        return build_table(self.columns, list(data), self.metadata, self.events)

    def write(self, path: str | os.PathLike[str]) -> Path:
        """Write the trace atomically to ``path`` (a run's ``trace.parquet``); returns it."""
        out = Path(path)
        write_table_atomically(self.to_table(), out)
        return out
