"""The scenario language: pydantic models, loading TOML/YAML with source positions,
semantic checks against the robot, and the JSON Schema.

Public API::

    load(path) -> Scenario              # structure only; raises SpecError
    loads(text, path_name, fmt) -> Scenario
    dumps(scenario, fmt="toml") -> str  # the model back to a document

Checks against the robot need its model: :func:`lqpscen.api.validate`.

``Scenario.source`` keeps the path, raw text and format for provenance.
"""

from __future__ import annotations

from typing import Any

from lqpscen.spec.loader import load, loads
from lqpscen.spec.models import Scenario
from lqpscen.spec.source import Format

__all__ = ["Scenario", "dumps", "load", "loads", "to_data"]


def to_data(scenario: Scenario) -> dict[str, Any]:
    """Plain data of a scenario (None-valued keys left out, as TOML has no null)."""
    return scenario.model_dump(mode="json", exclude_none=True)


def dumps(scenario: Scenario, fmt: Format = "toml") -> str:
    """Serialise a scenario to TOML or YAML text that loads back to an equal model."""
    data = to_data(scenario)
    if fmt == "toml":
        import toml_rs

        return str(toml_rs.dumps(data))
    import io

    from ruamel.yaml import YAML

    buf = io.StringIO()
    yaml = YAML(typ="safe", pure=True)
    yaml.default_flow_style = False
    # Keep the document's order: task order is the order the compiler sees.
    yaml.representer.sort_base_mapping_type_on_output = False  # type: ignore[attr-defined]
    yaml.dump(data, buf)
    return buf.getvalue()
