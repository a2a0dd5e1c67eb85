"""Cost per control step of model error, sensing and actuation, unused and used.

    uv run python tools/bench_realism.py [--steps N]

Part 1 (micro): the work each feature adds to one control step of the iCub standing
(median of repeated timings, µs): the ideal actuation's saturation and call
(``IdealTorque.command``) against the bare ``set_torques`` it wraps; the sensor's
``sense``; the model update at the true state for the trace when the controller reads
another; a position-mode period (2 substeps: state read, PD, 2 single steps) against
the ideal period (one 2-step call).

Part 2 (whole runs, N control steps each): the median and mean of the trace's
``step_ms`` for stand.toml (ideal), stand_noisy.toml (sensing), stand_position.toml
(position servos) and stand.toml with a delayed, filtered, noisy torque actuation.
Timings depend on the machine and its load: compare within one invocation.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from lqpscen import spec
from lqpscen.control.realism import make_actuation
from lqpscen.control.result import RunOptions
from lqpscen.control.run import compile_scenario, run_scenario
from lqpscen.control.sensing import Sensor
from lqpscen.sim.dartsim import DartSimulator
from lqpscen.sim.world import SimSettings
from lqpscen.spec.realism import SensingSpec
from lqpscen.trace.reader import Trace

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"


def _median_us(fn, repeat: int = 2000) -> float:  # type: ignore[no-untyped-def]
    times = np.empty(repeat)
    for i in range(repeat):
        t0 = time.perf_counter()
        fn()
        times[i] = time.perf_counter() - t0
    return float(np.median(times) * 1e6)


def micro() -> None:
    program = compile_scenario(spec.load(SCENARIOS / "stand.toml"))
    robot = program.robot
    sim = DartSimulator(
        robot.urdf_path,
        floating_base=True,
        settings=SimSettings(),
        joint_names=robot.joint_names,
        package_dirs=robot.package_dirs,
    )
    state = program.initial_state
    sim.reset(state)
    tau = np.zeros(robot.na)
    ideal = make_actuation(program, sim)
    position = make_actuation(compile_scenario(spec.load(SCENARIOS / "stand_position.toml")), sim)
    position.reset(state)
    sensor = Sensor(
        SensingSpec.model_validate(
            {"delay": 2, "noise": {"joint_position": 1e-3, "base_orientation": 2e-3}}
        ),
        robot.joint_names,
        True,
        0,
    )
    vdot = np.zeros(robot.nv)
    print("micro (median µs per control step):")
    print(
        f"  sim.set_torques(tau)                   {_median_us(lambda: sim.set_torques(tau)):7.2f}"
    )
    print(
        f"  IdealTorque.command(tau) (clip + set)  {_median_us(lambda: ideal.command(tau, None)):7.2f}"
    )
    print(
        f"  Sensor.sense(state)                    {_median_us(lambda: sensor.sense(state)):7.2f}"
    )
    print(
        f"  robot.update(true state)               {_median_us(lambda: robot.update(state)):7.2f}"
    )

    def ideal_period() -> None:
        sim.reset(state)
        ideal.command(tau, None)
        ideal.step(2)

    def position_period() -> None:
        sim.reset(state)
        position.command(tau, vdot)
        position.step(2)

    reset_only = _median_us(lambda: sim.reset(state), 300)
    print(
        f"  ideal period (2 substeps)              {_median_us(ideal_period, 300) - reset_only:7.2f}"
    )
    print(
        f"  position period (2 substeps)           {_median_us(position_period, 300) - reset_only:7.2f}"
    )
    sim.close()


def runs(steps: int) -> None:
    torque_text = (SCENARIOS / "stand.toml").read_text() + (
        '\n[actuation]\nmode = "torque"\ndelay = 1\nbandwidth = 100.0\nnoise = 0.05\n'
    )
    cases = [
        ("stand (ideal)", spec.load(SCENARIOS / "stand.toml")),
        ("stand_noisy (sensing)", spec.load(SCENARIOS / "stand_noisy.toml")),
        ("stand_position (servos)", spec.load(SCENARIOS / "stand_position.toml")),
        ("stand + torque delay/filter/noise", spec.loads(torque_text, str(SCENARIOS / "x.toml"))),
    ]
    print(f"whole runs ({steps} control steps each; step_ms of the trace):")
    with tempfile.TemporaryDirectory() as tmp:
        for i, (label, sc) in enumerate(cases):
            dt = sc.controller.dt
            out = run_scenario(
                sc,
                Path(tmp) / str(i),
                options=RunOptions(duration=steps * dt),
                recording=False,
                plots=False,
            )
            trace = Trace.load(out.trace)
            ms, solve = trace.array("step_ms"), trace.array("solver/solve_ms")
            print(
                f"  {label:36s} step median {np.median(ms):6.3f} ms (mean {ms.mean():6.3f}), "
                f"QP solve median {np.nanmedian(solve):6.3f} ms, status {out.result.status}"
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=500, help="control steps per run")
    args = parser.parse_args()
    micro()
    runs(args.steps)


if __name__ == "__main__":
    main()
