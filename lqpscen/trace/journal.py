"""The run's journal: the trace streamed to disk while the run goes, readable after a kill.

While a run goes, :class:`~lqpscen.trace.writer.TraceWriter` appends its rows and
events to ``RUN/trace.journal`` every :data:`FLUSH_SIM_SECONDS` of simulated time or
:data:`FLUSH_WALL_SECONDS` of wall time, whichever comes first; at the end of the run
the trace is written to ``trace.parquet`` (fsync'd, renamed) and the journal is
removed. A run killed in between (SIGKILL, the OOM killer, a power cut) leaves its
journal, from which ``lqpscen recover RUN`` writes the ``trace.parquet`` (and a
``summary.json``) the run did not (:mod:`lqpscen.trace.recover`).

What a kill loses
=================

A process that is killed loses the rows appended since the last flush: less than
:data:`FLUSH_SIM_SECONDS` (0.25 s) of simulated time and less than
:data:`FLUSH_WALL_SECONDS` (1 s) of wall time; what was written is in the operating
system's cache and survives the process. A power cut (or a crash of the machine)
loses in addition what was written since the last fsync of the journal, which the
writer does at most every :data:`FSYNC_WALL_SECONDS` (1 s) of wall time (an fsync
costs a few ms), so at most about 2 s of wall time in all.

What it costs
=============

Measured here on a walk_flat trace (177 columns, 2 ms steps): an append costs about
5 µs instead of 2 µs, amortised — a flush of 125 rows (0.25 s) takes about 0.2 ms,
mostly the CRC and the copy into the operating system's cache — and an fsync
about 4 ms, at most once a second: about 0.15 % of a 2 ms control step for the
flushes and 0.4 % of the wall time for the fsyncs. The journal
is about as large as the Parquet file (1.42 MB for 1000 rows; zstd gains little on
these columns), and exists only while the run goes.

Format (version 1)
==================

All integers little-endian. The file starts with the 8 bytes :data:`MAGIC`, then
frames, each::

    tag      4 bytes     b"HEAD", b"EVNT" or b"ROWS"
    length   u64         payload length in bytes
    payload  length bytes
    crc32    u32         zlib.crc32 of tag, length and payload

- ``HEAD`` (first, exactly once, fsync'd before the journal gets its name): UTF-8
  JSON ``{"trace_format": "1", "columns": [...], "metadata": {str: str}, "pid": n}``:
  the trace's columns and its metadata (``lqpscen.metadata`` of the Parquet file,
  :mod:`lqpscen.trace.columns`), and the process that writes it;
- ``EVNT``: UTF-8 JSON list of the events that fired since the last flush,
  ``{"time", "event", "actions"}`` each, in firing order;
- ``ROWS``: rows, float64 little-endian, row-major (``length`` is a multiple of
  8 × the number of columns), in time order.

A flush writes the new events' frame before the rows' frame, in one write: a
kill between them loses rows, never an event of a recorded step.

The recovery rule
=================

:func:`read_journal` takes the magic and the header, which must be intact (else
:class:`TraceError`: nothing can be recovered), then the frames in order, and stops
at the first frame that is incomplete (the file ends inside it), fails its CRC,
has an unknown tag or a ``ROWS`` length that is not a whole number of rows. That
frame and everything after it are dropped (:attr:`Journal.dropped_bytes`,
:attr:`Journal.stopped`); what is kept is a prefix of the run, so its time column
is contiguous from the first step. A torn last frame (the kill arrived mid-write)
is the normal case of a kill and is dropped silently by readers; a bad frame
followed by more data means damage, and :attr:`Journal.stopped` says where.

While its writer runs, the journal is locked (``flock``, released by the kernel
when the process ends, however it ends): :func:`journal_in_use` tells a live run
from a dead one.
"""

from __future__ import annotations

import contextlib
import json
import os
import struct
import sys
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lqpscen.errors import TraceError
from lqpscen.trace.columns import FORMAT_VERSION
from lqpscen.trace.durable import fsync_directory, unique_temp_path

try:  # POSIX: the journal is locked while written; elsewhere there is no lock
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]

JOURNAL_FILE = "trace.journal"
MAGIC = b"LQPJRNL1"

#: A flush at least this often in simulated time (s): the most a kill can lose.
FLUSH_SIM_SECONDS = 0.25
#: ... and at least this often in wall time (s), for runs slower than real time.
FLUSH_WALL_SECONDS = 1.0
#: The journal is fsync'd at a flush when this much wall time (s) passed since the last.
FSYNC_WALL_SECONDS = 1.0

TAG_HEAD = b"HEAD"
TAG_EVENTS = b"EVNT"
TAG_ROWS = b"ROWS"
_TAGS = (TAG_HEAD, TAG_EVENTS, TAG_ROWS)
_PREFIX = struct.Struct("<4sQ")  # tag, length
_CRC = struct.Struct("<I")
_LE_FLOAT64 = np.dtype("<f8")


