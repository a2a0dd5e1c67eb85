"""Whole runs against DART: stand and reach acceptance, determinism, failure kinds.

Short simulated durations keep this file at about a minute of wall time.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from lqpscen import spec
from lqpscen.cli import main
from lqpscen.commands.run import STARTED
from lqpscen.control.result import FAILURE_EXIT_CODES, RunOptions
from lqpscen.control.run import run_scenario
from lqpscen.model import Robot
from lqpscen.trace import columns as C
from lqpscen.trace.reader import Trace

from .conftest import SCENARIOS, stand_text  # type: ignore[import-not-found]


def _run(path: Path, out: Path, *extra: str) -> int:
    return main(["run", str(path), "--out", str(out), "--quiet", "--no-recording", *extra])


@pytest.fixture(scope="module")
def stand_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("stand")
    assert _run(SCENARIOS / "stand.toml", out, "--duration", "1.0") == 0
    return out


def test_stand_keeps_the_com_within_5_mm(stand_run: Path) -> None:
    trace = Trace.load(stand_run)
    com = np.stack([trace.array(f"com/{a}") for a in "xy"], axis=1)
    drift = np.linalg.norm(com - com[0], axis=1)
    assert drift.max() < 5e-3
    assert trace.array("base/z").min() > 0.5
    # both feet carry the robot: total normal force ≈ m g once settled
    fz = trace.array("contact/left_foot/fz") + trace.array("contact/right_foot/fz")
    weight = Robot.icub().total_mass * 9.81
    assert np.median(fz[len(fz) // 2 :]) == pytest.approx(weight, rel=0.05)


def test_stand_trace_has_the_documented_columns(stand_run: Path) -> None:
    trace = Trace.load(stand_run)
    cols = set(trace.columns)
    robot = Robot.icub()
    for j in robot.joint_names:
        assert {f"q/{j}", f"v/{j}", f"tau/{j}"} <= cols
    required = {
        "time",
        *C.base_columns(),
        *C.com_columns(),
        *C.zmp_columns(),
        "task/balance/error",
        "task/balance/weight",
        "contact/left_foot/active",
        "contact/left_foot/fz",
        "contact/left_foot/p0/x",
        "qp_force/left_foot/z",
        "sim_force/left_foot/z",
        "solver/status",
        "solver/iterations",
        "solver/solve_ms",
    }
    assert required <= cols
    assert np.all(trace.array("solver/status") == 0)
    # the QP's contact forces and the simulator's agree on the load once settled
    qp = trace.array("qp_force/left_foot/z")[100:]
    sim = trace.array("sim_force/left_foot/z")[100:]
    assert np.median(np.abs(qp - sim)) < 0.05 * np.median(sim)


def test_stand_summary(stand_run: Path) -> None:
    summary = json.loads((stand_run / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["failure"] is None
    assert summary["sim_time"] == pytest.approx(1.0)
    dt = spec.load(SCENARIOS / "stand.toml").controller.dt
    assert summary["steps"] == round(1.0 / dt)
    assert summary["real_time_factor"] > 0
    assert set(summary["timing"]) == {"step_ms", "solve_ms", "split_ms"}
    split = summary["timing"]["split_ms"]
    assert list(split) == [
        "model",
        "tasks",
        "assembly",
        "solve",
        "simulation",
        "recording",
        "other",
    ]
    assert all(0.0 <= s["median"] <= s["p95"] for s in split.values())
    # the parts are consecutive pieces of one step: their medians cannot exceed the
    # step's p95 (the step's own timer starts a little earlier and ends a little later)
    assert sum(s["median"] for s in split.values()) <= summary["timing"]["step_ms"]["p95"] * 1.5
    assert split["solve"]["median"] == pytest.approx(
        summary["timing"]["solve_ms"]["median"], rel=0.2, abs=0.05
    )
    assert (stand_run / "plots").is_dir() and list((stand_run / "plots").glob("*.png"))


def test_reach_gets_the_hand_to_the_target_within_limits(tmp_path: Path) -> None:
    out = tmp_path / "reach"
    assert _run(SCENARIOS / "reach.toml", out) == 0
    trace = Trace.load(out)
    scenario = spec.load(SCENARIOS / "reach.toml")
    target = np.array(scenario.tasks["reach"].position.target)
    hand = np.array([trace.array(f"frame/l_hand/{a}")[-1] for a in "xyz"])
    assert np.linalg.norm(hand - target) < 0.01
    robot = Robot.icub()
    lim = robot.limits
    q = np.stack([trace.array(f"q/{j}") for j in robot.joint_names], axis=1)
    assert np.all(q >= lim.q_min - 1e-3) and np.all(q <= lim.q_max + 1e-3)
    assert trace.array("base/z").min() > 0.5


def test_same_inputs_give_a_bit_identical_trace(tmp_path: Path) -> None:
    sc = spec.load(SCENARIOS / "stand.toml")
    from lqpscen.control.result import RunOptions

    a = run_scenario(
        sc, tmp_path / "a", options=RunOptions(duration=0.2), recording=False, plots=False
    )
    b = run_scenario(
        sc, tmp_path / "b", options=RunOptions(duration=0.2), recording=False, plots=False
    )
    ta, tb = Trace.load(a.trace), Trace.load(b.trace)
    assert ta.columns == tb.columns
    for c in ta.columns:
        if c in C.TIMING_COLUMNS:
            continue
        np.testing.assert_array_equal(ta.array(c), tb.array(c), err_msg=c)


def _failed(out: Path, kind: str) -> dict:
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed"
    assert summary["failure"]["kind"] == kind
    trace = Trace.load(out)  # written and readable up to the failure
    assert len(trace.time) == summary["steps"] > 0
    assert trace.time[-1] <= summary["failure"]["time"] + 1e-9
    return summary


def test_impossible_torque_limits_end_with_a_solver_failure(write_scenario, tmp_path: Path) -> None:
    legs = ", ".join(
        f"{s}_{j} = {{ torque = 0.01 }}"
        for s in "lr"
        for j in ("hip_pitch", "hip_roll", "knee", "ankle_pitch", "ankle_roll")
    )
    path = write_scenario(stand_text(limits=f"limits = {{ {legs} }}"))
    out = tmp_path / "run"
    assert _run(path, out) == FAILURE_EXIT_CODES["solver"] == 4
    summary = _failed(out, "solver")
    assert "not solved" in summary["failure"]["message"]


def test_a_robot_that_topples_ends_with_a_fall(write_scenario, tmp_path: Path) -> None:
    # tilted 35° forwards, feet just above the ground, no contacts to balance on; joint
    # limits off so that the impacts' velocities leave the QP feasible until the fall
    base = "{ position = [0.0, 0.0, 0.62], rpy = [0.0, 0.6, 3.14159265], on_ground = false }"
    ctrl = "joint_limits = { enabled = false }\nvelocity_limits = { enabled = false }"
    path = write_scenario(stand_text(duration=3.0, base=base, contacts="", controller=ctrl))
    out = tmp_path / "run"
    assert _run(path, out) == FAILURE_EXIT_CODES["fall"] == 3
    summary = _failed(out, "fall")
    assert "fell" in summary["failure"]["message"]


def test_a_kept_contact_that_carries_nothing_is_lost(write_scenario, tmp_path: Path) -> None:
    base = "{ position = [0.0, 0.0, 1.2], rpy = [0.0, 0.0, 3.14159265], on_ground = false }"
    path = write_scenario(stand_text(duration=1.0, base=base))
    out = tmp_path / "run"
    assert _run(path, out) == 3
    summary = _failed(out, "contact_lost")
    assert (
        "left_foot" in summary["failure"]["message"]
        or "right_foot" in summary["failure"]["message"]
    )
    from lqpscen.control.result import RunOptions

    lost_after = RunOptions().contact_lost_time
    assert summary["failure"]["time"] == pytest.approx(lost_after, abs=0.005)


def test_progress_off_a_terminal_says_once_that_the_simulation_started(
    write_scenario, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    """The readiness line of ``lqpscen run`` (README, "run"): once, when stderr is not
    a terminal; never with a live bar (a terminal) or with ``--quiet``."""
    path = write_scenario(stand_text(name="ready", duration=0.2))
    line = STARTED.format(name="ready")
    cmd = ["run", str(path), "--no-recording", "--no-plots"]
    monkeypatch.setenv("TTY_COMPATIBLE", "0")  # rich's switch: not a terminal
    assert main([*cmd, "--out", str(tmp_path / "a")]) == 0
    assert capsys.readouterr().err.splitlines().count(line) == 1
    assert main([*cmd, "--out", str(tmp_path / "b"), "--quiet"]) == 0
    assert line not in capsys.readouterr().err
    monkeypatch.setenv("TTY_COMPATIBLE", "1")  # a terminal: the live bar says it
    assert main([*cmd, "--out", str(tmp_path / "c")]) == 0
    assert line not in capsys.readouterr().err


#: Upper bounds that only stop a hung child; a slow host stays far inside them.
STARTUP_BOUND = 600.0  # s, until the loop runs (compile, DART, first step)
SHUTDOWN_BOUND = 300.0  # s, from SIGINT to exit (trace and summary written)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_ends_the_run_interrupted_with_its_trace(
    write_scenario, tmp_path: Path, sig: signal.Signals
) -> None:
    """Ctrl-C or SIGTERM: exit 130 (not SIGTERM's default 143), the trace and summary."""
    path = write_scenario(stand_text(name="ctrl_c", duration=120.0))  # never reached
    out = tmp_path / "run"
    # stderr is a pipe: the readiness line is written whatever the environment forces
    env = {**os.environ, "TTY_COMPATIBLE": "0"}
    cmd = ["run", str(path), "--out", str(out), "--no-recording", "--no-plots"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "lqpscen", *cmd],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stderr is not None and proc.stdout is not None
    ready_line = STARTED.format(name="ctrl_c")
    err: list[str] = []
    seen = threading.Event()  # the readiness line, or the end of stderr

    def read_stderr() -> None:
        assert proc.stderr is not None
        for line in proc.stderr:
            err.append(line)
            if line.rstrip("\n") == ready_line:
                seen.set()
        seen.set()

    reader = threading.Thread(target=read_stderr, daemon=True)
    reader.start()
    try:
        seen.wait(timeout=STARTUP_BOUND)
        ready = f"{ready_line}\n" in err
        assert ready and proc.poll() is None, f"no '{ready_line}' from a running child: {err}"
        proc.send_signal(sig)
        proc.wait(timeout=SHUTDOWN_BOUND)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    reader.join()
    stdout = proc.stdout.read()
    assert proc.returncode == 130, "".join(err)
    assert "ctrl_c: interrupted" in stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    assert summary["failure"]["kind"] == "interrupted"
    assert f"interrupted by {sig.name}" in summary["failure"]["message"]
    trace = Trace.load(out)
    assert len(trace.time) == summary["steps"] > 0


def test_a_non_finite_state_ends_the_run_with_its_trace(tmp_path: Path) -> None:
    """A simulator that blows up (NaN state) is caught before it reaches the QP."""
    from lqpscen.control.loop import ControlLoop
    from lqpscen.control.run import compile_scenario, write_run_directory
    from lqpscen.model import State
    from lqpscen.sim.dartsim import DartSimulator
    from lqpscen.trace.writer import TraceWriter

    class BlowsUp(DartSimulator):
        steps = 0

        def step(self, n: int = 1) -> None:
            super().step(n)
            self.steps += 1

        def state(self) -> State:
            s = super().state()
            if self.steps >= 20:
                s.v[7] = np.nan
            return s

    sc = spec.load(SCENARIOS / "stand.toml")
    program = compile_scenario(sc)
    sim = BlowsUp(
        program.robot.urdf_path, floating_base=True, joint_names=program.robot.joint_names
    )
    loop = ControlLoop(program, sim, lambda cols: TraceWriter(cols, {}))
    result = loop.run()
    sim.close()
    assert result.failure is not None and result.failure.kind == "non_finite"
    assert result.exit_code == 5 and result.steps == 20
    out = write_run_directory(loop, result, tmp_path / "run", recording=False, plots=False)
    assert len(Trace.load(out.trace).time) == 20
    assert np.all(np.isfinite(Trace.load(out.trace).array("tau/l_knee")))


def test_an_exception_inside_a_run_keeps_its_trace_summary_and_traceback(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A defect mid-run (here the program raising at its 30th step) ends the run as
    'internal': the trace holds every completed step, summary.json says why, the
    traceback is in the run directory and the command exits with its own code."""
    from lqpscen.compile.program import Program

    real = Program.step
    calls = {"n": 0}

    def failing(self: Program, *args: object, **kwargs: object):  # type: ignore[no-untyped-def]
        calls["n"] += 1
        if calls["n"] == 30:
            raise ZeroDivisionError("injected at the 30th step")
        return real(self, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(Program, "step", failing)
    out = tmp_path / "run"
    code = _run(SCENARIOS / "stand.toml", out, "--duration", "0.2", "--no-plots")
    assert code == FAILURE_EXIT_CODES["internal"] == 6
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["steps"] == 29
    failure = summary["failure"]
    assert failure["kind"] == "internal"
    assert "ZeroDivisionError: injected at the 30th step" in failure["message"]
    trace = Trace.load(out)
    assert len(trace.time) == 29 and trace.time[-1] == pytest.approx(28 * 0.002)
    tb = (out / "traceback.txt").read_text()
    assert "ZeroDivisionError" in tb and "failing" in tb


def test_an_out_directory_that_cannot_be_used_is_refused_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    out.mkdir()
    (out / "trace.parquet").write_bytes(b"an earlier run")
    assert _run(SCENARIOS / "stand.toml", out) == 2
    err = capsys.readouterr().err
    assert f"--out {out}: the directory is not empty (trace.parquet)" in err
    assert "--overwrite" in err
    assert (out / "trace.parquet").read_bytes() == b"an earlier run"  # nothing lost
    assert sorted(p.name for p in out.iterdir()) == ["trace.parquet"]
    f = tmp_path / "file"
    f.write_text("x")
    assert _run(SCENARIOS / "stand.toml", f) == 2
    assert "exists and is not a directory" in capsys.readouterr().err


def test_overwrite_replaces_an_earlier_run_entirely(write_scenario, tmp_path: Path) -> None:
    path = write_scenario(stand_text(name="again", duration=0.1))
    out = tmp_path / "run"
    assert _run(path, out, "--no-plots") == 0
    (out / "plots").mkdir()
    (out / "plots" / "stale.png").write_bytes(b"stale")
    assert _run(path, out, "--no-plots", "--overwrite") == 0
    assert not (out / "plots").exists()  # nothing of the earlier run is left behind
    assert json.loads((out / "summary.json").read_text())["status"] == "ok"


def test_a_recording_that_cannot_be_written_ends_cleanly_keeping_trace_and_summary(
    write_scenario, tmp_path: Path
) -> None:
    """A file-size limit stands in for a full disk: the recording stream cannot write,
    the recording's process gives up after its flush timeout, the run exits 7."""
    import resource

    path = write_scenario(stand_text(name="full", duration=0.1))
    out = tmp_path / "run"
    limit = 2 * 1024 * 1024  # above the trace (~50 kB), below the recording (meshes)

    def small_files() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    env = {**os.environ, "LQPSCEN_RECORDING_FLUSH_TIMEOUT": "1"}
    proc = subprocess.run(
        [sys.executable, "-m", "lqpscen", "run", str(path), "--out", str(out), "-q", "--no-plots"],
        env=env,
        preexec_fn=small_files,
        capture_output=True,
        text=True,
        timeout=SHUTDOWN_BOUND,
    )
    assert proc.returncode == 7, proc.stderr
    assert "recording failed" in proc.stderr and "trace and summary.json are kept" in proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["outputs"]["recording"].startswith("failed")
    assert sorted(p.name for p in out.iterdir()) == ["inputs.npz", "summary.json", "trace.parquet"]
    assert len(Trace.load(out).time) == summary["steps"] == 50


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # the divergence
def test_a_diverging_simulation_ends_non_finite_with_its_trace(tmp_path: Path) -> None:
    """Gravity of 1e300 m/s² makes DART's state overflow within a few steps: the
    simulator's own check reports it and the run ends as non_finite (exit 5)."""
    from lqpscen.control.loop import ControlLoop
    from lqpscen.control.run import compile_scenario, write_run_directory
    from lqpscen.sim.dartsim import DartSimulator
    from lqpscen.sim.world import SimSettings
    from lqpscen.trace.writer import TraceWriter

    sc = spec.load(SCENARIOS / "stand.toml")
    program = compile_scenario(sc)
    sim = DartSimulator(
        program.robot.urdf_path,
        floating_base=True,
        joint_names=program.robot.joint_names,
        settings=SimSettings(gravity=(0.0, 0.0, -1e300)),
    )
    loop = ControlLoop(program, sim, lambda cols: TraceWriter(cols, {}))
    result = loop.run()
    sim.close()
    assert result.failure is not None and result.failure.kind == "non_finite", result.failure
    assert result.exit_code == 5 and "diverged" in result.failure.message
    out = write_run_directory(loop, result, tmp_path / "run", recording=False, plots=False)
    assert len(Trace.load(out.trace).time) == result.steps


def test_slipping_feet_are_named_when_the_qp_then_fails(tmp_path: Path) -> None:
    """walk_flat on a ground of friction 0.05 while the controller assumes 0.8: a foot
    slides and the QP becomes infeasible; the failure says which foot slid, how far,
    and both frictions."""
    text = (SCENARIOS / "walk_flat.toml").read_text()
    assert "[simulation]\n" in text
    text = text.replace("[simulation]\n", "[simulation]\nground = { friction = 0.05 }\n", 1)
    path = tmp_path / "slippery.toml"
    path.write_text(text)
    out = tmp_path / "run"
    assert _run(path, out, "--no-plots") == FAILURE_EXIT_CODES["solver"]
    failure = json.loads((out / "summary.json").read_text())["failure"]
    assert failure["kind"] == "solver"
    assert re.search(r"contact '(left|right)_foot' slid \d+\.\d mm", failure["message"])
    assert "the controller assumes μ = 0.8, the ground's is 0.05" in failure["message"]


def test_signals_while_the_outputs_are_written_finish_trace_and_summary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Ctrl-C and SIGTERM arriving while the plots are drawn (the first after the run
    ended, a second on top) skip the recording, cut nothing short, and the run says so."""
    import lqpscen.viz.plots as plots

    real = plots.write_plots

    def interrupted_plots(*args: object, **kwargs: object) -> list[Path]:
        os.kill(os.getpid(), signal.SIGINT)
        os.kill(os.getpid(), signal.SIGTERM)
        return real(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(plots, "write_plots", interrupted_plots)
    sc = spec.load(SCENARIOS / "stand.toml")
    out = run_scenario(sc, tmp_path / "run", options=RunOptions(duration=0.1))
    summary = json.loads(out.summary.read_text())
    assert summary["status"] == "interrupted" and summary["steps"] == 50
    assert "interrupted by SIGINT while the outputs were written" in summary["failure"]["message"]
    assert summary["outputs"] == {
        "plots": "written",
        "recording": "skipped: SIGINT before the outputs were written",
    }
    assert len(Trace.load(out.trace).time) == 50
    assert not (out.directory / "recording.rrd").exists()


def test_a_trace_that_cannot_be_written_keeps_its_journal_and_a_summary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import errno

    from lqpscen.trace.journal import JOURNAL_FILE
    from lqpscen.trace.writer import TraceWriter

    def full(self: TraceWriter, path: object) -> Path:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(TraceWriter, "write", full)
    out = tmp_path / "run"
    assert _run(SCENARIOS / "stand.toml", out, "--duration", "0.1") == 7
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["failure"]["kind"] == "output"
    assert "No space left on device" in summary["failure"]["message"]
    assert f"lqpscen recover {out}" in summary["failure"]["message"]
    assert (out / JOURNAL_FILE).exists() and not (out / "trace.parquet").exists()
    assert "output at t=0.100 s" in capsys.readouterr().err


def test_plots_that_cannot_be_written_end_with_exit_7_keeping_trace_and_summary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import errno

    import lqpscen.viz.plots as plots

    def full(*args: object, **kwargs: object) -> list[Path]:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(plots, "write_plots", full)
    out = tmp_path / "run"
    assert _run(SCENARIOS / "stand.toml", out, "--duration", "0.1") == 7
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok"
    assert summary["outputs"]["plots"] == "failed: [Errno 28] No space left on device"
    assert len(Trace.load(out).time) == summary["steps"]
    # the public API reports the command line's code, from the run directory alone
    from lqpscen import api

    reopened = api.open_run(out)
    assert reopened.failed_outputs == {"plots": summary["outputs"]["plots"]}
    assert reopened.exit_code == 7
