"""``lqpscen recover``: a killed run's journal becomes its trace and summary; every other
state of a run directory is left as it is, and said so."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from lqpscen.cli import main
from lqpscen.trace import Trace, TraceWriter, continuity_of
from lqpscen.trace.journal import JOURNAL_FILE, read_journal
from lqpscen.trace.synthetic import synthetic_writer

SOURCE = synthetic_writer(steps=600, dt=1e-3)
ROWS = SOURCE.data().T.copy()


def killed_run(run: Path, rows: int = 500) -> TraceWriter:
    """A run directory as a kill leaves it: the journal only (the writer is left open,
    as a killed process's would be until the kernel closes it; close it to unlock)."""
    run.mkdir(parents=True, exist_ok=True)
    w = TraceWriter(SOURCE.columns, SOURCE.metadata, journal=run / JOURNAL_FILE)
    for j in range(rows):
        if j == 200:
            w.add_event(ROWS[j, 0], "lift", ["set_weight posture"])
        w.append(ROWS[j])
    return w


def test_recover_writes_the_trace_and_a_killed_summary(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = tmp_path / "run"
    killed_run(run).close()
    journal = read_journal(run / JOURNAL_FILE)
    assert main(["recover", str(run)]) == 0
    out = capsys.readouterr().out
    assert f"{run / 'trace.parquet'}: recovered {len(journal)} rows" in out
    assert sorted(p.name for p in run.iterdir()) == ["summary.json", "trace.parquet"]
    trace = Trace.load(run)
    assert trace.columns == SOURCE.columns and trace.metadata == SOURCE.metadata
    assert np.stack([trace.array(c) for c in trace.columns], 1).tobytes() == journal.rows.tobytes()
    assert trace.events == [
        {"time": ROWS[200, 0], "event": "lift", "actions": ["set_weight posture"]}
    ]
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "failed"
    assert summary["failure"]["kind"] == "killed"
    assert summary["failure"]["time"] == trace.time[-1]
    assert summary["steps"] == len(trace)
    assert summary["events"] == trace.events
    assert summary["recovered"] == {"journal": JOURNAL_FILE, "rows": len(trace), "dropped_bytes": 0}
    assert summary["continuity"] == continuity_of(trace).to_dict()
    # done once: nothing more to do
    assert main(["recover", str(run)]) == 0
    assert "nothing to recover" in capsys.readouterr().out


def test_a_torn_journal_is_recovered_up_to_its_last_whole_frame(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = tmp_path / "run"
    killed_run(run).close()
    path = run / JOURNAL_FILE
    whole = read_journal(path)
    path.write_bytes(path.read_bytes()[:-100])  # the kill arrived in the middle of a write
    assert main(["recover", str(run)]) == 0
    out = capsys.readouterr().out
    assert "bytes at the journal's end: incomplete ROWS frame" in out
    trace = Trace.load(run)
    assert 0 < len(trace) < len(whole)
    assert trace.time[0] == 0.0 and np.allclose(np.diff(trace.time), 1e-3, rtol=0, atol=1e-12)


def test_an_existing_summary_is_kept(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "run"
    killed_run(run).close()
    (run / "summary.json").write_text('{"status": "mine"}')
    assert main(["recover", str(run)]) == 0
    assert "summary.json: kept" in capsys.readouterr().out
    assert (run / "summary.json").read_text() == '{"status": "mine"}'
    assert len(Trace.load(run)) > 0


def test_a_run_still_writing_its_journal_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = tmp_path / "run"
    live = killed_run(run)  # still open: the lock is held
    assert main(["recover", str(run)]) == 2
    assert f"a running lqpscen (pid {os.getpid()}) is writing it" in capsys.readouterr().err
    assert sorted(p.name for p in run.iterdir()) == [JOURNAL_FILE]
    live.close()


def test_a_leftover_journal_beside_its_trace_is_removed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Killed after the trace was renamed into place, before the journal was removed."""
    run = tmp_path / "run"
    w = killed_run(run)
    w.flush()
    leftover = (run / JOURNAL_FILE).read_bytes()
    w.write(run / "trace.parquet")
    (run / JOURNAL_FILE).write_bytes(leftover)
    before = (run / "trace.parquet").read_bytes()
    assert main(["recover", str(run)]) == 0
    assert "removed the leftover journal" in capsys.readouterr().out
    assert sorted(p.name for p in run.iterdir()) == ["trace.parquet"]
    assert (run / "trace.parquet").read_bytes() == before


def test_a_trace_and_a_journal_that_disagree_are_left_alone(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = tmp_path / "run"
    killed_run(run).close()
    synthetic_writer(steps=50, seed=3).write(run / "trace.parquet")
    files = {p.name: p.read_bytes() for p in run.iterdir()}
    assert main(["recover", str(run)]) == 2
    err = capsys.readouterr().err
    assert f"{run}: has both trace.parquet (50 rows) and a journal" in err
    assert {p.name: p.read_bytes() for p in run.iterdir()} == files


def test_nothing_to_recover(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["recover", str(tmp_path)]) == 2
    assert "neither trace.parquet nor a journal" in capsys.readouterr().err
    assert main(["recover", str(tmp_path / "nope")]) == 2
    assert "no such run directory" in capsys.readouterr().err
