"""Run a scenario end to end: compile, simulate, write the run directory.

A run directory holds ``trace.parquet`` (everything else derives from it),
``summary.json``, ``recording.rrd`` and ``plots/*.png`` (:mod:`lqpscen.control.rundir`
creates, locks and probes it before any work). Each file is written under a
temporary name, fsync'd and renamed, so a reader never sees half a file; a run that
stops early (failure, Ctrl-C, SIGTERM) still writes all of them, up to that time.

Order of the outputs: the trace, then ``summary.json``, then the plots and the
recording, then ``summary.json`` again with what became of those. Ctrl-C and SIGTERM
never cut a step or a file short (:mod:`lqpscen.control.signals`): during the loop the
run ends as ``interrupted`` after the step in progress; while the outputs are written
the trace and the summary are finished, the plots and the recording skipped. The
recording is written by a process of its own, stopped if it takes longer than
:data:`RECORDING_TIMEOUT` (a full disk makes the recording stream wait forever); its
failure is reported in the summary's ``outputs`` and leaves the trace untouched.
"""

from __future__ import annotations

import contextlib
import json
import subprocess
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from lqpscen.compile.program import Program
from lqpscen.compile.setup import load_robot, object_shape, quat_xyzw
from lqpscen.control.loop import ControlLoop
from lqpscen.control.result import Failure, RunOptions, RunResult, write_summary
from lqpscen.control.rundir import RunDirectory, write_text_atomically
from lqpscen.control.signals import StopRequest, stop_on_signals
from lqpscen.errors import LqpscenError
from lqpscen.maths.rotations import rpy_to_matrix
from lqpscen.spec import models as sm


@dataclass(frozen=True)
class RunOutput:
    """Where a run's files are, and its result."""

    result: RunResult
    directory: Path
    trace: Path
    summary: Path
    recording: Path | None
    plots: list[Path]
    #: what became of each optional output: "written", "skipped: …" or "failed: …"
    outputs: dict[str, str] = field(default_factory=dict)


def compile_scenario(scenario: sm.Scenario) -> Program:
    """The program of a validated scenario (its robot loaded in Pinocchio)."""
    base_dir = Path(scenario.source.path).parent if scenario.source else None
    robot = load_robot(scenario, base_dir)
    return Program(scenario, robot, base_dir)


def sim_objects(scenario: sm.Scenario) -> list[object]:
    """The scenario's world objects as the simulator's dataclasses."""
    from lqpscen.control.realism import true_object
    from lqpscen.sim.world import WorldObject

    out: list[object] = []
    for o in scenario.world.objects:
        mass, friction = true_object(scenario, o)  # the simulated truth (model error)
        out.append(
            WorldObject(
                name=o.name,
                shape=object_shape(o),
                mass=mass,
                position=o.pose.position,  # type: ignore[arg-type]
                quaternion=quat_xyzw(rpy_to_matrix(*o.pose.rpy)),
                friction=friction,
            )
        )
    return out


def object_shapes(scenario: sm.Scenario) -> dict[str, dict[str, object]]:
    """Shapes of the world objects, for the recording (trace metadata ``objects``)."""
    out: dict[str, dict[str, object]] = {}
    for o in scenario.world.objects:
        s = o.shape
        if s.box is not None:
            out[o.name] = {"shape": "box", "size": list(s.box)}
        elif s.sphere is not None:
            out[o.name] = {"shape": "sphere", "radius": s.sphere}
        elif s.cylinder is not None:
            out[o.name] = {
                "shape": "cylinder",
                "radius": s.cylinder.radius,
                "length": s.cylinder.length,
            }
    return out


#: Longest time (s) the recording's own process may take before it is stopped.
RECORDING_TIMEOUT = 120.0


def estimate_output_bytes(n_steps: int, n_columns: int) -> int:
    """The room a run's trace needs while it is written (journal and Parquet, 8 bytes a
    value) plus its recording (about as large again)."""
    return 3 * 8 * n_steps * n_columns


