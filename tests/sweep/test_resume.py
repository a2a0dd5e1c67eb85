"""Nothing lost (lqpscen/sweep/runner.py): a sweep killed with SIGKILL keeps every
finished run and a consistent table, and ``--resume`` finishes it with the same table as
an uninterrupted sweep; an invalid variant is a row, not the end of the sweep."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from lqpscen import api
from lqpscen.sweep.results import FIXED

ROOT = Path(__file__).resolve().parents[2]
STAND = ROOT / "scenarios" / "stand.toml"
SET = "tasks.balance.stiffness=40,-1,60"
TIMING = {"wall_time", "variant_time", "run_time", "real_time_factor", "worker_rss_mib", "cpu_time"}


def _comparable(table) -> list[dict]:
    rows = []
    for r in table.to_pylist():
        rows.append(
            {
                k: ("nan" if isinstance(v, float) and math.isnan(v) else v)
                for k, v in r.items()
                if k not in TIMING
            }
        )
    return rows


def test_killed_and_resumed_sweep_equals_an_uninterrupted_one(tmp_path: Path) -> None:
    whole = api.sweep(
        STAND, {"tasks.balance.stiffness": "40,-1,60"}, tmp_path / "a", duration=0.02, jobs=1
    )
    statuses = [r["status"] for r in whole.rows]
    assert statuses == ["ok", "invalid", "ok"]
    assert "must be >= 0" in whole.rows[1]["failure_message"]

    out = tmp_path / "b"
    cmd = [
        sys.executable,
        "-m",
        "lqpscen",
        "sweep",
        str(STAND),
        "--set",
        SET,
        "--out",
        str(out),
        "--jobs",
        "1",
        "--duration",
        "0.02",
        "--quiet",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    first = out / "variants" / "v000" / "row.json"
    deadline = time.monotonic() + 120
    while not first.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    # what the kill left: the finished run with its row; a readable table whose rows are
    # each finished (with its run) or pending — the invalid variant's from the start
    assert first.exists()
    assert (out / "variants" / "v000" / "run" / "trace.parquet").exists()
    table = pq.read_table(out / "results.parquet")
    rows = {r["variant"]: r for r in table.to_pylist()}
    assert rows["v001"]["status"] == "invalid"
    for v, r in rows.items():
        if r["status"] != "pending":
            assert (out / "variants" / v / "row.json").exists()
        if r["status"] == "ok":
            assert (out / "variants" / v / "run" / "trace.parquet").exists()
    assert list(table.column_names)[: len(FIXED) + 1][:2] == ["variant", "tasks.balance.stiffness"]

    resumed = api.sweep(
        STAND, {"tasks.balance.stiffness": "40,-1,60"}, out, duration=0.02, jobs=1, resume=True
    )
    assert _comparable(resumed.table) == _comparable(whole.table)
    assert _comparable(pq.read_table(out / "results.parquet")) == _comparable(whole.table)
    # the traces themselves are the same, bit for bit
    for v in ("v000", "v002"):
        a = api.open_run(tmp_path / "a" / "variants" / v / "run").trace
        b = api.open_run(out / "variants" / v / "run").trace
        assert a.columns == b.columns
        differ = [
            c for c in a.columns if not np.array_equal(a.array(c), b.array(c), equal_nan=True)
        ]
        assert set(differ) <= {"solver/solve_ms", "step_ms"}  # wall-clock times only


def test_a_directory_holding_a_sweep_is_not_overwritten(tmp_path: Path) -> None:
    import pytest

    from lqpscen.errors import OutputError

    params = {"tasks.balance.stiffness": [-1.0]}  # invalid: nothing runs
    api.sweep(STAND, params, tmp_path, jobs=1)
    with pytest.raises(OutputError, match="holds a sweep already"):
        api.sweep(STAND, params, tmp_path, jobs=1)
    with pytest.raises(OutputError, match="another plan"):
        api.sweep(STAND, {"tasks.balance.stiffness": [-2.0]}, tmp_path, jobs=1, resume=True)
