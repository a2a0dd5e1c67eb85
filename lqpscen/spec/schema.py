"""The JSON Schema of the scenario language, generated from the pydantic models.

pydantic exports discriminated unions as ``oneOf``, which makes editors (taplo,
VS Code YAML) report "not valid under any of the given schemas". This module
rewrites them so errors are precise:

- tasks: ``kind`` must be one of the kinds, then one ``if kind == k then $ref`` per kind;
- references: an ``if/then/else`` chain on the keys present (``waypoints`` →
  waypoints; ``duration``/``profile`` → trajectory; a string ``target`` → attached;
  else fixed), the same dispatch as the loader's;
- conditions: ``if required [key] then $ref`` per condition key;
- any remaining ``oneOf`` becomes ``anyOf`` (its members are disjoint).

``build_schema()`` is what ``lqpscen schema`` writes to ``schemas/scenario.schema.json``.
"""

from __future__ import annotations

import json
from typing import Any

from lqpscen.spec import kinds, models

SCHEMA_DIALECT = "http://json-schema.org/draft-07/schema#"
SCHEMA_ID = "https://lqpscen.invalid/schemas/scenario.schema.json"
SCHEMA_FILE = "scenario.schema.json"


def _refs(node: dict[str, Any]) -> list[str]:
    return [m.get("$ref", "").rsplit("/", 1)[-1] for m in node.get("oneOf", [])]


def _kind_specs() -> dict[str, str]:
    """The registered kinds by the schema name of their spec."""
    return {k.spec.__name__: k.name for k in kinds.task_kinds().values()}


def _task_union(refs: list[str]) -> dict[str, Any]:
    names = _kind_specs()
    by_kind = {names[ref]: ref for ref in refs}
    return {
        "type": "object",
        "required": ["kind"],
        "properties": {"kind": {"enum": list(by_kind), "description": "task kind"}},
        "allOf": [
            {
                "if": {"properties": {"kind": {"const": kind}}, "required": ["kind"]},
                "then": {"$ref": f"#/$defs/{ref}"},
            }
            for kind, ref in by_kind.items()
        ],
    }


def _ref_union(refs: list[str]) -> dict[str, Any]:
    by_prefix = {
        p: r
        for r in refs
        for p in ("Fixed", "Trajectory", "Waypoints", "Attached")
        if r.startswith(p)
    }
    fallback: dict[str, Any] = {"$ref": f"#/$defs/{by_prefix['Fixed']}"}
    if "Attached" in by_prefix:
        fallback = {
            "if": {"properties": {"target": {"type": "string"}}, "required": ["target"]},
            "then": {"$ref": f"#/$defs/{by_prefix['Attached']}"},
            "else": fallback,
        }
    return {
        "type": "object",
        "if": {"required": ["waypoints"]},
        "then": {"$ref": f"#/$defs/{by_prefix['Waypoints']}"},
        "else": {
            "if": {"anyOf": [{"required": ["duration"]}, {"required": ["profile"]}]},
            "then": {"$ref": f"#/$defs/{by_prefix['Trajectory']}"},
            "else": fallback,
        },
    }


def _condition_union(refs: list[str]) -> dict[str, Any]:
    keys = {}
    for ref in refs:
        cls = getattr(models, ref)
        key = next(k for k in models.CONDITION_KEYS if k in cls.model_fields)
        keys[key] = ref
    return {
        "type": "object",
        "anyOf": [{"required": [k]} for k in keys],
        "allOf": [
            {"if": {"required": [k]}, "then": {"$ref": f"#/$defs/{ref}"}} for k, ref in keys.items()
        ],
    }


def _rewrite(node: Any) -> Any:
    if isinstance(node, list):
        return [_rewrite(x) for x in node]
    if not isinstance(node, dict):
        return node
    out = {k: _rewrite(v) for k, v in node.items()}
    if "oneOf" in out:
        refs = _refs(out)
        rest = {k: v for k, v in out.items() if k != "oneOf"}
        if refs and all(r in _kind_specs() for r in refs):
            return {**rest, **_task_union(refs)}
        if refs and all(r.endswith("Condition") for r in refs):
            return {**rest, **_condition_union(refs)}
        if (
            refs
            and all(r and r[0].isupper() for r in refs)
            and any(r.startswith("Fixed") for r in refs)
        ):
            return {**rest, **_ref_union(refs)}
        return {**rest, "anyOf": out["oneOf"]}
    return out


def build_schema() -> dict[str, Any]:
    """The scenario JSON Schema (draft-07) with precise per-kind dispatch."""
    kinds.ensure_language()
    raw = models.Scenario.model_json_schema()
    schema = _rewrite(raw)
    head = {
        "$schema": SCHEMA_DIALECT,
        "$id": SCHEMA_ID,
        "title": "lqpscen scenario",
        "description": "A whole-body LQP control scenario for a humanoid robot (lqpscen).",
    }
    body = {k: v for k, v in schema.items() if k not in ("title", "description")}
    return {**head, **body}


def schema_text() -> str:
    """The schema as the committed file's text (stable key order, trailing newline)."""
    return json.dumps(build_schema(), indent=2, ensure_ascii=False) + "\n"
