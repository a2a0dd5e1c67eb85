"""Corruption is detected: page checksums are written and verified; every command that
reads a damaged trace exits 2 naming it; traces written without checksums still load."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from lqpscen.cli import main
from lqpscen.errors import TraceError
from lqpscen.trace import Trace
from lqpscen.trace.synthetic import synthetic_writer
from lqpscen.trace.writer import write_table_atomically

GOLDEN = Path(__file__).resolve().parents[1] / "golden"
SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def flip_bytes_in_a_page(path: Path, column: str, n: int = 200, seed: int = 0) -> None:
    """Invert ``n`` bytes in the second half of the first page of ``column``'s values
    (its dictionary page, where pyarrow writes one: the values themselves), leaving
    the page header intact."""
    meta = pq.ParquetFile(path).metadata
    names = [meta.row_group(0).column(i).path_in_schema for i in range(meta.num_columns)]
    chunk = meta.row_group(0).column(names.index(column))
    start = chunk.dictionary_page_offset or chunk.data_page_offset
    end = (
        chunk.data_page_offset if chunk.has_dictionary_page else start + chunk.total_compressed_size
    )
    lo = (start + end) // 2
    assert end - lo > n, "the page is too small for the test"
    raw = bytearray(path.read_bytes())
    rng = np.random.default_rng(seed)
    for at in rng.choice(np.arange(lo, end), size=n, replace=False):
        raw[at] ^= 0xFF
    path.write_bytes(bytes(raw))


@pytest.fixture
def damaged(tmp_path: Path) -> Path:
    """A run directory whose trace has 200 inverted bytes in one data page."""
    run = tmp_path / "run"
    path = synthetic_writer(steps=2000).write(run / "trace.parquet")
    flip_bytes_in_a_page(path, "tau/l_knee")
    return run


def test_a_damaged_page_is_an_error_naming_the_file(damaged: Path) -> None:
    path = damaged / "trace.parquet"
    with pytest.raises(TraceError, match=rf"{path}: corrupt: a page checksum does not match"):
        Trace.load(damaged)


def test_the_checksum_catches_what_decoding_cannot(tmp_path: Path) -> None:
    """Uncompressed, damaged values decode into other numbers without complaint: only
    the page checksum tells (compressed, the checksum is checked first, too)."""
    table = synthetic_writer(steps=2000).to_table()
    path = tmp_path / "trace.parquet"
    write_table_atomically(table, path, compression="none")
    flip_bytes_in_a_page(path, "tau/l_knee")
    unverified = pq.read_table(path)  # what every reader did before checksums
    assert not unverified.equals(table)
    with pytest.raises(TraceError, match=rf"{path}: corrupt: a page checksum does not match"):
        Trace.load(path)


def test_traces_without_checksums_still_load(tmp_path: Path) -> None:
    table = synthetic_writer(steps=50).to_table()
    path = tmp_path / "old.parquet"
    pq.write_table(table, path, compression="zstd", write_page_checksum=False)
    assert Trace.load(path).to_arrow().equals(table)
    for golden in sorted(GOLDEN.glob("*.parquet")):  # written before checksums
        assert len(Trace.load(golden)) > 0, golden


def test_diff_exits_2_naming_the_damaged_trace(
    damaged: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    good = synthetic_writer(steps=2000).write(tmp_path / "good" / "trace.parquet")
    assert main(["diff", str(damaged), str(good)]) == 2
    err = capsys.readouterr().err
    assert f"{damaged / 'trace.parquet'}: corrupt: a page checksum does not match" in err


def test_golden_exits_2_naming_the_damaged_golden_trace(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    golden_dir = tmp_path / "golden"
    stored = Trace.load(GOLDEN / "stand.parquet").write(golden_dir / "stand.parquet")
    flip_bytes_in_a_page(stored, "tau/l_knee")
    # the stored trace is read (for its duration) before anything is simulated
    code = main(["golden", str(SCENARIOS / "stand.toml"), "--dir", str(golden_dir)])
    out = capsys.readouterr().out
    assert code == 2
    assert f"stand: UNREADABLE golden trace: {stored}: corrupt: a page checksum" in out


def test_export_exits_2_naming_the_damaged_trace(
    damaged: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["export", str(damaged)]) == 2
    err = capsys.readouterr().err
    assert f"{damaged / 'trace.parquet'}: corrupt: a page checksum does not match" in err
    assert not (damaged / "trace.csv").exists()