def run_scenario(
    scenario: sm.Scenario,
    out_dir: Path | None,
    *,
    options: RunOptions | None = None,
    recording: bool = True,
    plots: bool = True,
    overwrite: bool = False,
    progress: Callable[[float, float], None] | None = None,
) -> RunOutput:
    """Compile and simulate ``scenario``; write its run directory ``out_dir`` (``None``: a
    fresh ``runs/<name>-<time>-<random>``). The directory is created, locked and probed
    first (:class:`~lqpscen.errors.OutputError` if it cannot be used: nothing is
    simulated then); ``overwrite`` lets a non-empty ``out_dir`` be cleared and reused."""
    # Ctrl-C / SIGTERM from here on: noted, acted on between two steps (module docstring);
    # also during the imports below, which a KeyboardInterrupt would break (dartpy's)
    with (
        stop_on_signals() as stop,
        RunDirectory.create(out_dir, scenario.scenario.name, overwrite=overwrite) as rundir,
    ):
        from lqpscen.control.realism import sim_model_error, true_ground_friction
        from lqpscen.sim.dartsim import DartSimulator
        from lqpscen.sim.model_error import apply_model_error
        from lqpscen.sim.world import SimSettings
        from lqpscen.trace.journal import JOURNAL_FILE
        from lqpscen.trace.provenance import collect_provenance
        from lqpscen.trace.writer import TraceWriter

        program = compile_scenario(scenario)
        robot = program.robot
        opts = options if options is not None else RunOptions()
        duration = (
            program.duration if opts.duration is None else min(opts.duration, program.duration)
        )
        n_steps = int(round(duration / program.settings.dt))
        sim_spec = scenario.simulation
        simulator = DartSimulator(
            robot.urdf_path,
            floating_base=robot.floating_base,
            objects=sim_objects(scenario),  # type: ignore[arg-type]
            settings=SimSettings(
                time_step=sim_spec.dt,
                gravity=sim_spec.gravity,  # type: ignore[arg-type]
                ground_height=sim_spec.ground.height,
                ground_friction=true_ground_friction(scenario),
                ground=sim_spec.ground.enabled,
                collision_detector=sim_spec.collision_detector,
                contact_error_allowance=sim_spec.contact_error_allowance,
                contact_force_mixing=sim_spec.contact_force_mixing,
            ),
            joint_names=robot.joint_names,
            package_dirs=robot.package_dirs,
            base_pose=None
            if robot.fixed_base_placement is None
            else robot.fixed_base_placement.homogeneous,
        )
        try:
            # the simulated robot differs from the controller's model (never the reverse)
            apply_model_error(
                simulator.robot_skeleton, sim_model_error(scenario, robot.joint_names)
            )
            source = scenario.source
            provenance = collect_provenance(
                source.text if source else "",
                source.path if source else "<memory>",
                {
                    "scenario": scenario.scenario.name,
                    "robot": scenario.robot.builtin or str(scenario.robot.urdf),
                    "urdf": str(robot.urdf_path),
                    # the recording scales its force arrows by the robot's weight
                    "robot_mass": repr(robot.total_mass),
                    "joints": json.dumps(list(robot.joint_names)),
                    "dt": repr(program.settings.dt),
                    "mode": program.mode,
                    "objects": json.dumps(object_shapes(scenario)),
                    # where the recording draws each closure's force: at its hand
                    "closures": json.dumps({n: c.hand for n, c in program.closures.items()}),
                    # every random draw of the run (sensing, actuation) derives from it
                    "seed": str(scenario.seed),
                },
            )
            journal = rundir.path / JOURNAL_FILE  # the trace streams into it while the run goes
            loop = ControlLoop(
                program,
                simulator,
                lambda cols: TraceWriter(cols, provenance, journal=journal),
                opts,
            )
            rundir.check_space(estimate_output_bytes(n_steps, len(loop.writer.columns)))
            result = loop.run(progress, stop)
        finally:
            simulator.close()
        return write_run_directory(
            loop, result, rundir.path, recording=recording, plots=plots, stop=stop
        )


