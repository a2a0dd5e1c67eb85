"""The journal: streamed while the run goes, bounded loss, bit-exact, readable after a
kill (a torn or damaged tail is dropped), converted and removed at the end."""

from __future__ import annotations

import errno
import math
from pathlib import Path

import numpy as np
import pytest

from lqpscen.errors import TraceError
from lqpscen.trace import Trace, TraceWriter
from lqpscen.trace import journal as J
from lqpscen.trace.journal import JOURNAL_FILE, journal_in_use, read_journal
from lqpscen.trace.synthetic import synthetic_writer

DT = 1e-3
SOURCE = synthetic_writer(steps=1200, dt=DT)
ROWS = SOURCE.data().T.copy()  # (n, ncols), the rows a run appends
# values that break naive formats: a NaN with a payload, -0.0, infinities, a subnormal
ROWS[5, 3] = np.frombuffer(bytes.fromhex("0100000000f8ff7f"), dtype="<f8")[0]
ROWS[6, 4], ROWS[7, 5], ROWS[8, 6], ROWS[9, 7] = -0.0, np.inf, -np.inf, 5e-324
EVENT_AT = {300: "lift", 700: "release"}


def journaled(run: Path, upto: int, **kwargs: float) -> TraceWriter:
    """A writer streaming to ``run/trace.journal`` that appended ``upto`` rows (and an
    event at rows 300 and 700); by default it flushes on simulated time only."""
    kwargs = {"flush_wall": math.inf, "fsync_wall": 0.0, **kwargs}
    run.mkdir(parents=True, exist_ok=True)
    w = TraceWriter(SOURCE.columns, SOURCE.metadata, journal=run / JOURNAL_FILE, **kwargs)
    for j in range(upto):
        if j in EVENT_AT:
            w.add_event(ROWS[j, 0], EVENT_AT[j], [f"action {j}"])
        w.append(ROWS[j])
    return w


def test_the_journal_holds_every_row_but_the_last_flush_interval(tmp_path: Path) -> None:
    w = journaled(tmp_path, 0)
    bound = round(J.FLUSH_SIM_SECONDS / DT)  # rows a kill may lose at most
    seen = 0
    for j in range(len(ROWS)):
        if j in EVENT_AT:
            w.add_event(ROWS[j, 0], EVENT_AT[j], [])
        w.append(ROWS[j])
        if j % 37 == 0 or j == len(ROWS) - 1:
            journal = read_journal(tmp_path / JOURNAL_FILE)
            assert journal.dropped_bytes == 0 and journal.stopped == ""
            assert len(w) - bound <= len(journal) <= len(w)
            assert len(journal) >= seen  # it only grows
            seen = len(journal)
            # bit for bit the rows appended, NaN payloads and -0.0 included
            assert journal.rows.tobytes() == ROWS[: len(journal)].tobytes()
            fired = [e["event"] for e in journal.events]
            assert fired == [n for r, n in EVENT_AT.items() if r < len(journal)]
    assert journal.columns == SOURCE.columns and journal.metadata == SOURCE.metadata


def test_write_converts_bit_exactly_and_removes_the_journal(tmp_path: Path) -> None:
    w = journaled(tmp_path, len(ROWS), flush_sim=0.1)
    plain = TraceWriter(SOURCE.columns, SOURCE.metadata)
    for j in range(len(ROWS)):
        if j in EVENT_AT:
            plain.add_event(ROWS[j, 0], EVENT_AT[j], [f"action {j}"])
        plain.append(ROWS[j])
    path = w.write(tmp_path / "trace.parquet")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trace.parquet"]
    got, want = Trace.load(path).to_arrow(), plain.to_table()
    assert got.schema.equals(want.schema, check_metadata=True)
    for name in want.column_names:  # bytes: NaN payloads and -0.0 count
        assert got[name].to_numpy().tobytes() == want[name].to_numpy().tobytes(), name
    with pytest.raises(TraceError, match="its journal removed: the writer takes no more rows"):
        w.append(ROWS[0])


def test_a_journal_is_never_overwritten(tmp_path: Path) -> None:
    first = journaled(tmp_path, 10)
    with pytest.raises(TraceError, match=rf"{tmp_path / JOURNAL_FILE}: a journal is already there"):
        journaled(tmp_path, 0)
    first.close()
    assert len(read_journal(tmp_path / JOURNAL_FILE)) == 10  # close() flushed everything


def test_the_journal_is_locked_while_written(tmp_path: Path) -> None:
    w = journaled(tmp_path, 10)
    assert journal_in_use(tmp_path / JOURNAL_FILE)
    w.close()
    assert not journal_in_use(tmp_path / JOURNAL_FILE)


