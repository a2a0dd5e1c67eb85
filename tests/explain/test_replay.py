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


DURATION = {"stand": 0.04, "box": 0.06, "walk_flat": 0.06}


class _Runs(dict):  # type: ignore[type-arg]
    """Short runs of the bundled scenarios, each made when first asked for."""

    def __init__(self, factory: pytest.TempPathFactory) -> None:
        super().__init__()
        self.factory = factory

    def __missing__(self, name: str) -> object:
        scenario = api.validate(ROOT / "scenarios" / f"{name}.toml")
        out = run_scenario(
            scenario,
            self.factory.mktemp(name) / "run",
            options=RunOptions(duration=DURATION[name]),
            recording=False,
            plots=False,
        )
        self[name] = (scenario, out)
        return self[name]


@pytest.fixture(scope="module")
def short_runs(tmp_path_factory: pytest.TempPathFactory) -> _Runs:
    return _Runs(tmp_path_factory)


@pytest.mark.parametrize("name", list(DURATION))
def test_replayed_torques_match_the_recorded_ones(short_runs: _Runs, name: str) -> None:
    scenario, out = short_runs[name]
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


def test_a_time_outside_the_run_is_refused(short_runs: _Runs) -> None:
    from lqpscen.errors import TraceError

    scenario, out = short_runs["stand"]
    with pytest.raises(TraceError, match="no step of the run at t = 3"):
        replay_run(scenario, out.directory, 3.0)


def test_compile_from_a_run_shows_the_levels_at_the_recorded_state(
    short_runs: _Runs,
    capsys: pytest.CaptureFixture[str],
) -> None:
    import json

    from lqpscen.cli import main

    path = ROOT / "scenarios" / "stand.toml"
    _, out = short_runs["stand"]
    trace = Trace.load(out.trace)
    k = 10
    t = float(trace.time[k])
    assert (
        main(["compile", str(path), "--at", repr(t), "--from", str(out.directory), "--json"]) == 0
    )
    snap = json.loads(capsys.readouterr().out)
    errors = {line["name"]: line["error"] for level in snap["levels"] for line in level["tasks"]}
    # the task errors the run recorded at that step, not those of the initial state
    for name in ("balance", "chest_upright", "posture"):
        assert errors[name] == pytest.approx(
            trace.array(f"task/{name}/error")[k], rel=1e-12, abs=1e-15
        )
    assert errors["posture"] != pytest.approx(trace.array("task/posture/error")[0], rel=1e-6)


def test_the_named_rows_tile_each_level_and_mean_what_they_say(short_runs: _Runs) -> None:
    from lqpscen.qp.rows import name_rows

    scenario, out = short_runs["stand"]
    trace = Trace.load(out.trace)
    rp = replay_run(scenario, out.directory, float(trace.time[-1]))
    solution = rp.solution
    assert solution is not None
    qps = list(solution.qps)
    name_rows(rp.controller, rp.state, qps, rp.command.level_names)
    joints = list(rp.program.robot.joint_names)
    for k, qp in enumerate(qps):
        groups = qp.meta["rows"]
        for section, size in (("eq", qp.n_eq), ("in", qp.n_in)):
            covered = sorted(
                r for g in groups if g["section"] == section for r in range(*g["rows"])
            )
            assert covered == list(range(size)), (k, section)
        # τ of each bounded joint through its row: the solution's torque
        torque = [g for g in groups if g["kind"] == "torque"]
        assert [g["joint"] for g in torque] == joints
        for g in torque:
            tau = qp.G[g["rows"][0]] @ solution.x + g["offset"]
            assert tau == pytest.approx(solution.tau[joints.index(g["joint"])], abs=1e-9)
        # the joint-limit groups bracket the solution's v̇ (it is feasible)
        for g in groups:
            if g["section"] == "bound":
                j = g["rows"][0]
                assert g["lo"] - 1e-9 <= solution.x[j] <= g["hi"] + 1e-9
        names = [g["name"] for g in groups]
        assert "equation of motion (unactuated rows)" in names
        assert "contact left_foot: friction cone" in names
        assert ("level 0 tasks (balance)" in names) == (k == 1)


def test_the_replay_holds_the_scenarios_constraint_terms(tmp_path: Path) -> None:
    """A scenario's ``[constraints]`` are rows of every QP of its run (the loop's
    controller holds them), so the replay's controller holds them too: without them a
    replayed step of ``lean_on_table`` is another QP (17 N·m off the recorded torques
    at the end of a 2.5 s run, where the CoM support constraint binds)."""
    scenario = api.validate(ROOT / "scenarios" / "lean_on_table.toml")
    out = run_scenario(
        scenario,
        tmp_path / "run",
        options=RunOptions(duration=0.01),
        recording=False,
        plots=False,
    )
    rp = replay_run(scenario, out.directory, 0.0)
    names = [t.name for t in rp.controller.terms]
    assert rp.program.constraint_terms
    assert all(t.name in names for t in rp.program.constraint_terms)
    assert rp.solution is not None and rp.recorded_tau is not None
    assert np.max(np.abs(rp.solution.tau - rp.recorded_tau)) <= 1e-9