def write_run_directory(
    loop: ControlLoop,
    result: RunResult,
    out_dir: Path,
    *,
    recording: bool,
    plots: bool,
    stop: StopRequest | None = None,
) -> RunOutput:
    """Write trace, summary, plots and recording (see the module docstring for the order
    and what a signal or a failing recording does); ``stop`` the run's stop request."""
    from lqpscen.trace.continuity import continuity_of
    from lqpscen.trace.disturbances import disturbances_of
    from lqpscen.trace.reader import Trace

    out_dir.mkdir(parents=True, exist_ok=True)
    outputs: dict[str, str] = {}
    summary_path = out_dir / "summary.json"
    plot_files: list[Path] = []
    rec_path: Path | None = None
    with stop_on_signals(stop) as deferred:
        trace_path = out_dir / "trace.parquet"
        try:
            loop.writer.write(trace_path)
        except (OSError, LqpscenError) as exc:  # a full disk: say so, keep the journal
            result.failure = Failure(
                "output",
                result.sim_time,
                f"the trace could not be written ({exc}); its journal is kept: "
                f"lqpscen recover {out_dir}",
            )
            result.status = "failed"
            result.outputs = {"trace": f"failed: {exc}"}
            with contextlib.suppress(OSError):  # the disk may refuse the summary too
                write_summary(result, summary_path)
            return RunOutput(result, out_dir, trace_path, summary_path, None, [], result.outputs)
        if result.traceback is not None:
            write_text_atomically(out_dir / "traceback.txt", result.traceback)
        write_replay_files(loop, result, out_dir)
        trace = Trace.load(trace_path)
        result.continuity = continuity_of(trace).to_dict()
        failed_at = result.failure.time if result.failure is not None else None
        result.disturbances = [
            d.to_dict()
            for d in disturbances_of(trace, failed_at=failed_at, com_task=com_task(loop.program))
        ]
        write_summary(result, summary_path)
        empty = len(trace.time) == 0
        for name, wanted in (("plots", plots), ("recording", recording)):
            if not wanted:
                outputs[name] = "skipped: not asked for"
            elif empty:
                outputs[name] = "skipped: the trace is empty"
            elif deferred.reason is not None:
                outputs[name] = f"skipped: {deferred.reason} before the outputs were written"
            elif name == "plots":
                from lqpscen.viz.plots import write_plots

                involved = task_joints(loop.program)
                try:
                    plot_files = write_plots(trace, out_dir / "plots", joints=involved or None)
                except OSError as exc:  # a full disk: the trace and the summary stand
                    outputs[name] = f"failed: {exc}"
                else:
                    outputs[name] = "written"
            else:
                robot = loop.program.robot
                rec_path, outputs[name] = write_recording_bounded(
                    trace_path, out_dir / "recording.rrd", robot.urdf_path, robot.package_dirs
                )
        if deferred.reason is not None and result.failure is None:
            result.failure = Failure(
                "interrupted",
                result.sim_time,
                f"interrupted by {deferred.reason} while the outputs were written "
                f"(the trace is complete, t={result.sim_time:.3f} s)",
            )
            result.status = "interrupted"
        result.outputs = outputs
        write_summary(result, summary_path)
    return RunOutput(result, out_dir, trace_path, summary_path, rec_path, plot_files, outputs)