def frame(tag: bytes, *payload: bytes | memoryview) -> bytes:
    """One frame: tag, length, payload (the concatenation of ``payload``), CRC."""
    length = sum(len(p) for p in payload)
    prefix = _PREFIX.pack(tag, length)
    crc = zlib.crc32(prefix)
    for p in payload:
        crc = zlib.crc32(p, crc)
    return b"".join((prefix, *payload, _CRC.pack(crc)))


def rows_payload(rows: NDArray[np.float64]) -> bytes | memoryview:
    """The bytes of a (k, ncols) block of rows: little-endian float64, row-major."""
    if sys.byteorder == "little" and rows.flags.c_contiguous and rows.dtype == np.float64:
        return rows.data.cast("B")  # the chunk's own bytes: no copy
    return np.ascontiguousarray(rows, dtype=_LE_FLOAT64).tobytes()


class JournalFile:
    """An open journal being written: created with its header, then frames appended.

    The header is written and fsync'd under a temporary name that is then linked to
    ``path``, so the journal never exists without its header; an existing ``path`` (a
    journal not recovered yet, or another run writing) is a :class:`TraceError`.
    """

    def __init__(self, path: Path, columns: Sequence[str], metadata: Mapping[str, str]) -> None:
        self.path = path
        head = json.dumps(
            {
                "trace_format": FORMAT_VERSION,
                "columns": list(columns),
                "metadata": dict(metadata),
                "pid": os.getpid(),
            },
            sort_keys=True,
        ).encode("utf-8")
        if os.path.lexists(path):
            raise TraceError(_exists_message(path))
        tmp = unique_temp_path(path)
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), 0o644)
        try:
            if fcntl is not None:  # locked before it has its name: never seen unlocked
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            _write_all(fd, MAGIC + frame(TAG_HEAD, head))
            os.fsync(fd)
            try:
                os.link(tmp, path)
            except FileExistsError:
                raise TraceError(_exists_message(path)) from None
            except OSError:  # no hard links on this file system
                if os.path.lexists(path):
                    raise TraceError(_exists_message(path)) from None
                os.replace(tmp, path)
            fsync_directory(path.parent)
        except BaseException:
            os.close(fd)
            raise
        finally:
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
        self._fd: int | None = fd
        st = os.fstat(fd)
        self._identity = (st.st_dev, st.st_ino)

    @property
    def closed(self) -> bool:
        return self._fd is None

    def write(self, data: bytes) -> None:
        """Append ``data`` (whole frames) to the journal."""
        if self._fd is None:
            raise TraceError(f"{self.path}: journal already closed")
        _write_all(self._fd, data)

    def fsync(self) -> None:
        if self._fd is not None:
            os.fsync(self._fd)

    def close(self) -> None:
        """Close (and unlock) the journal, leaving it on disk."""
        if self._fd is not None:
            fd, self._fd = self._fd, None
            os.close(fd)

    def remove(self) -> None:
        """Remove the journal (its trace is safely elsewhere) and close it; a file that
        replaced it under its name since is not this journal and is left alone."""
        try:
            st = os.stat(self.path)
        except FileNotFoundError:
            st = None
        if st is not None and (st.st_dev, st.st_ino) == self._identity:
            self.path.unlink()
            fsync_directory(self.path.parent)
        self.close()


def _exists_message(path: Path) -> str:
    return (
        f"{path}: a journal is already there (a run still writing it, or a killed run "
        f"not recovered yet: `lqpscen recover {path.parent}`); not overwritten"
    )


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        n = os.write(fd, view)
        view = view[n:]


# --------------------------------------------------------------------------- reading


@dataclass
class Journal:
    """What a journal holds, up to its first damaged or incomplete frame.

    ``rows`` (nrows, ncols) in column order; ``events`` in firing order; ``pid`` the
    process that wrote it; ``dropped_bytes`` what followed the last intact frame
    (0 for a journal that ends cleanly) and ``stopped`` why reading stopped there
    (``""`` when nothing was dropped)."""

    path: Path
    columns: tuple[str, ...]
    metadata: dict[str, str]
    rows: NDArray[np.float64]
    events: list[dict[str, Any]] = field(default_factory=list)
    pid: int | None = None
    dropped_bytes: int = 0
    stopped: str = ""

    def __len__(self) -> int:
        return int(self.rows.shape[0])

    @property
    def torn_tail(self) -> bool:
        """Whether what was dropped is only a last frame cut short (a kill mid-write)."""
        return self.dropped_bytes > 0 and self.stopped.startswith("incomplete")

    def columns_data(self) -> dict[str, NDArray[np.float64]]:
        """``{column: values}``, each column contiguous."""
        data = np.ascontiguousarray(self.rows.T)
        return {c: data[i] for i, c in enumerate(self.columns)}


