"""Hostile command-line values: every numeric edge of ``run``, ``golden``, ``compile`` and
``diff`` is refused before any work with exit 2, a message naming the option and its
range, and nothing written; ``golden`` against a missing directory exits 2, and an
interrupted ``golden`` exits 130 leaving its golden traces as they were (README,
"Commands" and "Comparing runs and golden traces")."""

from __future__ import annotations

import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest

from lqpscen.cli import main
from lqpscen.control.result import Failure
from lqpscen.errors import TraceError
from lqpscen.trace import Tolerance, Tolerances, Trace
from lqpscen.trace.synthetic import synthetic_trace

ROOT = Path(__file__).parents[2]
STAND = ROOT / "scenarios" / "stand.toml"
GOLDEN = ROOT / "tests" / "golden" / "stand.parquet"

#: Only stops a hung child; a slow host stays far inside them. Not timing assertions.
STARTUP_BOUND = 600.0  # s
SHUTDOWN_BOUND = 300.0  # s
pytestmark = pytest.mark.timeout(1200)


@pytest.fixture(scope="module")
def traces(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """Two traces whose torques differ by 0.02 N·m from t = 0.5 s: beyond any default."""
    root = tmp_path_factory.mktemp("traces")
    a = synthetic_trace(steps=1000, dt=1e-3)
    data = {c: a.array(c).copy() for c in a.columns}
    data["tau/r_knee"] = data["tau/r_knee"] + 0.02 * (a.time >= 0.5)
    b = Trace(data, a.metadata, a.events)
    return a.write(root / "a.parquet"), b.write(root / "b.parquet")


@pytest.fixture()
def golden_dir(tmp_path: Path) -> Path:
    """A golden directory holding a copy of the committed stand trace."""
    d = tmp_path / "golden"
    d.mkdir()
    shutil.copy(GOLDEN, d / "stand.parquet")
    return d


def snapshot(directory: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir())}


NUMBERS_BAD_AS_DURATION = [
    ("nan", "must be a finite number of seconds > 0, got nan"),
    ("inf", "must be a finite number of seconds > 0, got inf"),
    ("-inf", "must be a finite number of seconds > 0, got -inf"),
    ("-1", "must be a finite number of seconds > 0, got -1.0"),
    ("0", "must be a finite number of seconds > 0, got 0.0"),
    ("1e-320", "1e-320 s is shorter than one control period (controller.dt = 0.002 s)"),
]


