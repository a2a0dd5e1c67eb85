"""TOML/YAML ↔ model round trips, the two formats' equivalence, and the JSON Schema."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from lqpscen.cli import main
from lqpscen.errors import SpecError
from lqpscen.spec import dumps, load, loads, to_data
from lqpscen.spec.schema import build_schema, schema_text

HERE = Path(__file__).parent
ROOT = HERE.parents[1]
DOCS = sorted([*(ROOT / "scenarios").glob("*.toml"), *(HERE / "valid").glob("*.*ml")])


@pytest.mark.parametrize("path", DOCS, ids=lambda p: p.name)
@pytest.mark.parametrize("fmt", ["toml", "yaml"])
def test_round_trip(path: Path, fmt: str) -> None:
    original = load(path)
    text = dumps(original, fmt)  # type: ignore[arg-type]
    again = loads(text, f"roundtrip.{fmt}", fmt)  # type: ignore[arg-type]
    assert to_data(again) == to_data(original)
    assert again.tasks.keys() == original.tasks.keys()
    assert [type(t) for t in again.tasks.values()] == [type(t) for t in original.tasks.values()]


def test_toml_and_yaml_load_to_the_same_model() -> None:
    toml_text = (ROOT / "scenarios" / "box.toml").read_text()
    a = loads(toml_text, "box.toml", "toml")
    b = loads(dumps(a, "yaml"), "box.yaml", "yaml")
    assert to_data(a) == to_data(b)
    assert b.source is not None and b.source.format == "yaml"


def test_defaults_keep_files_short() -> None:
    s = loads('[scenario]\nname = "x"\nduration = 1.0\n', "short.toml")
    assert s.robot.builtin == "icub"
    assert s.controller.mode == "hierarchical"
    assert s.controller.joint_limits.horizon == 0.15
    assert s.simulation.dt == 0.001 and s.simulation.gravity == [0.0, 0.0, -9.81]
    assert s.tasks == {} and s.events == []


def test_dispatch_of_references() -> None:
    s = load(ROOT / "scenarios" / "box.toml")
    kinds = {
        n: type(t.position).__name__ for n, t in s.tasks.items() if getattr(t, "position", None)
    }
    assert kinds == {
        "grab_left": "TrajectoryPosition",
        "grab_right": "TrajectoryPosition",
        "torso": "FixedJoint",
    }
    f = load(HERE / "valid" / "features.toml")
    assert type(f.tasks["follow"].position).__name__ == "AttachedPosition"  # type: ignore[union-attr]
    assert type(f.tasks["wave"].position).__name__ == "WaypointsPosition"  # type: ignore[union-attr]
    assert type(f.tasks["elbow"].position).__name__ == "TrajectoryJoint"  # type: ignore[union-attr]


def test_committed_schema_is_up_to_date(capsys: pytest.CaptureFixture[str]) -> None:
    committed = (ROOT / "schemas" / "scenario.schema.json").read_text(encoding="utf-8")
    assert committed == schema_text(), "schemas/ is stale: run `uv run lqpscen schema`"
    assert main(["schema", "--check", "--out", str(ROOT / "schemas")]) == 0


def test_schema_check_detects_stale_and_missing(tmp_path: Path) -> None:
    assert main(["schema", "--check", "--out", str(tmp_path)]) == 1  # missing
    assert main(["schema", "--out", str(tmp_path)]) == 0
    assert main(["schema", "--check", "--out", str(tmp_path)]) == 0
    f = tmp_path / "scenario.schema.json"
    f.write_text(f.read_text().replace('"duration"', '"durations"', 1))
    assert main(["schema", "--check", "--out", str(tmp_path)]) == 1


def _walk(node: object):  # type: ignore[no-untyped-def]
    if isinstance(node, dict):
        yield node
        for v in node.values():
            yield from _walk(v)
    elif isinstance(node, list):
        for v in node:
            yield from _walk(v)


def test_schema_uses_if_then_per_kind() -> None:
    from lqpscen.spec.kinds import task_kinds

    schema = build_schema()
    assert schema["$schema"].startswith("http://json-schema.org/")
    assert not any("oneOf" in n for n in _walk(schema))
    task = schema["properties"]["tasks"]["patternProperties"]
    (union,) = task.values()
    # one branch per registered kind, each pointing at that kind's own model
    kinds = task_kinds()
    assert union["properties"]["kind"]["enum"] == list(kinds)
    assert {"com", "frame", "joint", "posture", "walk"} <= set(kinds)
    thens = {b["if"]["properties"]["kind"]["const"]: b["then"]["$ref"] for b in union["allOf"]}
    assert thens == {name: f"#/$defs/{k.spec.__name__}" for name, k in kinds.items()}
    # Every field of every model carries a description (units live there).
    for name, d in schema["$defs"].items():
        for field, prop in d.get("properties", {}).items():
            assert "description" in prop or "$ref" in prop or "allOf" in prop, f"{name}.{field}"
    json.dumps(schema)  # serialisable


def test_every_scenario_starts_with_the_schema_directive() -> None:
    for path in (ROOT / "scenarios").glob("*.toml"):
        assert path.read_text().startswith("#:schema ../schemas/scenario.schema.json\n"), path


def test_loads_rejects_unknown_format() -> None:
    with pytest.raises(SpecError, match="unknown format 'json'"):
        loads("a = 1", "x.json", "json")  # type: ignore[arg-type]


def test_permission_denied_is_a_located_error(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    f = tmp_path / "x.toml"
    f.write_text("[scenario]\n")

    import os

    real_open = os.open

    def deny(path: Any, flags: int, *args: Any, **kwargs: Any) -> int:
        if os.fspath(path) == str(f):
            raise PermissionError(13, "Permission denied")
        return real_open(path, flags, *args, **kwargs)

    monkeypatch.setattr(os, "open", deny)
    with pytest.raises(SpecError) as info:
        load(f)
    assert str(info.value) == f"{f}: permission denied"


def test_language_doc_example_is_a_valid_toml_1_0_scenario() -> None:
    import re
    import tomllib

    from lqpscen.api import validate_text

    text = (ROOT / "docs" / "language.md").read_text(encoding="utf-8")
    block = re.search(r"```toml\n(.*?)```", text, re.S)
    assert block is not None
    tomllib.loads(block.group(1))  # strict TOML 1.0, not only toml-rs's dialect
    s = validate_text(block.group(1), "language.md.toml")
    assert s.scenario.name == "box" and len(s.events) == 2


@pytest.mark.parametrize("path", sorted((ROOT / "scenarios").glob("*.toml")), ids=lambda p: p.name)
def test_bundled_scenarios_are_toml_1_0(path: Path) -> None:
    import tomllib

    tomllib.loads(path.read_text(encoding="utf-8"))