def write_replay_files(loop: ControlLoop, result: RunResult, out_dir: Path) -> None:
    """``inputs.npz`` (replay of any step) and ``failures/<time>/`` (the failing steps,
    each diagnosed: :mod:`lqpscen.control.keep`, :mod:`lqpscen.solve.diagnose`)."""
    from lqpscen.control.keep import INPUTS_FILE, write_failures
    from lqpscen.solve.diagnose import diagnose

    loop.inputs.write(out_dir / INPUTS_FILE)
    dt = loop.program.settings.dt
    streak = loop.kept[-1:]  # the unsolved steps the run stopped on: diagnose the first
    while streak and len(streak) < len(loop.kept):
        before = loop.kept[-len(streak) - 1]
        if abs(streak[0].time - before.time - dt) > 0.5 * dt:
            break
        streak.insert(0, before)
    for kept in streak[:1]:
        if kept.qps and "rows" in kept.qps[-1].meta:
            try:
                kept.culprits = [c.as_dict() for c in diagnose(kept.qps[-1]).culprits[:3]]
            except LqpscenError as exc:  # the diagnosis is a help; the run's files stand
                kept.culprits = [{"message": f"no diagnosis: {exc}"}]
    result.failures = write_failures(loop.kept, out_dir, dt)


def write_recording_bounded(
    trace_path: Path,
    out: Path,
    urdf: Path,
    package_dirs: Mapping[str, Path] | None = None,
    timeout: float = RECORDING_TIMEOUT,
) -> tuple[Path | None, str]:
    """Write the recording in a process of its own; stop it after ``timeout`` seconds.
    ``package_dirs``: the directory of each package the URDF's meshes use (the robot's
    :attr:`~lqpscen.model.Robot.package_dirs`). Returns the file (or None) and what
    became of it."""
    cmd = [sys.executable, "-m", "lqpscen.viz.recording", str(trace_path), str(out)]
    cmd += ["--urdf", str(urdf)]
    for name, d in (package_dirs or {}).items():
        cmd += ["--package", f"{name}={d}"]
    try:
        proc = subprocess.run(
            cmd, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL
        )
    except subprocess.TimeoutExpired:
        _remove_temporaries(out)
        return None, f"failed: not written within {timeout:g} s (stopped; is the disk full?)"
    if proc.returncode != 0:
        _remove_temporaries(out)
        from lqpscen.viz.recording.__main__ import ERROR_PREFIX

        ours = [ln for ln in proc.stderr.splitlines() if ln.startswith(ERROR_PREFIX)]
        why = ours[-1][len(ERROR_PREFIX) :] if ours else f"exit status {proc.returncode}"
        return None, f"failed: {why}"
    return out, "written"


def _remove_temporaries(out: Path) -> None:
    """The recording's temporary files, and a partial file under its final name (the
    run directory was empty when the run started, so no earlier recording is lost)."""
    for tmp in out.parent.glob(f".{out.name}.*"):
        tmp.unlink(missing_ok=True)
    out.unlink(missing_ok=True)


def com_task(program: Program) -> str | None:
    """The first task that tracks the CoM (a com task, or a walk's CoM): the reference a
    push's effect is measured against (:mod:`lqpscen.trace.disturbances`)."""
    from lqpscen.tasks.com import ComTask

    return next((n for n, s in program.tasks.items() if isinstance(s.task, ComTask)), None)


def task_joints(program: Program) -> list[str]:
    """Joints whose torques the plots show: those the tasks move.

    A joint task names its joint; a frame task involves the joints on the chain
    from the root to its frame; the CoM involves every joint (then the legs and
    torso are shown, not all 32); a whole-body posture task is left out (it
    involves everything, which says nothing)."""
    robot = program.robot
    model = robot.model
    names: list[str] = []
    for slot in program.tasks.values():
        task = slot.task
        joints = getattr(task, "joints", None)
        if slot.kind in ("posture",):
            continue  # a whole-body posture involves everything: not informative
        if joints is not None:
            names += list(joints)
        for frame in slot.frames:
            jid = model.frames[robot.frame_id(frame)].parentJoint
            chain = []
            while jid > 0:
                chain.append(model.names[jid])
                jid = model.parents[jid]
            names += [j for j in reversed(chain) if j in robot.joint_names]
        if slot.kind == "com":
            names += [
                j
                for j in robot.joint_names
                if any(k in j for k in ("torso", "hip", "knee", "ankle"))
            ]
    return list(dict.fromkeys(names))
