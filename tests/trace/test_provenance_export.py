"""Provenance collected from the running process, and CSV export (API and command)."""

from __future__ import annotations

import csv
import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from lqpscen.cli import main
from lqpscen.errors import TraceError
from lqpscen.trace import Trace, collect_provenance, export_csv
from lqpscen.trace.provenance import piqp_instruction_set
from lqpscen.trace.synthetic import synthetic_writer


def test_provenance_keys_and_hash(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    monkeypatch.delenv("MKL_NUM_THREADS", raising=False)
    text = '[scenario]\nname = "stand"\n'
    p = collect_provenance(text, Path("scenarios/stand.toml"), {"robot": "icub", "dt": "0.001"})
    assert p["scenario_text"] == text
    assert p["scenario_sha256"] == hashlib.sha256(text.encode()).hexdigest()
    assert p["scenario_path"] == "scenarios/stand.toml"
    assert p["threads/OMP_NUM_THREADS"] == "1" and p["threads/MKL_NUM_THREADS"] == "unset"
    assert p["robot"] == "icub" and p["dt"] == "0.001"
    import numpy
    import pyarrow

    assert p["version/numpy"] == numpy.__version__ and p["version/pyarrow"] == pyarrow.__version__
    assert all(isinstance(v, str) for v in p.values())
    with pytest.raises(TraceError, match="provenance value of 'dt' must be a string, got float"):
        collect_provenance(text, "x", {"dt": 0.001})  # type: ignore[dict-item]


def test_piqp_build_follows_piqps_own_loading_rule() -> None:
    """PIQP loads the AVX-512 build when the CPU has AVX-512F, else AVX2, else generic."""
    import piqp

    build, flags = piqp_instruction_set()
    has = set(flags.split(",")) - {""}
    assert has == {f for f in ("avx2", "avx512f") if getattr(piqp.instruction_set, f)}
    expected = "avx512" if "avx512f" in has else "avx2" if "avx2" in has else "generic"
    assert build == expected
    assert f"piqp.piqp_python_{build}" in sys.modules or build == "generic"
    if Path("/proc/cpuinfo").exists():
        cpu = Path("/proc/cpuinfo").read_text().split()
        assert ("avx2" in cpu) == ("avx2" in has)


def test_csv_export_round_trips_values(tmp_path: Path) -> None:
    trace = Trace.load(synthetic_writer(steps=50).write(tmp_path / "run" / "trace.parquet"))
    out = export_csv(trace, tmp_path / "t.csv")
    with out.open() as f:
        rows = list(csv.reader(f))
    assert rows[0] == list(trace.columns)
    values = np.array([[float(x) for x in r] for r in rows[1:]])
    for k, c in enumerate(trace.columns):
        assert np.array_equal(values[:, k], trace.array(c)), c


def test_export_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "run"
    synthetic_writer(steps=20).write(run / "trace.parquet")
    assert main(["export", str(run), "--csv"]) == 0
    assert (run / "trace.csv").is_file()
    assert "20 rows" in capsys.readouterr().out
    target = tmp_path / "elsewhere" / "x.csv"
    assert main(["export", str(run), "--csv", "--out", str(target)]) == 0
    assert target.read_text().splitlines()[0].startswith("time,q/l_hip_pitch,")
    (run / "trace.csv").unlink()
    assert main(["export", str(run)]) == 0  # CSV is the default format
    assert (run / "trace.csv").is_file()
    capsys.readouterr()
    assert main(["export", str(tmp_path / "none"), "--csv"]) == 1
    assert "no such trace file or run directory" in capsys.readouterr().err


def test_events_are_json_in_metadata(tmp_path: Path) -> None:
    import pyarrow.parquet as pq

    path = synthetic_writer(steps=10).write(tmp_path / "trace.parquet")
    meta = pq.read_schema(path).metadata
    events = json.loads(meta[b"lqpscen.events"])
    assert events == [
        {
            "time": 0.005,
            "event": "lift",
            "actions": [{"set_weight": {"posture": {"to": 2.0, "over": 0.5}}}],
        }
    ]