def is_journal(path: Path) -> bool:
    """Whether ``path`` is a file that starts like a journal."""
    try:
        with path.open("rb") as f:
            return f.read(len(MAGIC)) == MAGIC
    except OSError:
        return False


def _frames(raw: memoryview, start: int) -> tuple[list[tuple[int, bytes, memoryview]], str]:
    """The intact frames from ``start`` as ``(offset, tag, payload)``, and why the
    reading stopped after the last of them (``""``: at the end of the file)."""
    out: list[tuple[int, bytes, memoryview]] = []
    pos, end = start, len(raw)
    while pos < end:
        if end - pos < _PREFIX.size:
            return out, f"incomplete frame header at byte {pos}"
        tag, length = _PREFIX.unpack_from(raw, pos)
        if tag not in _TAGS:
            return out, f"unknown frame tag {bytes(tag)!r} at byte {pos}"
        stop = pos + _PREFIX.size + length
        if stop + _CRC.size > end:
            return out, f"incomplete {tag.decode()} frame at byte {pos}"
        (crc,) = _CRC.unpack_from(raw, stop)
        if zlib.crc32(raw[pos:stop]) != crc:
            return out, f"CRC mismatch in the {tag.decode()} frame at byte {pos}"
        out.append((pos, tag, raw[pos + _PREFIX.size : stop]))
        pos = stop + _CRC.size
    return out, ""


def read_journal(path: str | os.PathLike[str]) -> Journal:
    """Read a journal by the recovery rule (see the module docstring); a journal
    without an intact header is a :class:`TraceError` naming it."""
    file = Path(path)
    try:
        raw = memoryview(file.read_bytes())
    except OSError as exc:
        raise TraceError(f"{file}: cannot read the journal: {exc}") from exc
    if bytes(raw[: len(MAGIC)]) != MAGIC:
        raise TraceError(f"{file}: not a lqpscen trace journal (it does not start with {MAGIC!r})")
    frames, stopped = _frames(raw, len(MAGIC))
    if not frames or frames[0][1] != TAG_HEAD:
        why = stopped or "no header frame"
        raise TraceError(f"{file}: the journal's header is unreadable ({why}): nothing to recover")
    try:
        head = json.loads(bytes(frames[0][2]).decode("utf-8"))
        columns = tuple(str(c) for c in head["columns"])
        metadata = {str(k): str(v) for k, v in head["metadata"].items()}
        fmt = str(head["trace_format"])
        pid = head.get("pid")
    except (UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError, AttributeError) as exc:
        raise TraceError(f"{file}: the journal's header is malformed: {exc}") from exc
    if fmt != FORMAT_VERSION:
        raise TraceError(
            f"{file}: journal of lqpscen trace format {fmt!r}; this lqpscen reads "
            f"{FORMAT_VERSION!r}"
        )
    if not columns:
        raise TraceError(f"{file}: the journal's header names no columns")
    row_bytes = 8 * len(columns)
    blocks: list[NDArray[np.float64]] = []
    events: list[dict[str, Any]] = []
    kept_end = len(MAGIC)  # the offset after the last frame kept
    for at, tag, payload in frames:
        if tag == TAG_HEAD:
            if at != len(MAGIC):
                stopped = f"a second HEAD frame at byte {at}"
                break
        elif tag == TAG_ROWS:
            if len(payload) % row_bytes:
                stopped = f"a ROWS frame of {len(payload)} bytes at byte {at}, not whole rows"
                break
            block = np.frombuffer(payload, dtype=_LE_FLOAT64).reshape(-1, len(columns))
            blocks.append(block.astype(np.float64, copy=False))
        else:
            try:
                new = json.loads(bytes(payload).decode("utf-8"))
                if not isinstance(new, list) or not all(isinstance(e, dict) for e in new):
                    raise ValueError("not a list of objects")
            except (UnicodeDecodeError, ValueError) as exc:
                stopped = f"an EVNT frame at byte {at} that is not a JSON list of events ({exc})"
                break
            events.extend(new)
        kept_end = at + _PREFIX.size + len(payload) + _CRC.size
    dropped = len(raw) - kept_end
    rows = np.concatenate(blocks) if blocks else np.empty((0, len(columns)))
    return Journal(
        file,
        columns,
        metadata,
        rows,
        events,
        pid if isinstance(pid, int) else None,
        dropped,
        stopped if dropped else "",
    )


def journal_in_use(path: Path) -> bool:
    """Whether a live process holds ``path``'s lock (it is writing the journal).

    False where there are no locks (Windows): the caller cannot tell, then."""
    if fcntl is None:  # pragma: no cover - Windows
        return False
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)  # also releases a lock taken above
    return False
