"""The trace file: bit-exact round trips, chunking, partial runs, and every way a file is bad."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from lqpscen.errors import TraceError
from lqpscen.trace import Trace, TraceWriter
from lqpscen.trace.columns import META_FORMAT, META_METADATA
from lqpscen.trace.synthetic import synthetic_writer

COLS = ["time", "q/a", "tau/a", "tau/b"]


def _awkward(rng: np.random.Generator, n: int) -> np.ndarray:
    """Random rows with the float values that break naive formats."""
    data = rng.normal(size=(n, len(COLS))) * 10.0 ** rng.integers(-300, 300, size=(n, len(COLS)))
    data[:, 0] = np.arange(n) * 1e-3
    specials = [np.nan, np.inf, -np.inf, -0.0, 5e-324, np.finfo(float).max]
    for k, v in enumerate(specials):
        data[k % n, 1 + k % 3] = v
    return data


def test_round_trip_is_bit_exact_across_chunks(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    rows = _awkward(rng, 53)
    meta = {"robot": "icub", "scenario_text": "ünïcode\n[x]\n", "joints": json.dumps(["a", "b"])}
    w = TraceWriter(COLS, meta, chunk_rows=7)  # 53 rows: 7 full chunks and a partial one
    for r in rows:
        w.append(r)
    w.add_event(0.0125, "grasp", [{"grasp": {"hand": "l_hand", "object": "box"}}])
    w.events.append({"time": 0.03, "event": "release", "actions": []})
    path = w.write(tmp_path / "trace.parquet")

    t = Trace.load(tmp_path)  # a run directory resolves to its trace.parquet
    assert t.path == path
    assert t.columns == tuple(COLS)
    got = np.stack([t.array(c) for c in COLS], axis=1)
    # Bit-exact: compare the raw bytes, which also distinguishes -0.0 and NaN payloads.
    assert got.tobytes() == rows.tobytes()
    assert t.metadata == meta
    assert t.events == [
        {
            "time": 0.0125,
            "event": "grasp",
            "actions": [{"grasp": {"hand": "l_hand", "object": "box"}}],
        },
        {"time": 0.03, "event": "release", "actions": []},
    ]
    assert t.joints == ["a", "b"]
    assert t.robot == "icub"
    assert len(t) == 53


def test_dict_rows_fill_missing_with_nan_and_reject_unknown_names() -> None:
    w = TraceWriter(COLS, {})
    w.append({"time": 0.0, "tau/a": 1.5})
    row = w.data()[:, 0]
    assert row[0] == 0.0 and row[2] == 1.5
    assert np.isnan(row[1]) and np.isnan(row[3])
    with pytest.raises(
        TraceError, match=r"unknown trace column 'tau/c' \(did you mean 'tau/b' or 'tau/a'\?\)"
    ):
        w.append({"time": 0.001, "tau/c": 1.0})
    with pytest.raises(TraceError, match=r"shape \(3,\), expected \(4,\)"):
        w.append([0.0, 1.0, 2.0])


def test_partial_runs_can_be_written_at_any_time(tmp_path: Path) -> None:
    w = synthetic_writer(steps=0)
    path = tmp_path / "trace.parquet"
    w.write(path)
    assert len(Trace.load(path)) == 0  # a run that stopped before its first step
    full = synthetic_writer(steps=30)
    data = full.data()
    for j in range(10):
        w.append(data[:, j])
    w.write(path)
    assert len(Trace.load(path)) == 10
    for j in range(10, 30):
        w.append(data[:, j])
    w.write(path)
    t = Trace.load(path)
    assert np.array_equal(t.array("tau/l_knee"), data[full.index["tau/l_knee"]])
    # Only the final file, no temporary left behind.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trace.parquet"]


def test_writer_rejects_bad_definitions() -> None:
    with pytest.raises(TraceError, match="repeat: tau/a"):
        TraceWriter(["time", "tau/a", "tau/a"], {})
    with pytest.raises(TraceError, match="must include 'time'"):
        TraceWriter(["tau/a"], {})
    with pytest.raises(TraceError, match="str to str"):
        TraceWriter(["time"], {"dt": 0.001})  # type: ignore[dict-item]
    w = TraceWriter(["time"], {})
    with pytest.raises(TraceError, match="lacks actions"):
        w.events.append({"time": 1.0, "event": "x"})
    with pytest.raises(TraceError, match="not JSON-serialisable"):
        w.events.append({"time": 1.0, "event": "x", "actions": [object()]})


def test_group_array_and_unknown_names() -> None:
    t = Trace.from_table(synthetic_writer(steps=5).to_table())
    tau = t.group("tau")
    assert list(tau) == [
        "l_hip_pitch",
        "l_knee",
        "l_ankle_pitch",
        "r_hip_pitch",
        "r_knee",
        "torso_pitch",
    ]
    assert np.array_equal(tau["l_knee"], t.array("tau/l_knee"))
    assert t.group("tau/").keys() == tau.keys()
    with pytest.raises(
        TraceError, match=r"unknown trace column 'tau/l_kne' \(did you mean 'tau/l_knee'"
    ):
        t.array("tau/l_kne")
    with pytest.raises(ValueError):
        t.array("tau/l_knee")[0] = 1.0  # read-only view: the trace cannot be changed by accident


def test_to_arrow_and_to_pandas() -> None:
    t = Trace.from_table(synthetic_writer(steps=5).to_table())
    table = t.to_arrow()
    assert table.column_names == list(t.columns)
    assert Trace.from_table(table).metadata == t.metadata
    try:
        import pandas  # noqa: F401
    except ImportError:
        with pytest.raises(TraceError, match="needs pandas, which is not installed"):
            t.to_pandas()
    else:
        assert list(t.to_pandas().columns) == list(t.columns)


# --- bad files -------------------------------------------------------------------------


def _good_file(tmp_path: Path) -> Path:
    return synthetic_writer(steps=200).write(tmp_path / "trace.parquet")


def test_missing_paths(tmp_path: Path) -> None:
    with pytest.raises(TraceError, match=f"{tmp_path / 'nope'}: no such trace file"):
        Trace.load(tmp_path / "nope")
    with pytest.raises(TraceError, match="run directory has no trace.parquet"):
        Trace.load(tmp_path)


@pytest.mark.parametrize("keep", [0.0, 0.5, 0.95])
def test_truncated_file_names_the_path(tmp_path: Path, keep: float) -> None:
    path = _good_file(tmp_path)
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])
    with pytest.raises(
        TraceError, match=rf"{path}: not a readable Parquet file \(corrupt or truncated"
    ):
        Trace.load(path)


def test_garbage_and_corrupted_files(tmp_path: Path) -> None:
    path = tmp_path / "x.parquet"
    path.write_bytes(b"PAR1 this is not parquet at all PAR1")
    with pytest.raises(TraceError, match=str(path)):
        Trace.load(path)
    good = _good_file(tmp_path)
    raw = bytearray(good.read_bytes())
    mid = len(raw) // 2
    raw[mid - 200 : mid + 200] = bytes(400)  # zero a block of column data
    good.write_bytes(bytes(raw))
    with pytest.raises(TraceError, match=str(good)):
        Trace.load(good)


def test_not_a_lqpscen_trace(tmp_path: Path) -> None:
    path = tmp_path / "other.parquet"
    pq.write_table(pa.table({"time": [0.0, 1.0]}), path)
    with pytest.raises(TraceError, match="a Parquet file but not a lqpscen trace"):
        Trace.load(path)
    schema = pa.schema([pa.field("time", pa.float64())], metadata={META_FORMAT: "99"})
    pq.write_table(pa.table({"time": [0.0]}, schema=schema), path)
    with pytest.raises(TraceError, match="format '99' is not supported"):
        Trace.load(path)
    schema = pa.schema(
        [pa.field("time", pa.float64()), pa.field("tau/a", pa.string())],
        metadata={META_FORMAT: "1", META_METADATA: "{}"},
    )
    pq.write_table(pa.table({"time": [0.0], "tau/a": ["x"]}, schema=schema), path)
    with pytest.raises(TraceError, match=r"not float64: \['tau/a'\]"):
        Trace.load(path)
    schema = pa.schema(
        [pa.field("time", pa.float64())], metadata={META_FORMAT: "1", META_METADATA: "{"}
    )
    pq.write_table(pa.table({"time": [0.0]}, schema=schema), path)
    with pytest.raises(TraceError, match="metadata is not valid JSON"):
        Trace.load(path)


def test_time_must_increase() -> None:
    with pytest.raises(TraceError, match="not strictly increasing at row 2"):
        Trace({"time": np.array([0.0, 0.1, 0.1])})
    with pytest.raises(TraceError, match="no 'time' column"):
        Trace({"tau/a": np.zeros(2)})


def test_written_table_is_the_file_bit_for_bit(tmp_path: Path) -> None:
    """A run's summaries are computed from :meth:`TraceWriter.written` instead of the file
    read back: the two traces must be the same, bytes, metadata and events."""
    rng = np.random.default_rng(7)
    rows = _awkward(rng, 29)
    w = TraceWriter(COLS, {"robot": "icub"}, chunk_rows=8, journal=tmp_path / "trace.journal")
    for r in rows:
        w.append(r)
    w.add_event(0.004, "switch", [{"contact": "left_foot"}])
    with pytest.raises(TraceError, match="not been written"):
        w.written()
    path = w.write(tmp_path / "trace.parquet")

    on_disk = Trace.load(path)
    in_memory = Trace.from_table(w.written(), path)
    assert in_memory.columns == on_disk.columns
    for c in COLS:
        assert in_memory.array(c).tobytes() == on_disk.array(c).tobytes()
    assert in_memory.metadata == on_disk.metadata
    assert in_memory.events == on_disk.events
