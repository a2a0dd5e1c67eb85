"""``lqpscen sweep`` (lqpscen/commands/sweep.py): exit codes and messages of what is
refused before any run, an all-invalid sweep as rows, and ``sweep report``."""

from __future__ import annotations

from pathlib import Path

import pyarrow.parquet as pq
import pytest

from lqpscen.cli import main

ROOT = Path(__file__).resolve().parents[2]
STAND = str(ROOT / "scenarios" / "stand.toml")


def test_a_bad_path_is_a_located_error_and_nothing_is_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "s"
    code = main(["sweep", STAND, "--set", "tasks.balance.stifness=10,20", "--out", str(out), "-q"])
    assert code == 1
    err = capsys.readouterr().err
    assert (
        "--set tasks.balance.stifness=10,20: tasks.balance.stifness: tasks.balance has no key "
        in err
    )
    assert "(did you mean 'stiffness'?)" in err
    assert not out.exists()


def test_command_line_checks(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sweep", STAND, "--set", "tasks.balance.stiffness=1"]) == 2  # no --out
    assert "--out DIR is required" in capsys.readouterr().err
    args = ["sweep", STAND, "--set", "tasks.balance.stiffness=1", "--out", str(tmp_path / "x")]
    assert main([*args, "--backend", "dask"]) == 2
    assert "unknown backend 'dask'; valid: local, ray" in capsys.readouterr().err
    assert main([*args, "--random", "0"]) == 2
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "f").write_text("x")
    assert main([*args[:-1], str(tmp_path / "full"), "-q"]) == 2
    assert "not empty and holds no sweep" in capsys.readouterr().err


def test_invalid_variants_are_rows_and_the_report_prints_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "s"
    code = main(
        ["sweep", STAND, "--set", "tasks.balance.stiffness=-1,-2", "--out", str(out), "-q", "--csv"]
    )
    assert code == 3
    rows = pq.read_table(out / "results.parquet").to_pylist()
    assert [(r["variant"], r["status"], r["failure_kind"]) for r in rows] == [
        ("v000", "invalid", "invalid"),
        ("v001", "invalid", "invalid"),
    ]
    assert "must be >= 0, got -2" in rows[1]["failure_message"]
    assert (out / "results.csv").read_text().startswith('"variant","tasks.balance.stiffness"')
    capsys.readouterr()
    assert main(["sweep", "report", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "v001" in printed and "invalid" in printed
