"""Replay of a run's steps (lqpscen.control.replay): the program and the controller,
rebuilt from the run's kept inputs, give the recorded torques at every step."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lqpscen import api
from lqpscen.control.keep import INPUTS_FILE, RecordedInputs
from lqpscen.control.replay import replay_run
from lqpscen.control.result import RunOptions
from lqpscen.control.run import run_scenario
from lqpscen.trace.reader import Trace

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize(
    ("name", "duration"),
    [("stand", 0.04), ("box", 0.06), ("walk_flat", 0.06)],
)
def test_replayed_torques_match_the_recorded_ones(
    tmp_path: Path, name: str, duration: float
) -> None:
    scenario = api.validate(ROOT / "scenarios" / f"{name}.toml")
    out = run_scenario(
        scenario,
        tmp_path / "run",
        options=RunOptions(duration=duration),
        recording=False,
        plots=False,
    )
    trace = Trace.load(out.trace)
    joints = trace.joints
    recorded = np.stack([trace.array(f"tau/{j}") for j in joints], axis=1)
    inputs = RecordedInputs.load(out.directory / INPUTS_FILE)
    assert len(inputs) == len(trace)
    # the inputs are the loop's state exactly: the trace's joint positions are in them
    assert np.array_equal(
        inputs.q[:, -len(joints) :], np.stack([trace.array(f"q/{j}") for j in joints], 1)
    )
    replayed: dict[int, np.ndarray] = {}

    def keep(i: int, solution: object) -> None:
        assert solution is not None
        replayed[i] = solution.tau  # type: ignore[attr-defined]

    last = float(trace.time[-1])
    rp = replay_run(scenario, out.directory, last, on_step=keep)
    assert rp.step == len(trace) - 1
    assert len(replayed) == len(trace)
    got = np.stack([replayed[i] for i in range(len(trace))])
    assert np.max(np.abs(got - recorded)) <= 1e-9
    assert rp.recorded_tau is not None
    assert np.max(np.abs(rp.solution.tau - rp.recorded_tau)) <= 1e-9  # type: ignore[union-attr]
    # a step in the middle, replayed on its own through the public API (scenario from the trace)
    mid = float(trace.time[len(trace) // 2])
    rp_mid = api.replay(out.directory, mid)
    assert rp_mid.step == len(trace) // 2
    assert np.max(np.abs(rp_mid.solution.tau - recorded[len(trace) // 2])) <= 1e-9


def test_a_time_outside_the_run_is_refused(tmp_path: Path) -> None:
    from lqpscen.errors import TraceError

    scenario = api.validate(ROOT / "scenarios" / "stand.toml")
    out = run_scenario(
        scenario, tmp_path / "run", options=RunOptions(duration=0.01), recording=False, plots=False
    )
    with pytest.raises(TraceError, match="no step of the run at t = 3"):
        replay_run(scenario, out.directory, 3.0)
