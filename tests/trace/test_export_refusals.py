"""``lqpscen export`` never destroys what it exports: the run's sources by any path,
existing files without ``--overwrite`` (a damaged trace: ``test_corruption``)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from lqpscen.cli import main
from lqpscen.errors import TraceError
from lqpscen.trace import Trace
from lqpscen.trace.export import export_csv
from lqpscen.trace.journal import JOURNAL_FILE
from lqpscen.trace.synthetic import synthetic_writer


@pytest.fixture
def run(tmp_path: Path) -> Path:
    """A run directory with its trace, a summary and (as after a kill) a journal file."""
    run = tmp_path / "run"
    synthetic_writer(steps=20).write(run / "trace.parquet")
    (run / "summary.json").write_text('{"status": "ok"}\n')
    (run / JOURNAL_FILE).write_bytes(b"LQPJRNL1 a journal")
    return run


def _contents(run: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(run.iterdir())}


def _refused(args: list[str], capsys: pytest.CaptureFixture[str], *named: str) -> None:
    assert main(["export", *args]) == 2
    err = capsys.readouterr().err
    for text in named:
        assert text in err, err


@pytest.mark.parametrize("source", ["trace.parquet", "summary.json", JOURNAL_FILE])
def test_the_run_sources_are_refused_by_any_path(
    run: Path, tmp_path: Path, source: str, capsys: pytest.CaptureFixture[str]
) -> None:
    before = _contents(run)
    target = run / source
    (tmp_path / "sub").mkdir()
    link = tmp_path / "link.csv"
    link.symlink_to(target)
    hard = tmp_path / "hard.csv"
    os.link(target, hard)
    paths = [
        target,  # plainly
        tmp_path / "sub" / ".." / "run" / source,  # through ..
        link,  # through a symlink
        hard,  # a hard link to it
    ]
    for out in paths:
        for extra in ([], ["--overwrite"]):  # --overwrite does not change that
            _refused([str(run), "--out", str(out), *extra], capsys, f"{out}: is the run's source")
    assert _contents(run) == before
    # given the trace file instead of the run directory, its neighbours are sources too
    trace = str(run / "trace.parquet")
    _refused([trace, "--out", str(link)], capsys, "is the run's source")
    assert _contents(run) == before


def test_the_library_refuses_too(run: Path) -> None:
    trace = Trace.load(run)
    with pytest.raises(TraceError, match="is the run's source"):
        export_csv(trace, run / "trace.parquet", overwrite=True)


def test_existing_files_need_overwrite(run: Path, capsys: pytest.CaptureFixture[str]) -> None:
    other = run.parent / "mine.csv"
    other.write_text("precious")
    _refused([str(run), "--out", str(other)], capsys, f"{other}: exists; not overwritten")
    assert other.read_text() == "precious"
    assert main(["export", str(run), "--out", str(other), "--overwrite"]) == 0
    assert other.read_text().startswith("time,")
    # the default output beside the trace, too
    assert main(["export", str(run)]) == 0
    _refused([str(run)], capsys, f"{run / 'trace.csv'}: exists; not overwritten")
    assert main(["export", str(run), "--overwrite"]) == 0
    _refused([str(run), "--out", str(run.parent)], capsys, "is a directory")
    leftovers = [p.name for p in run.parent.rglob("*.tmp")]
    assert leftovers == []
