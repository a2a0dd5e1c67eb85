"""The language reference of the task kinds, generated from the registry
(:mod:`lqpscen.spec.kinds`): ``docs/kinds.md``, written and checked with the schema by
``lqpscen schema`` so that the docs list exactly the kinds the language accepts."""

from __future__ import annotations

import inspect
import typing
from typing import Any

from pydantic.fields import FieldInfo

from lqpscen.spec import kinds, models

KINDS_FILE = "kinds.md"


def _default(info: FieldInfo) -> str:
    if info.is_required():
        return "required"
    if info.default_factory is not None:
        value: Any = info.default_factory()  # type: ignore[call-arg]
    else:
        value = info.default
    if value is None:
        return "—"
    return f"`{_toml(value.model_dump(exclude_none=True) if isinstance(value, models.SpecModel) else value)}`"


def _toml(value: Any) -> str:
    """A default as the inline TOML a user would write."""
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + " }"
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, bool):
        return str(value).lower()
    return str(value)


def _fields_table(model: type[models.SpecModel], skip: set[str]) -> list[str]:
    rows = ["| key | default | meaning |", "|---|---|---|"]
    for name, info in model.model_fields.items():
        if name in skip:
            continue
        desc = (info.description or "").replace("|", "\\|")
        rows.append(f"| `{name}` | {_default(info)} | {desc} |")
    return rows


def _classes(tp: Any) -> set[type]:
    found: set[type] = set()
    stack = [tp]
    while stack:
        t = stack.pop()
        if isinstance(t, type):
            found.add(t)
            if issubclass(t, models.SpecModel):
                stack += [f.annotation for f in t.model_fields.values()]
        else:
            stack.extend(typing.get_args(t))
    return found


#: The models of the reference forms, described once in docs/language.md.
_REFERENCE_MODELS = set().union(*(_classes(u) for u in models.REFERENCE_UNIONS.values()))


def _nested(
    model: type[models.SpecModel], prefix: str = ""
) -> list[tuple[str, type[models.SpecModel]]]:
    """(key path, model) of the tables a model's keys hold, depth first (not the
    reference forms, which docs/language.md describes once)."""
    out: list[tuple[str, type[models.SpecModel]]] = []
    for name, info in model.model_fields.items():
        stack: list[Any] = [info.annotation]
        while stack:
            tp = stack.pop()
            if tp in _REFERENCE_MODELS:
                continue
            if isinstance(tp, type) and issubclass(tp, models.SpecModel):
                if not any(m is tp for _, m in out):  # left and right feet: one table
                    out.append((f"{prefix}{name}", tp))
                    out += _nested(tp, f"{prefix}{name}.")
                continue
            stack.extend(typing.get_args(tp))
    return out


def _paragraph(doc: str | None) -> str:
    return " ".join(inspect.cleandoc(doc or "").split())


def kinds_markdown() -> str:
    """``docs/kinds.md``: every registered kind with its keys, units and targets."""
    registry = kinds.task_kinds()
    common = set(models.TaskSpec.model_fields)
    out = [
        "# Task kinds",
        "",
        "<!-- Generated from the registry of kinds by `lqpscen schema`; do not edit. -->",
        "",
        "Every `[tasks.<name>]` table has a `kind`, one of: "
        + ", ".join(f"[`{n}`](#{n})" for n in registry)
        + ". Every kind has the common keys:",
        "",
        *_fields_table(models.TaskSpec, {"kind"}),
        "",
    ]
    for name, kind in registry.items():
        doc = inspect.cleandoc(kind.spec.__doc__ or "")
        out += [f"## {name}", "", doc, ""]
        out += _fields_table(kind.spec, common)
        for key, sub in _nested(kind.spec):
            out += ["", f"`{key}`: {_paragraph(sub.__doc__)}", ""]
            out += _fields_table(sub, set())
        if kind.targets:
            targets = ", ".join(f"`{f}` ({vk})" for f, vk in kind.targets.items())
            out += ["", f"Events may retarget (`set_target`): {targets}."]
            if kind.continues:
                fields = ", ".join(f"`{f}`" for f in sorted(kind.continues))
                out[-1] += (
                    f" A retarget of {fields} may continue the reference it replaces "
                    '(`start = "reference"`: value, velocity and acceleration; '
                    "[language.md](language.md#events))."
                )
        else:
            out += ["", "Events may not retarget it (no `set_target`)."]
        out += ["", f"Defined in `{kind.spec.__module__.replace('.', '/')}.py`.", ""]
    constraints = kinds.constraint_kinds()
    out += [
        "# Constraint kinds",
        "",
        "Every `[constraints.<name>]` table has a `kind`, one of: "
        + ", ".join(f"[`{n}`](#{n.replace('_', '-')}-constraint)" for n in constraints)
        + ". A constraint holds in every QP (every level) for the whole run.",
        "",
    ]
    for name, ckind in constraints.items():
        doc = inspect.cleandoc(ckind.spec.__doc__ or "")
        out += [f"## {name} (constraint)", "", doc, ""]
        out += _fields_table(ckind.spec, {"kind"})
        for key, sub in _nested(ckind.spec):
            out += ["", f"`{key}`: {_paragraph(sub.__doc__)}", ""]
            out += _fields_table(sub, set())
        out += ["", f"Defined in `{ckind.spec.__module__.replace('.', '/')}.py`.", ""]
    return "\n".join(out).rstrip() + "\n"
