"""Writing a trace from the control loop: cheap appends, streamed to a journal, one
atomic Parquet file at the end.

Rows go into preallocated row-major chunks (``chunk_rows × ncols`` float64), so
an append is one contiguous copy of ``ncols`` numbers (2–3 µs per row of 178
columns here; a column-major chunk made it a strided copy, several times slower)
and never reallocates what was written before. Pass rows as float64 arrays in
column order from the loop: a dict row costs a lookup per value (about 55 µs for
178 values).

Given a ``journal`` path (a run's ``trace.journal``), the writer also streams the
rows and events to it as they come (:mod:`lqpscen.trace.journal`: a flush every
0.25 s of simulated time or 1 s of wall time, whichever comes first), so that a
run killed at any moment leaves a trace that ``lqpscen recover`` turns into
``trace.parquet``. :meth:`TraceWriter.write` writes the Parquet file from the rows
in memory (the same values, bit for bit, as the journal's) under a unique
temporary name in the destination directory, fsync'd, and renames it, so a reader
never sees a half-written file (:mod:`lqpscen.trace.durable`); then it removes the
journal. Without a journal it may be called at any time and more than once (a
run that stops early writes what it has); with one, it ends the writer.
:meth:`TraceWriter.written` hands back the table written, from which a run's
summaries are computed without reading the file again.

Parquet pages carry CRC checksums (``write_page_checksum``), which the reader
verifies: a trace damaged on disk is an error, not different numbers.
"""

from __future__ import annotations

import contextlib
import json
import os
import time as _time
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from numpy.typing import ArrayLike, NDArray

from lqpscen.errors import TraceError, unknown_name
from lqpscen.trace import journal as J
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

    ``journal``: stream the trace to this file (a run's ``trace.journal``) as it goes,
    flushing whenever ``flush_sim`` seconds of simulated time (the ``time`` column)
    or ``flush_wall`` seconds of wall time passed since the last flush, and fsync'ing
    it at a flush when ``fsync_wall`` seconds of wall time passed since the last fsync
    (defaults: :mod:`lqpscen.trace.journal`).
    """

    def __init__(
        self,
        columns: Sequence[str],
        metadata: Mapping[str, str],
        *,
        chunk_rows: int = 4096,
        journal: str | os.PathLike[str] | None = None,
        flush_sim: float = J.FLUSH_SIM_SECONDS,
        flush_wall: float = J.FLUSH_WALL_SECONDS,
        fsync_wall: float = J.FSYNC_WALL_SECONDS,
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
        if not (flush_sim > 0 and flush_wall > 0 and fsync_wall >= 0):
            raise TraceError(
                f"journal intervals must be positive: flush_sim={flush_sim}, "
                f"flush_wall={flush_wall}, fsync_wall={fsync_wall}"
            )
        self.metadata: dict[str, str] = dict(metadata)
        self.events: EventLog = EventLog()
        self.index: dict[str, int] = {c: i for i, c in enumerate(self.columns)}
        self._chunk_rows = chunk_rows
        self._shape = (len(self.columns),)
        self._chunks: list[NDArray[np.float64]] = []
        self._chunk: NDArray[np.float64]  # the last of _chunks, being filled
        self._filled = 0  # rows filled in the last chunk
        self._new_chunk()
        self._time_at = self.index[TIME]
        #: the journal, open while the writer streams to it (closed after an error)
        self.journal: J.JournalFile | None = None
        self._written: Path | None = None  # where write() put the trace, with a journal
        self._table: pa.Table | None = None  # the table write() wrote last
        if journal is not None:
            self.journal = J.JournalFile(Path(journal), self.columns, self.metadata)
        self._flush_sim, self._flush_wall, self._fsync_wall = flush_sim, flush_wall, fsync_wall
        self._flushed_rows = 0  # rows in the journal
        self._flushed_events = 0  # events in the journal
        self._flush_at_time = -np.inf  # the first row is flushed at once: a sign of life
        self._flush_at_wall = _time.monotonic() + flush_wall
        self._last_fsync = _time.monotonic()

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
        if self._written is not None:
            raise TraceError(
                f"the trace was written to {self._written} and its journal removed: "
                "the writer takes no more rows"
            )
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
                    chunk[j] = np.nan  # the next row starts from a clean slate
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
        if self.journal is not None and (
            self._chunk[j, self._time_at] >= self._flush_at_time
            or _time.monotonic() >= self._flush_at_wall
        ):
            self._flush()  # a no-op once the journal is closed

    def _blocks(self, start: int, stop: int) -> list[NDArray[np.float64]]:
        """Rows ``start:stop`` as views of the chunks holding them (row-major blocks)."""
        out = []
        n = self._chunk_rows
        while start < stop:
            k, a = divmod(start, n)
            b = min(n, a + stop - start)
            out.append(self._chunks[k][a:b])
            start += b - a
        return out

    def flush(self) -> None:
        """Append the rows and events not in the journal yet to it (no-op without one)."""
        self._flush()

    def _flush(self) -> None:
        journal = self.journal
        if journal is None or journal.closed:
            return
        n = len(self)
        parts: list[bytes] = []
        new_events = self.events[self._flushed_events :]
        if new_events:  # before the rows: a torn write loses rows, not a recorded step's event
            payload = json.dumps(new_events, allow_nan=True).encode("utf-8")
            parts.append(J.frame(J.TAG_EVENTS, payload))
        for block in self._blocks(self._flushed_rows, n):
            parts.append(J.frame(J.TAG_ROWS, J.rows_payload(block)))
        now = _time.monotonic()
        try:
            if parts:
                journal.write(b"".join(parts))
            if now - self._last_fsync >= self._fsync_wall:
                journal.fsync()
                self._last_fsync = now
        except OSError as exc:
            # The journal stays on disk as far as it got (recoverable); the rows stay
            # in memory, and write() still writes all of them to the Parquet file.
            journal.close()
            raise TraceError(
                f"{journal.path}: cannot write the trace journal ({exc}); the rows are "
                "kept in memory for the trace file"
            ) from exc
        self._flushed_rows, self._flushed_events = n, len(self.events)
        if n:
            t = float(self._blocks(n - 1, n)[0][0, self._time_at])
            self._flush_at_time = t + self._flush_sim if np.isfinite(t) else np.inf
        self._flush_at_wall = now + self._flush_wall

    def close(self) -> None:
        """Flush and fsync the journal and close it, leaving it on disk (as a kill would,
        without losing anything): ``lqpscen recover`` converts it. No-op without one."""
        if self.journal is not None and not self.journal.closed:
            self._flush()
            self.journal.fsync()
            self.journal.close()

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
        """Write the trace atomically to ``path`` (a run's ``trace.parquet``); returns it.

        With a journal: the journal is flushed and fsync'd first (if the Parquet file
        cannot be written, it is complete for ``lqpscen recover``), and removed once
        the Parquet file is on disk; the writer then takes no more rows."""
        out = Path(path)
        journal = self.journal
        if journal is not None:
            with contextlib.suppress(TraceError, OSError):  # a failing journal: not needed now
                self._flush()
                journal.fsync()
        table = self.to_table()
        write_table_atomically(table, out)
        self._table = table
        if journal is not None:
            journal.remove()
            self._written = out
        return out

    def written(self) -> pa.Table:
        """The table the last :meth:`write` wrote: the file's columns, metadata and events,
        the same values bit for bit, without reading the file back."""
        if self._table is None:
            raise TraceError("the trace has not been written yet (TraceWriter.write)")
        return self._table