def _frame_ends(path: Path) -> list[int]:
    """Byte offsets where the journal's frames end."""
    raw = path.read_bytes()
    ends, pos = [], len(J.MAGIC)
    while pos < len(raw):
        _, length = J._PREFIX.unpack_from(raw, pos)
        pos += J._PREFIX.size + length + J._CRC.size
        ends.append(pos)
    assert pos == len(raw)
    return ends


def test_a_torn_last_frame_is_dropped(tmp_path: Path) -> None:
    w = journaled(tmp_path, 800, flush_sim=0.1)
    w.close()
    path = tmp_path / JOURNAL_FILE
    whole = read_journal(path)
    raw = path.read_bytes()
    ends = _frame_ends(path)
    last_start = ends[-2]
    before = read_journal_bytes(tmp_path, raw[:last_start])
    # every cut inside the last frame: header, payload, CRC
    cuts = sorted(
        {last_start + 1, last_start + 11, last_start + 12, len(raw) - 1, len(raw) - 4}
        | set(range(last_start, len(raw), 997))
    )
    for cut in cuts:
        journal = read_journal_bytes(tmp_path, raw[:cut])
        assert len(journal) == len(before) < len(whole)
        assert journal.rows.tobytes() == ROWS[: len(journal)].tobytes()
        assert journal.dropped_bytes == cut - last_start
        assert journal.torn_tail == (cut > last_start)
    assert before.dropped_bytes == 0


def read_journal_bytes(tmp: Path, data: bytes) -> J.Journal:
    path = tmp / "cut" / JOURNAL_FILE
    path.parent.mkdir(exist_ok=True)
    path.write_bytes(data)
    return read_journal(path)


def test_a_damaged_frame_ends_what_is_kept(tmp_path: Path) -> None:
    """A frame that fails its CRC and everything after it are dropped: what is kept is
    a prefix of the run (time contiguous from the start), never a trace with a hole."""
    w = journaled(tmp_path, 800, flush_sim=0.1)
    w.close()
    path = tmp_path / JOURNAL_FILE
    raw = bytearray(path.read_bytes())
    ends = _frame_ends(path)
    good = read_journal_bytes(tmp_path, bytes(raw[: ends[3]]))
    raw[ends[3] + 40] ^= 0x01  # one bit in the payload of the fifth frame
    journal = read_journal_bytes(tmp_path, bytes(raw))
    assert len(journal) == len(good) > 0
    assert journal.dropped_bytes == len(raw) - ends[3]
    assert journal.stopped.startswith("CRC mismatch") and f"at byte {ends[3]}" in journal.stopped
    assert not journal.torn_tail
    assert np.all(np.diff(journal.rows[:, 0]) > 0) and journal.rows[0, 0] == 0.0


def test_bad_headers_name_the_file(tmp_path: Path) -> None:
    journaled(tmp_path, 5).close()
    raw = (tmp_path / JOURNAL_FILE).read_bytes()
    for cut in (len(J.MAGIC) + 3, _frame_ends(tmp_path / JOURNAL_FILE)[0] - 1):
        path = tmp_path / "cut" / JOURNAL_FILE
        with pytest.raises(TraceError, match=rf"{path}: the journal's header is unreadable"):
            read_journal_bytes(tmp_path, raw[:cut])
    with pytest.raises(TraceError, match="not a lqpscen trace journal"):
        read_journal_bytes(tmp_path, b"PAR1" + raw[4:])


def test_loading_a_run_with_only_a_journal_names_the_command(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from lqpscen.cli import main

    run = tmp_path / "run"
    journaled(run, 400).close()
    with pytest.raises(TraceError, match=rf"only the journal.*`lqpscen recover {run}`"):
        Trace.load(run)
    other = synthetic_writer(steps=400, dt=DT).write(tmp_path / "other" / "trace.parquet")
    assert main(["diff", str(run), str(other)]) == 2
    assert f"`lqpscen recover {run}`" in capsys.readouterr().err
    # named explicitly, the journal itself reads as far as it is intact
    trace = Trace.load(run / JOURNAL_FILE)
    assert len(trace) == 400 and trace.metadata == SOURCE.metadata


def test_a_journal_that_cannot_be_written_ends_the_run_but_not_its_trace(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    w = journaled(tmp_path, 300)

    def full(self: J.JournalFile, data: bytes) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(J.JournalFile, "write", full)
    with pytest.raises(TraceError, match="cannot write the trace journal.*No space left"):
        for j in range(300, 700):
            w.append(ROWS[j])
    kept = len(w)
    for j in range(kept, 700):  # no more journal: the rows go to memory only
        w.append(ROWS[j])
    monkeypatch.undo()
    trace = Trace.load(w.write(tmp_path / "trace.parquet"))
    assert len(trace) == 700
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trace.parquet"]