@pytest.mark.parametrize(("value", "message"), NUMBERS_BAD_AS_DURATION)
def test_run_duration(
    value: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert main(["run", str(STAND), "--duration", value, "--out", str(out), "--quiet"]) == 2
    captured = capsys.readouterr()
    assert captured.err == f"error: --duration {message}\n"
    assert captured.out == ""
    assert not out.exists()


@pytest.mark.parametrize(("value", "message"), NUMBERS_BAD_AS_DURATION)
@pytest.mark.parametrize("update", [False, True], ids=["check", "update"])
def test_golden_duration(
    value: str,
    message: str,
    update: bool,
    golden_dir: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    before = snapshot(golden_dir)
    args = ["golden", str(STAND), "--dir", str(golden_dir), "--duration", value]
    assert main([*args, "--update"] if update else args) == 2
    captured = capsys.readouterr()
    assert captured.err == f"error: --duration {message}\n"
    assert captured.out == ""
    assert snapshot(golden_dir) == before


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("nan", "--at must be a finite number of seconds >= 0, got nan"),
        ("inf", "--at must be a finite number of seconds >= 0, got inf"),
        ("-1", "--at must be a finite number of seconds >= 0, got -1.0"),
        ("1e308", "--at 1e+308 s is after the end of the scenario (5.0 s)"),
    ],
)
def test_compile_at(
    value: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    saved = tmp_path / "qps"
    assert main(["compile", str(STAND), "--at", value, "--save", str(saved)]) == 2
    captured = capsys.readouterr()
    assert captured.err == f"error: {message}\n"
    assert captured.out == ""
    assert not saved.exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--atol", "nan"], "--atol must be finite and >= 0, got nan"),
        (["--atol", "inf"], "--atol must be finite and >= 0, got inf"),
        (["--atol", "-1"], "--atol must be finite and >= 0, got -1.0"),
        (["--rtol", "nan"], "--rtol must be finite and >= 0, got nan"),
        (["--rtol", "-inf"], "--rtol must be finite and >= 0, got -inf"),
        (["--rtol", "-1e-320"], "--rtol must be finite and >= 0, got -1e-320"),
        (
            ["--group-tol", "tau=nan"],
            "--group-tol 'tau=nan': ATOL must be finite and >= 0, got nan",
        ),
        (
            ["--group-tol", "tau=1e-3,inf"],
            "--group-tol 'tau=1e-3,inf': RTOL must be finite and >= 0, got inf",
        ),
        (
            ["--group-tol", "q=-1"],
            "--group-tol 'q=-1': ATOL must be finite and >= 0, got -1.0",
        ),
        (["--top", "-1"], "--top must be a whole number >= 0, got -1"),
    ],
)
def test_diff_tolerances_and_counts(
    args: list[str],
    message: str,
    traces: tuple[Path, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    a, b = traces
    plot, rec = tmp_path / "diff.png", tmp_path / "diff.rrd"
    cmd = ["diff", str(a), str(b), *args, "--plot", str(plot), "--recording", str(rec)]
    assert main(cmd) == 2
    captured = capsys.readouterr()
    assert captured.err == f"error: {message}\n"
    assert captured.out == ""
    assert not plot.exists() and not rec.exists()


def test_a_nan_tolerance_no_longer_lets_different_traces_pass(
    traces: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    a, b = traces
    assert main(["diff", str(a), str(b)]) == 1  # 0.02 N·m is beyond the default
    assert main(["diff", str(a), str(b), "--atol", "nan"]) == 2  # it was 0: "within"
    assert main(["diff", str(a), str(b), "--atol", "1e308"]) == 0  # huge but a tolerance
    capsys.readouterr()


def test_tolerances_refuse_non_finite_values_whoever_builds_them() -> None:
    with pytest.raises(TraceError, match=r"^atol must be finite and >= 0, got nan$"):
        Tolerances(atol=math.nan)
    with pytest.raises(TraceError, match=r"^rtol must be finite and >= 0, got inf$"):
        Tolerance(rtol=math.inf)
    with pytest.raises(TraceError, match=r"^atol must be finite and >= 0, got -1.0$"):
        Tolerances().overridden(atol=-1.0)


# --------------------------------------------------------------------------- golden


def test_golden_against_a_missing_directory_exits_2_naming_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    missing = tmp_path / "no" / "golden"
    assert main(["golden", str(STAND), "--dir", str(missing)]) == 2
    captured = capsys.readouterr()
    assert captured.err == (
        f"error: --dir {missing}: no such directory; create the golden traces with --update\n"
    )
    assert captured.out == ""
    assert not missing.exists()
    a_file = tmp_path / "golden.txt"
    a_file.write_text("not a directory")
    for extra in ([], ["--update"]):
        assert main(["golden", str(STAND), "--dir", str(a_file), *extra]) == 2
        assert capsys.readouterr().err == f"error: --dir {a_file}: not a directory\n"
    assert a_file.read_text() == "not a directory"


def test_golden_checks_every_scenario_before_running_any(
    golden_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('[scenario]\nname = "bad"\nduration = nan\n')

    def no_run(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("a scenario ran before every scenario was checked")

    monkeypatch.setattr("lqpscen.control.run.run_scenario", no_run)
    before = snapshot(golden_dir)
    assert main(["golden", str(STAND), str(bad), "--dir", str(golden_dir), "--update"]) == 1
    assert snapshot(golden_dir) == before


def _interrupted_run(*args: Any, **kwargs: Any) -> Any:
    failure = Failure("interrupted", 0.25, "interrupted by SIGINT at t=0.250 s")
    return SimpleNamespace(result=SimpleNamespace(failure=failure), trace=None)


@pytest.mark.parametrize("update", [False, True], ids=["check", "update"])
def test_golden_interrupted_during_its_run_exits_130_and_compares_nothing(
    update: bool,
    golden_dir: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.setattr("lqpscen.control.run.run_scenario", _interrupted_run)
    before = snapshot(golden_dir)
    args = ["golden", str(STAND), "--dir", str(golden_dir)]
    assert main([*args, "--update"] if update else args) == 130
    out = capsys.readouterr().out
    what = "not updated" if update else "not checked"
    assert out == f"stand: interrupted at t=0.250 s; golden trace {what}\n"
    assert snapshot(golden_dir) == before


def test_golden_interrupted_outside_its_run_exits_130(
    golden_dir: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def ctrl_c(*args: Any, **kwargs: Any) -> Any:
        raise KeyboardInterrupt

    monkeypatch.setattr("lqpscen.control.run.run_scenario", ctrl_c)
    before = snapshot(golden_dir)
    assert main(["golden", str(STAND), "--dir", str(golden_dir), "--update"]) == 130
    captured = capsys.readouterr()
    assert captured.err == "golden: interrupted after 0 of 1 scenarios\n"
    assert "INCOMPATIBLE" not in captured.out
    assert snapshot(golden_dir) == before


def test_ctrl_c_during_golden_exits_130_and_leaves_the_golden_trace(
    golden_dir: Path, tmp_path: Path
) -> None:
    """A real SIGINT, once the command has started the scenario's run (its temporary
    run directory exists): formerly exit 2 and "INCOMPATIBLE", with advice to update."""
    before = snapshot(golden_dir)
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = {**os.environ, "TMPDIR": str(tmp)}
    cmd = ["golden", str(STAND), "--dir", str(golden_dir), "--update", "--duration", "5"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "lqpscen", *cmd],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        stdin=subprocess.DEVNULL,
        text=True,
    )
    try:
        deadline = time.monotonic() + STARTUP_BOUND
        while not any(tmp.glob("lqpscen-golden-*")) and proc.poll() is None:
            assert time.monotonic() < deadline, "the run never started"
            time.sleep(0.05)
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=SHUTDOWN_BOUND)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, (out, err)
    assert "interrupted" in out + err
    assert "INCOMPATIBLE" not in out and "Traceback" not in err
    assert snapshot(golden_dir) == before
    assert not any(tmp.glob("lqpscen-golden-*"))  # the temporary run directory is gone too
