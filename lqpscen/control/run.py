"""Run a scenario end to end: validate, compile, simulate, write the run directory.

A run directory holds ``trace.parquet`` (everything else derives from it),
``summary.json``, ``recording.rrd`` and ``plots/*.png``. Each file is written
under a temporary name and renamed, so a reader never sees half a file; a run
that stops early (failure, Ctrl-C) still writes all of them, up to that time.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

from lqpscen.compile.program import Program
from lqpscen.compile.setup import load_robot, object_shape, quat_xyzw
from lqpscen.control.loop import ControlLoop
from lqpscen.control.result import RunOptions, RunResult, write_summary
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


def compile_scenario(scenario: sm.Scenario) -> Program:
    """The program of a validated scenario (its robot loaded in Pinocchio)."""
    base_dir = Path(scenario.source.path).parent if scenario.source else None
    robot = load_robot(scenario, base_dir)
    return Program(scenario, robot, base_dir)


def sim_objects(scenario: sm.Scenario) -> list[object]:
    """The scenario's world objects as the simulator's dataclasses."""
    from lqpscen.sim.world import WorldObject

    out: list[object] = []
    for o in scenario.world.objects:
        out.append(
            WorldObject(
                name=o.name,
                shape=object_shape(o),
                mass=None if o.fixed else o.mass,
                position=o.pose.position,  # type: ignore[arg-type]
                quaternion=quat_xyzw(rpy_to_matrix(*o.pose.rpy)),
                friction=o.friction,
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


def default_run_dir(scenario: sm.Scenario, root: Path = Path("runs")) -> Path:
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    return root / f"{scenario.scenario.name}-{stamp}"


def run_scenario(
    scenario: sm.Scenario,
    out_dir: Path,
    *,
    options: RunOptions | None = None,
    recording: bool = True,
    plots: bool = True,
    progress: Callable[[float, float], None] | None = None,
) -> RunOutput:
    """Compile and simulate ``scenario``; write its run directory ``out_dir``."""
    from lqpscen.sim.dartsim import DartSimulator
    from lqpscen.sim.world import SimSettings
    from lqpscen.trace.provenance import collect_provenance
    from lqpscen.trace.writer import TraceWriter

    program = compile_scenario(scenario)
    robot = program.robot
    sim_spec = scenario.simulation
    simulator = DartSimulator(
        robot.urdf_path,
        floating_base=robot.floating_base,
        objects=sim_objects(scenario),  # type: ignore[arg-type]
        settings=SimSettings(
            time_step=sim_spec.dt,
            gravity=sim_spec.gravity,  # type: ignore[arg-type]
            ground_height=sim_spec.ground.height,
            ground_friction=sim_spec.ground.friction,
            ground=sim_spec.ground.enabled,
            collision_detector=sim_spec.collision_detector,
        ),
        joint_names=robot.joint_names,
    )
    source = scenario.source
    provenance = collect_provenance(
        source.text if source else "",
        source.path if source else "<memory>",
        {
            "scenario": scenario.scenario.name,
            "robot": scenario.robot.builtin or str(scenario.robot.urdf),
            "urdf": str(robot.urdf_path),
            "joints": json.dumps(list(robot.joint_names)),
            "dt": repr(program.settings.dt),
            "mode": program.mode,
            "objects": json.dumps(object_shapes(scenario)),
            # where the recording draws each closure's force: at its hand
            "closures": json.dumps({n: c.hand for n, c in program.closures.items()}),
        },
    )
    loop = ControlLoop(program, simulator, lambda cols: TraceWriter(cols, provenance), options)
    try:
        result = loop.run(progress)
    finally:
        simulator.close()
    return write_run_directory(loop, result, out_dir, recording=recording, plots=plots)


def write_run_directory(
    loop: ControlLoop, result: RunResult, out_dir: Path, *, recording: bool, plots: bool
) -> RunOutput:
    """Write trace, summary, plots and recording; each file atomically."""
    from lqpscen.trace.reader import Trace

    out_dir.mkdir(parents=True, exist_ok=True)
    trace_path = loop.writer.write(out_dir / "trace.parquet")
    summary_path = out_dir / "summary.json"
    trace = Trace.load(trace_path)
    plot_files: list[Path] = []
    if plots and len(trace.time) > 0:
        from lqpscen.viz.plots import write_plots

        involved = task_joints(loop.program)
        plot_files = write_plots(trace, out_dir / "plots", joints=involved or None)
    rec_path: Path | None = None
    if recording and len(trace.time) > 0:
        from lqpscen.sim.dartsim import default_package_dirs
        from lqpscen.viz.recording import write_recording

        rec_path = write_recording(
            trace,
            out_dir / "recording.rrd",
            loop.program.robot.urdf_path,
            list(default_package_dirs().values()),
        )
    if result.traceback is not None:
        _write_atomic(out_dir / "traceback.txt", result.traceback)
    write_summary(result, summary_path)
    return RunOutput(result, out_dir, trace_path, summary_path, rec_path, plot_files)


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)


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
