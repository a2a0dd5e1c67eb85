"""A run whose QP fails keeps the failing steps (failures/<time>/, summary.json) and
``lqpscen explain`` names the culprit: the bundled scenarios/failing/weak_knees.toml."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lqpscen import api
from lqpscen.cli import main
from lqpscen.control.keep import failure_dir_name
from lqpscen.control.result import RunOptions
from lqpscen.control.run import run_scenario
from lqpscen.solve import QP, Solver

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def weak_knees(tmp_path_factory: pytest.TempPathFactory) -> Path:
    scenario = api.validate(ROOT / "scenarios" / "failing" / "weak_knees.toml")
    out = run_scenario(
        scenario,
        tmp_path_factory.mktemp("wk") / "run",
        options=RunOptions(duration=0.6),
        recording=False,
        plots=False,
    )
    assert out.result.exit_code == 4  # a QP was not solved
    return out.directory


def test_the_failing_steps_are_kept_and_listed(weak_knees: Path) -> None:
    summary = json.loads((weak_knees / "summary.json").read_text())
    kept = summary["failures"]
    assert kept, "summary.json lists the failing steps"
    dt = 0.002
    for f in kept:
        d = weak_knees / f["directory"]
        assert d.name == failure_dir_name(f["time"], dt)
        assert sorted(p.name for p in d.iterdir()) == sorted(f["files"])
        qp = QP.load(d / "level0.npz")
        with pytest.raises(Exception, match="not solved"):
            Solver().solve(qp)  # the kept QP is the failing one
        state = np.load(d / "state.npz")
        assert state["q"].shape == (39,) and state["v"].shape == (38,)
        program = json.loads((d / "program.json").read_text())
        assert program["time"] == pytest.approx(f["time"])
        assert program["contacts"]["left_foot"]["active"] is True
    # the run stops on the last one; the summary's failure gets the top three culprits
    assert summary["failure"]["kind"] == "solver"
    top = summary["failure"]["culprits"]
    assert 1 <= len(top) <= 3
    assert "knee torque bound" in top[0]
    # diagnosed at the first of the unsolved steps the run stopped on (all of them here)
    assert summary["failure"]["culprits_time"] == kept[0]["time"]


def test_explain_names_the_knee_torque_bound_first(
    weak_knees: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["explain", str(weak_knees), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["kind"] == "failure"
    first = result["culprits"][0]
    assert first["kind"] == "torque" and first["name"] in (
        "l_knee torque bound",
        "r_knee torque bound",
    )
    assert abs(first["limit"]) == pytest.approx(5.0)
    assert abs(first["needed"]) > 5.0
    assert main(["explain", str(weak_knees)]) == 0
    text = capsys.readouterr().out
    assert "1. " + first["message"] in text


def test_replaying_the_failing_step_fails_with_the_kept_qp(weak_knees: Path) -> None:
    first = json.loads((weak_knees / "summary.json").read_text())["failures"][0]
    rp = api.replay(weak_knees, first["time"])
    assert rp.solution is None and rp.error is not None
    kept = QP.load(weak_knees / first["directory"] / "level0.npz")
    assert np.array_equal(rp.error.problem.G, kept.G)
    assert np.array_equal(rp.error.problem.b, kept.b)
