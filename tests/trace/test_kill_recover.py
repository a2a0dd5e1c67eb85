"""A real run killed with SIGKILL mid-run leaves a journal that ``lqpscen recover`` turns
into a readable trace holding at least every row the journal had when it was killed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from lqpscen.cli import main
from lqpscen.errors import TraceError
from lqpscen.trace import Trace
from lqpscen.trace.journal import JOURNAL_FILE, read_journal

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "walk_flat.toml"
#: Upper bounds that only stop a hung child; a slow host stays far inside them.
STARTUP_BOUND = 600.0  # s, until the journal holds rows (imports, compile, DART, steps)
POLL = 0.05  # s between looks at the journal
#: rows to wait for: more than the first flush (one row) and the second (0.25 s)
WANTED_ROWS = 100


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs SIGKILL (POSIX)")
def test_a_killed_run_is_recovered(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "run"
    journal_path = run / JOURNAL_FILE
    cmd = ["run", str(SCENARIO), "--out", str(run), "--no-recording", "--no-plots", "--quiet"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "lqpscen", *cmd],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    flushed = 0
    try:
        deadline = time.monotonic() + STARTUP_BOUND
        while proc.poll() is None and time.monotonic() < deadline:
            if journal_path.exists():
                try:
                    flushed = len(read_journal(journal_path))
                except TraceError:  # cannot happen (the header comes first), but be sure
                    flushed = 0
                if flushed >= WANTED_ROWS:
                    break
            time.sleep(POLL)
        alive = proc.poll() is None
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.stderr is not None
    err = proc.stderr.read().decode(errors="replace")
    assert alive and flushed >= WANTED_ROWS, f"the run ended or never flushed rows: {err}"
    assert proc.returncode == -signal.SIGKILL
    assert journal_path.exists() and not (run / "trace.parquet").exists()

    with pytest.raises(TraceError, match=rf"`lqpscen recover {run}`"):
        Trace.load(run)
    assert main(["recover", str(run)]) == 0
    capsys.readouterr()
    trace = Trace.load(run)
    assert len(trace) >= flushed
    t = trace.time
    dt = float(trace.metadata["dt"])
    assert t[0] == 0.0
    assert np.allclose(np.diff(t), dt, rtol=0.0, atol=1e-9), "time is not contiguous"
    assert np.all(np.isfinite(trace.array("tau/l_knee")))
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["failure"]["kind"] == "killed"
    assert summary["failure"]["time"] == t[-1] and summary["steps"] == len(trace)
    assert summary["scenario"] == "walk_flat"
    assert not journal_path.exists()
