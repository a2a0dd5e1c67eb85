"""Run directories: unique, locked, probed before any work; text written atomically."""

from __future__ import annotations

import fcntl
import os
import shutil
from pathlib import Path

import pytest

from lqpscen.control.rundir import (
    LOCK_FILE,
    MAX_NAME,
    RunDirectory,
    write_text_atomically,
)
from lqpscen.errors import OutputError
from lqpscen.trace.durable import unique_temp_path


def test_default_directories_are_unique_even_within_one_microsecond(tmp_path: Path) -> None:
    paths = set()
    for _ in range(50):
        with RunDirectory.create(None, "stand", root=tmp_path) as run:
            assert run.path.is_dir() and run.path.parent == tmp_path
            assert run.path.name.startswith("stand-")
            paths.add(run.path)
    assert len(paths) == 50
    # the lock goes with the run
    assert not any((p / LOCK_FILE).exists() for p in paths)


def test_a_long_scenario_name_is_shortened_in_default_directories(tmp_path: Path) -> None:
    with RunDirectory.create(None, "n" * 240, root=tmp_path) as run:
        assert run.path.name.startswith("n" * MAX_NAME + "-")
        assert len(run.path.name) < 255


def test_an_explicit_name_too_long_for_the_file_system_is_refused(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match=r"is 300 bytes long; this file system allows"):
        RunDirectory.create(tmp_path / ("x" * 300), "stand")


def test_a_non_empty_out_is_refused_unless_overwrite_which_clears_it(tmp_path: Path) -> None:
    out = tmp_path / "run"
    (out / "plots").mkdir(parents=True)
    (out / "plots" / "tau.png").write_bytes(b"old")
    (out / "trace.parquet").write_bytes(b"old")
    with pytest.raises(OutputError, match=r"--out .*run: the directory is not empty \(plots, "):
        RunDirectory.create(out, "stand")
    assert (out / "trace.parquet").read_bytes() == b"old"  # nothing lost
    with RunDirectory.create(out, "stand", overwrite=True) as run:
        assert sorted(p.name for p in run.path.iterdir()) == [LOCK_FILE]
    assert list(out.iterdir()) == []


def test_a_file_in_the_way_is_refused(tmp_path: Path) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(OutputError, match="exists and is not a directory"):
        RunDirectory.create(f, "stand")
    with pytest.raises(OutputError, match="a file of that name is in the way|cannot create"):
        RunDirectory.create(f / "run", "stand")
    assert f.read_text() == "x"


def test_a_directory_written_by_another_run_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "run"
    busy = rf"being written by another lqpscen run \(pid {os.getpid()}\)"
    # another process (here another open file description) cannot take the lock
    with RunDirectory.create(out, "stand"), pytest.raises(OutputError, match=busy):
        RunDirectory.create(out, "stand", overwrite=True)
    # released: it can be used again
    with RunDirectory.create(out, "stand"):
        pass


def test_an_unwritable_directory_is_refused_before_any_work(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # root ignores permission bits: make the probe's write fail instead
    real_open = open

    def refuse(file: object, mode: str = "r", *args: object, **kwargs: object):  # type: ignore[no-untyped-def]
        if "w" in mode and "probe" in str(file):
            raise PermissionError(13, "Permission denied", str(file))
        return real_open(file, mode, *args, **kwargs)  # type: ignore[call-overload]

    monkeypatch.setattr("builtins.open", refuse)
    with pytest.raises(OutputError, match=r"cannot write in it \(Permission denied\)"):
        RunDirectory.create(tmp_path / "run", "stand")


def test_a_full_disk_is_refused_before_simulating(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    usage = shutil.disk_usage(tmp_path)
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage._replace(free=10 * 1024 * 1024))
    full = r"10 MB free, the run's outputs need about"
    with (
        RunDirectory.create(tmp_path / "run", "stand") as run,
        pytest.raises(OutputError, match=full),
    ):
        run.check_space(1_000_000)


def test_text_is_written_atomically_under_a_unique_name(tmp_path: Path) -> None:
    target = tmp_path / "summary.json"
    target.write_text("old")
    a, b = unique_temp_path(target), unique_temp_path(target)
    assert a != b and a.parent == tmp_path and str(os.getpid()) in a.name
    write_text_atomically(target, "new")
    assert target.read_text() == "new"
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]


def test_the_lock_is_an_flock(tmp_path: Path) -> None:
    with RunDirectory.create(tmp_path / "run", "stand") as run:
        fd = os.open(run.path / LOCK_FILE, os.O_RDWR)
        try:
            with pytest.raises(BlockingIOError):
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        finally:
            os.close(fd)
