"""Provenance collected from the running process, and CSV export (API and command)."""

from __future__ import annotations

import csv
import hashlib
import json
import sys
from pathlib import Path
from types import ModuleType, SimpleNamespace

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


_BUILD_MODULES = ("piqp.piqp_python_avx512", "piqp.piqp_python_avx2", "piqp.piqp_python")


def _fake_piqp(monkeypatch: pytest.MonkeyPatch, cpu: set[str], loaded: list[str] | None) -> None:
    """Stand in for PIQP as imported on a CPU with the flags ``cpu``, after ``loaded``
    builds were imported (``None``: PIQP is not installed).

    PIQP's ``__init__`` keeps its ``instruction_set`` extension as an attribute and
    deletes each build's attribute, leaving the build only in ``sys.modules``: the
    fake has exactly that shape, so the detection is exercised whatever this host is.
    """
    for name in _BUILD_MODULES:
        monkeypatch.delitem(sys.modules, name, raising=False)
    if loaded is None:
        monkeypatch.setitem(sys.modules, "piqp", None)  # import piqp raises ImportError
        return
    fake = ModuleType("piqp")
    fake.instruction_set = SimpleNamespace(  # type: ignore[attr-defined]
        avx2="avx2" in cpu, avx512f="avx512f" in cpu
    )
    monkeypatch.setitem(sys.modules, "piqp", fake)
    for name in loaded:
        monkeypatch.setitem(sys.modules, name, ModuleType(name))


@pytest.mark.parametrize(
    ("cpu", "loaded", "expected"),
    [
        ({"avx2", "avx512f"}, ["piqp.piqp_python_avx512"], ("avx512", "avx2,avx512f")),
        ({"avx2"}, ["piqp.piqp_python_avx2"], ("avx2", "avx2")),
        (set(), ["piqp.piqp_python"], ("generic", "")),
        # the generic build imported explicitly beside the native one (as the golden
        # tests do to compare builds) does not hide the native one
        (
            {"avx2", "avx512f"},
            ["piqp.piqp_python", "piqp.piqp_python_avx512"],
            ("avx512", "avx2,avx512f"),
        ),
        ({"avx2"}, ["piqp.piqp_python", "piqp.piqp_python_avx2"], ("avx2", "avx2")),
        ({"avx2"}, [], ("unknown", "avx2")),
        (set(), None, ("not installed", "")),
    ],
    ids=["avx512", "avx2", "generic", "avx512+generic", "avx2+generic", "unknown", "absent"],
)
def test_piqp_build_detection(
    monkeypatch: pytest.MonkeyPatch,
    cpu: set[str],
    loaded: list[str] | None,
    expected: tuple[str, str],
) -> None:
    _fake_piqp(monkeypatch, cpu, loaded)
    assert piqp_instruction_set() == expected
    p = collect_provenance("", "x.toml")
    assert (p["piqp_instruction_set"], p["cpu_flags"]) == expected


def test_piqp_build_in_this_process_is_one_the_cpu_supports() -> None:
    """Whatever this host is: the build reported is loaded, and is one PIQP would pick
    only on a CPU with the flags it reports (AVX-512 needs avx512f, AVX2 needs avx2)."""
    import piqp

    build, flags = piqp_instruction_set()
    has = set(flags.split(",")) - {""}
    assert has == {f for f in ("avx2", "avx512f") if getattr(piqp.instruction_set, f)}
    assert build in ("avx512", "avx2", "generic")
    assert f"piqp.piqp_python_{build}" in sys.modules or build == "generic"
    assert build != "avx512" or "avx512f" in has
    assert build != "avx2" or "avx2" in has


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
    assert main(["export", str(tmp_path / "none"), "--csv"]) == 2  # unreadable input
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
