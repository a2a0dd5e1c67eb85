"""``explain --task``: a reach whose target lies beyond a joint limit names that limit."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lqpscen import api
from lqpscen.cli import main
from lqpscen.control.result import RunOptions
from lqpscen.control.run import run_scenario

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def far_reach(tmp_path_factory: pytest.TempPathFactory) -> Path:
    # the Panda's reach behind its base, lower and further than panda_reach.toml: the
    # shoulder (panda_joint2) lies on its limit while the tool point is still short
    text = (ROOT / "scenarios" / "panda_reach.toml").read_text()
    text = text.replace("target = [-0.30, 0.05, 0.49]", "target = [-0.45, 0.05, 0.30]")
    assert "[-0.45, 0.05, 0.30]" in text
    d = tmp_path_factory.mktemp("far")
    path = d / "far_reach.toml"
    path.write_text(text.replace("#:schema ../schemas/scenario.schema.json\n", ""))
    out = run_scenario(
        api.validate(path),
        d / "run",
        options=RunOptions(duration=1.61),
        recording=False,
        plots=False,
    )
    assert out.result.exit_code == 0
    return out.directory


def test_the_joint_limit_that_holds_a_reach_back_is_named(far_reach: Path) -> None:
    result = api.explain(far_reach, 1.6, "reach")
    assert result["kind"] == "task"
    focus = result["focus"]
    assert focus["level"] == "level 0" and focus["error"] > 0.01  # m short of the target
    assert focus["unit"] == "m"  # the frame task has a position only: its kind's unit
    from lqpscen.control.explain import render

    cm = f"{focus['error'] * 100:.3g} cm from its reference"
    assert f"reach: error {cm}" in render(result)  # "reach: 4.9 cm short"-style
    first = focus["held_back_by"][0]
    assert first["name"] == "panda_joint2 position limit (eq. 3)"
    assert first["multiplier"] > 0 and first["cost_drop"] > 0
    level0 = result["levels"][0]
    assert "panda_joint2 position limit (eq. 3)" in [a["name"] for a in level0["active"]]
    for level in result["levels"]:
        assert sum(t["share"] for t in level["tasks"].values()) == pytest.approx(1.0)
    assert json.loads(json.dumps(result)) == result  # --json prints it as it is


def test_explain_on_a_solved_step_asks_for_a_known_task(
    far_reach: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["explain", str(far_reach), "--at", "1.6"]) == 1
    assert "give --task NAME" in capsys.readouterr().err
    assert main(["explain", str(far_reach), "--at", "1.6", "--task", "reech"]) == 1
    assert "did you mean 'reach'" in capsys.readouterr().err
