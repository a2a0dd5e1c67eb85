"""Durable writes: unique temporary names, fsync before the rename, the directory after,
nothing left behind, nothing overwritten that was not meant to be."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from lqpscen.errors import TraceError
from lqpscen.trace import durable
from lqpscen.trace.durable import unique_temp_path, write_atomically, write_bytes_atomically
from lqpscen.trace.synthetic import synthetic_writer


def test_temporary_names_are_unique_per_process_and_call(tmp_path: Path) -> None:
    target = tmp_path / "trace.parquet"
    names = {unique_temp_path(target).name for _ in range(50)}
    assert len(names) == 50
    for name in names:
        assert name.startswith(f".trace.parquet.{os.getpid()}.") and name.endswith(".tmp")
        assert name != "trace.parquet.tmp"
    assert all(unique_temp_path(target).parent == tmp_path for _ in range(3))


class _Calls:
    """Records fsync (of a file or a directory), rename and link, in order."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch) -> None:
        self.log: list[tuple[str, str]] = []
        fsync, replace, link = os.fsync, os.replace, os.link

        def rec_fsync(fd: int) -> None:
            kind = "dir" if stat.S_ISDIR(os.fstat(fd).st_mode) else "file"
            self.log.append(("fsync", kind))
            fsync(fd)

        def rec_replace(a: object, b: object) -> None:
            self.log.append(("rename", Path(str(b)).name))
            replace(a, b)  # type: ignore[arg-type]

        def rec_link(a: object, b: object) -> None:
            self.log.append(("link", Path(str(b)).name))
            link(a, b)  # type: ignore[arg-type]

        monkeypatch.setattr(os, "fsync", rec_fsync)
        monkeypatch.setattr(os, "replace", rec_replace)
        monkeypatch.setattr(os, "link", rec_link)


def test_file_is_fsynced_before_its_rename_and_the_directory_after(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls = _Calls(monkeypatch)
    synthetic_writer(steps=20).write(tmp_path / "trace.parquet")
    assert calls.log == [("fsync", "file"), ("rename", "trace.parquet"), ("fsync", "dir")]
    calls.log.clear()
    write_bytes_atomically(tmp_path / "new.json", b"{}", overwrite=False)
    assert calls.log == [("fsync", "file"), ("link", "new.json"), ("fsync", "dir")]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new.json", "trace.parquet"]


def test_no_overwrite_refuses_and_leaves_nothing_behind(tmp_path: Path) -> None:
    target = tmp_path / "summary.json"
    target.write_text("theirs")
    with pytest.raises(TraceError, match=f"{target}: exists; not overwritten"):
        write_bytes_atomically(target, b"mine", overwrite=False)
    assert target.read_text() == "theirs"
    write_bytes_atomically(target, b"mine")  # overwrite=True replaces it
    assert target.read_text() == "mine"
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]


def test_a_file_appearing_meanwhile_is_not_overwritten(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Between the check and the rename another process creates the file: the hard-link
    publication fails on it instead of replacing it."""
    target = tmp_path / "out.csv"

    def racing_write(f: object) -> None:
        target.write_text("theirs")

    with pytest.raises(TraceError, match="exists; not overwritten"):
        write_atomically(target, racing_write, overwrite=False)
    assert target.read_text() == "theirs"
    assert [p.name for p in tmp_path.iterdir()] == ["out.csv"]


def test_a_failing_write_leaves_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    target = tmp_path / "trace.parquet"
    target.write_bytes(b"old")

    def failing(f: object) -> None:
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError, match="disk on fire"):
        write_atomically(target, failing)
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["trace.parquet"]


def test_directory_fsync_is_skipped_where_unsupported(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    tried: list[object] = []

    def refuse(path: object, flags: int, *args: object) -> int:
        tried.append(path)
        raise PermissionError("directories cannot be opened here")

    monkeypatch.setattr(durable.os, "open", refuse)
    durable.fsync_directory(tmp_path)  # no error: nothing to do on such a system
    assert tried == [tmp_path]  # it did try to open the directory
