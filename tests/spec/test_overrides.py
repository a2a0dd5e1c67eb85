"""Overrides by dotted path (lqpscen/spec/overrides.py): paths read in the language's
terms, bad paths and values as located errors naming the valid keys."""

from __future__ import annotations

from pathlib import Path

import pytest

from lqpscen import api
from lqpscen.errors import SpecError
from lqpscen.spec import overrides as ov

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def box() -> api.Scenario:
    return api.load(ROOT / "scenarios" / "box.toml")


@pytest.mark.parametrize(
    ("assignment", "check"),
    [
        ("tasks.back_upright.stiffness=80", lambda s: s.tasks["back_upright"].stiffness == 80),
        (
            "events.lift.set_weight.back_upright.over=0.4",
            lambda s: s.events[0].set_weight["back_upright"].over == 0.4,
        ),
        ("world.objects.box.mass=2.5", lambda s: s.world.objects[1].mass == 2.5),
        (
            "controller.joint_limits.horizon=0.05",
            lambda s: s.controller.joint_limits.horizon == 0.05,
        ),
        # a default the document does not write, a new entry, an index, a bare string
        ("simulation.ground.friction=0.5", lambda s: s.simulation.ground.friction == 0.5),
        (
            "events.lift.set_weight.posture={ to = 0.1, over = 0.5 }",
            lambda s: s.events[0].set_weight["posture"].to == 0.1,
        ),
        (
            "world.objects.box.pose.position.2=0.6",
            lambda s: s.world.objects[1].pose.position[2] == 0.6,
        ),
        ("events.0.when.all.0.after=1.0", lambda s: s.events[0].when.all[0].after == 1.0),
        (
            "events.lift.set_weight.back_upright.ease=linear",
            lambda s: s.events[0].set_weight["back_upright"].ease == "linear",
        ),
    ],
)
def test_paths_in_the_language_terms(box: api.Scenario, assignment: str, check) -> None:
    new = api.override(box, assignment, checked=False)
    assert check(new)
    # the original is untouched and the new document records what runs
    assert box.tasks["back_upright"].stiffness == 30.0
    assert new.source is not None
    assert api.to_data(api.loads(new.source.text)) == api.to_data(new)


@pytest.mark.parametrize(
    ("assignment", "expected"),
    [
        (
            "tasks.back_uprigt.stiffness=80",
            "tasks has no entry 'back_uprigt' (did you mean 'back_upright'?); valid: {tasks}",
        ),
        (
            "events.lft.set_weight.back_upright.over=1",
            "events has no entry 'lft' (did you mean 'lift'?); valid: {events}, an index 0..{last}",
        ),
        (
            "controller.joint_limit.horizon=1",
            "controller has no key 'joint_limit' (did you mean 'joint_limits' or "
            "'velocity_limits'?); valid: mode, dt, joint_limits, velocity_limits, "
            "regularisation, solver",
        ),
        ("world.objects.bx.mass=1", "world.objects has no entry 'bx' (did you mean 'box'?)"),
        ("tasks.balance.stiffness.x=1", "tasks.balance.stiffness is a number: it has no key 'x'"),
        ("tasks..stiffness=1", "an empty key in the path"),
        (
            "events.lift.set_target.grab_left.positon.duration=1",
            "events.lift.set_target.grab_left has no entry 'positon' (did you mean 'position'?)",
        ),
    ],
)
def test_bad_paths_list_the_valid_keys(box: api.Scenario, assignment: str, expected: str) -> None:
    with pytest.raises(SpecError) as info:
        api.override(box, assignment, checked=False)
    (d,) = info.value.diagnostics
    # the document's own names, in its order (box.toml may gain or lose some)
    names = {
        "tasks": ", ".join(box.tasks),
        "events": ", ".join(e.name for e in box.events if e.name),
        "last": len(box.events) - 1,
    }
    assert expected.format(**names) in d.message
    assert d.path == f"--set {assignment}"


@pytest.mark.parametrize(
    ("assignment", "expected"),
    [
        ("tasks.balance.stiffness=-1", "tasks.balance.stiffness: must be >= 0, got -1"),
        ("controller.joint_limits.horizon=abc", "expected a number, got string 'abc'"),
        (
            "events.lift.set_weight.back_upright.ease=smoth",
            "unknown value 'smoth' (did you mean 'smoothstep'?)",
        ),
    ],
)
def test_bad_values_point_at_the_override(
    box: api.Scenario, assignment: str, expected: str
) -> None:
    with pytest.raises(SpecError) as info:
        api.override(box, assignment, checked=False)
    (d,) = info.value.diagnostics
    assert expected in d.message and d.path == f"--set {assignment}"


def test_values_are_toml_literals() -> None:
    assert ov.parse_value("0.4") == 0.4
    assert ov.parse_value("[0, 0, 1]") == [0, 0, 1]
    assert ov.parse_value("{ to = 1.0, over = 0.8 }") == {"to": 1.0, "over": 0.8}
    assert ov.parse_value('"chest"') == "chest" == ov.parse_value("chest")
    assert ov.parse_value("true") is True
    for v in (0.25, [1, 2], {"a": 1.5}, "x", False):
        assert ov.parse_value(ov.format_value(v)) == v


def test_a_later_override_wins_and_every_path_is_checked_first(box: api.Scenario) -> None:
    new = api.override(
        box, "tasks.balance.stiffness=20", {"tasks.balance.stiffness": 25.0}, checked=False
    )
    assert new.tasks["balance"].stiffness == 25.0
    with pytest.raises(SpecError) as info:
        ov.check_paths(
            api.to_data(box),
            [("tasks.nope.weight", ov.Origin("a")), ("controller.dtt", ov.Origin("b"))],
        )
    assert [d.path for d in info.value.diagnostics] == ["a", "b"]


def test_semantic_problems_of_an_override_point_at_it(box: api.Scenario) -> None:
    with pytest.raises(SpecError) as info:
        api.override(box, "tasks.back_upright.frame=chst")
    msgs = [(d.path, d.message) for d in info.value.diagnostics]
    assert any(p == "--set tasks.back_upright.frame=chst" and "chst" in m for p, m in msgs), msgs
