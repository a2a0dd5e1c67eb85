"""A sweep's plan (lqpscen/sweep/plan.py): parameters from the command line and sweep
files, the grid and random variants, paths checked first, invalid values as rows."""

from __future__ import annotations

from pathlib import Path

import pytest

from lqpscen import api
from lqpscen.errors import SpecError, UsageError
from lqpscen.sweep import Plan, load_sweep_file, parameters_from, parse_set

ROOT = Path(__file__).resolve().parents[2]
STAND = ROOT / "scenarios" / "stand.toml"


@pytest.fixture(scope="module")
def stand() -> api.Scenario:
    return api.validate(STAND)


def test_set_syntax() -> None:
    p = parse_set("tasks.balance.stiffness=10,20.5, 40")
    assert p.values == (10, 20.5, 40) and p.paths == ("tasks.balance.stiffness",)
    p = parse_set("robot.initial_base.position=[0, 0, 0.6],[0, 0.1, 0.6]")
    assert p.values == ([0, 0, 0.6], [0, 0.1, 0.6])  # commas inside brackets belong to a value
    p = parse_set("controller.joint_limits.horizon=0.01:0.05:5")
    assert p.values == pytest.approx((0.01, 0.02, 0.03, 0.04, 0.05)) and p.spacing == "linear"
    p = parse_set("controller.joint_limits.horizon=0.01:0.05")
    assert p.range == (0.01, 0.05) and p.spacing == "uniform"
    with pytest.raises(UsageError, match="no grid"):
        p.grid()
    with pytest.raises(SpecError, match="expected PATH=V1,V2"):
        parse_set("tasks.balance.stiffness")


def test_grid_and_random_variants(stand: api.Scenario) -> None:
    params = parameters_from(
        {"tasks.balance.stiffness": [20, 40], "tasks.posture.weight": "0.1:0.3:2"}
    )
    plan = Plan.build(stand, params)
    assert [v.values for v in plan.variants] == [
        {"tasks.balance.stiffness": 20, "tasks.posture.weight": 0.1},
        {"tasks.balance.stiffness": 20, "tasks.posture.weight": 0.3},
        {"tasks.balance.stiffness": 40, "tasks.posture.weight": 0.1},
        {"tasks.balance.stiffness": 40, "tasks.posture.weight": 0.3},
    ]
    # each variant is a full scenario that loads back with its values
    v = api.loads(plan.variants[1].text or "")
    assert v.tasks["balance"].stiffness == 20 and v.tasks["posture"].weight == 0.3
    assert v.controller.solver.max_iter == stand.controller.solver.max_iter  # defaults written

    uniform = [parse_set("tasks.balance.stiffness=10:50")]
    a = Plan.build(stand, uniform, mode="random", samples=3, seed=7)
    b = Plan.build(stand, uniform, mode="random", samples=3, seed=7)
    drawn = [v.values["tasks.balance.stiffness"] for v in a.variants]
    assert drawn == [v.values["tasks.balance.stiffness"] for v in b.variants]
    assert all(10 <= x <= 50 for x in drawn) and len(set(drawn)) == 3


def test_paths_are_checked_before_anything(stand: api.Scenario) -> None:
    with pytest.raises(SpecError) as info:
        Plan.build(stand, [parse_set("tasks.balanse.stiffness=1,2")])
    (d,) = info.value.diagnostics
    assert "tasks has no entry 'balanse' (did you mean 'balance'?)" in d.message
    assert d.path == "--set tasks.balanse.stiffness=1,2"


def test_an_invalid_value_is_a_variant_that_is_not_run(stand: api.Scenario) -> None:
    plan = Plan.build(stand, [parse_set("tasks.balance.stiffness=30,-1")])
    ok, bad = plan.variants
    assert ok.text is not None and ok.invalid is None
    assert bad.text is None and "tasks.balance.stiffness: must be >= 0, got -1" in (
        bad.invalid or ""
    )


def test_sweep_file_errors_are_located(tmp_path: Path) -> None:
    f = tmp_path / "s.toml"
    f.write_text(
        '[sweep]\nbase = "b.toml"\n\n[sweep.parameters.k]\npath = "tasks.x.weight"\n'
        "values = [1]\nlinspace = [0, 1, 3]\n"
    )
    with pytest.raises(SpecError) as info:
        load_sweep_file(f)
    (d,) = info.value.diagnostics
    assert d.line == 4 and "exactly one of 'values', 'linspace'" in d.message


def test_bundled_sweep_files_name_valid_paths() -> None:
    for name in ("box_ramp", "reach_horizon"):
        spec, params, base = load_sweep_file(ROOT / "scenarios" / "sweeps" / f"{name}.toml")
        plan = Plan.build(base, params, metrics=spec.metrics, duration=spec.duration)
        assert all(v.text is not None for v in plan.variants), name
    params = load_sweep_file(ROOT / "scenarios" / "sweeps" / "box_ramp.toml")[1]
    (ramp,) = [p for p in params if p.name == "ramp"]
    assert ramp.values == (0.0, 0.1, 0.2, 0.4, 0.8, 1.2)
