"""Overrides by dotted path, in the language's own terms.

An override sets one value of a scenario: ``tasks.reach.stiffness = 80``,
``events.lift.set_weight.back_upright.over = 0.4``, ``world.objects.box.mass = 2.5``,
``controller.joint_limits.horizon = 0.05``. A path is read against the language before
anything runs:

- a table of the language (a model: ``controller``, a task, a ramp) takes its keys,
  whether the document writes them or not (a default may be overridden);
- a table of named entries (``tasks``, ``contacts``, ``set_weight``) takes the names the
  document has; the last element of a path may also add a new entry;
- an array of named tables (``events``, ``world.objects``) takes an entry's ``name``, or
  its index (``events.0``) for an entry without one; an array of values takes an index
  (``world.objects.box.pose.position.2``);
- a value (a number, a string) takes no key.

A bad path is a :class:`~lqpscen.errors.SpecError` naming the level it fails at and the
valid keys there, with did-you-mean. A value is a TOML literal (``0.4``, ``[0, 0, 1]``,
``{ to = 1.0, over = 0.8 }``, ``"chest"``); text that is no TOML literal is taken as a
string (``smoothstep``). The value is then checked with the whole scenario, by the models
and the semantic checks, and its problems point at the override (its ``origin``: the
command line's ``--set …`` or the sweep file's line).
"""

from __future__ import annotations

import copy
import types
import typing
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Union

from pydantic import BaseModel

from lqpscen.errors import Diagnostic, SpecError, did_you_mean, valid_names
from lqpscen.spec import models
from lqpscen.spec.source import Key

#: Where an override comes from when nothing else is said: the command line.
COMMAND_LINE = "--set"


@dataclass(frozen=True)
class Origin:
    """Where an override was written: a file and its 1-based line and column (0: none, as
    on the command line, where ``path`` is the option itself)."""

    path: str = COMMAND_LINE
    line: int = 0
    col: int = 0

    def diagnostic(self, message: str, key: str = "") -> Diagnostic:
        return Diagnostic(self.path, self.line, self.col, message, key=key)


@dataclass(frozen=True)
class Override:
    """Set the value at ``path`` (dotted, the language's terms) to ``value`` (plain data)."""

    path: str
    value: Any
    origin: Origin = Origin()

    def __str__(self) -> str:
        return f"{self.path}={format_value(self.value)}"


def parse_value(text: str) -> Any:
    """A TOML literal (number, boolean, string in quotes, array, inline table) as plain
    data; any other text is the string itself (``smoothstep``, ``chest``)."""
    import toml_rs

    stripped = text.strip()
    try:
        return toml_rs.loads(f"v = {stripped}")["v"]
    except Exception:  # toml_rs raises its own decode error: not a literal, so a string
        return stripped


def format_value(value: Any) -> str:
    """The TOML literal of a plain value (what :func:`parse_value` reads back)."""
    import json

    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # a TOML basic string
    if isinstance(value, list | tuple):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    if isinstance(value, dict):
        items = ", ".join(f"{json.dumps(str(k))} = {format_value(v)}" for k, v in value.items())
        return "{ " + items + " }" if items else "{}"
    return repr(value)


def parse_assignment(text: str, origin: Origin | None = None) -> Override:
    """``PATH=VALUE`` → :class:`Override`; a missing ``=`` or path is a SpecError."""
    where = origin or Origin(f"{COMMAND_LINE} {text}")
    path, sep, value = text.partition("=")
    if not sep or not path.strip():
        raise SpecError([where.diagnostic("expected PATH=VALUE, e.g. tasks.reach.stiffness=80")])
    return Override(path.strip(), parse_value(value), where)


# --------------------------------------------------------------------------- the language's types


def _unwrap(tp: Any) -> Any:
    while typing.get_origin(tp) is typing.Annotated:
        tp = typing.get_args(tp)[0]
    return tp


def _members(tp: Any) -> list[Any]:
    """The members of a (possibly annotated, possibly optional, possibly nested) union,
    None left out; each keeps its ``Annotated`` tag."""
    inner = _unwrap(tp)
    if typing.get_origin(inner) not in (Union, types.UnionType):
        return [tp]
    out: list[Any] = []
    for m in typing.get_args(inner):
        if typing.get_origin(_unwrap(m)) in (Union, types.UnionType):
            out += _members(m)
        elif m is not type(None):
            out.append(m)
    return out


def _tag(tp: Any) -> str | None:
    if typing.get_origin(tp) is typing.Annotated:
        for meta in typing.get_args(tp)[1:]:
            tag = getattr(meta, "tag", None)
            if isinstance(tag, str):
                return tag
    return None


def _discriminator(tp: Any) -> Any:
    """The callable discriminator of a union, searched through Optional and Annotated."""
    t = tp
    while typing.get_origin(t) is typing.Annotated:
        for meta in typing.get_args(t)[1:]:
            fn = getattr(meta, "discriminator", None)
            if callable(fn):
                return fn
        t = typing.get_args(t)[0]
    if typing.get_origin(t) in (Union, types.UnionType):
        for m in typing.get_args(t):
            fn = _discriminator(m)
            if fn is not None:
                return fn
    return None


def _models_of(tp: Any, node: Any) -> list[type[BaseModel]]:
    """The models a value of type ``tp`` may be: the one its discriminator picks for
    ``node`` when it picks one, else every model of the union."""
    members = _members(tp)
    fn = _discriminator(tp)
    if fn is not None and node is not None:
        tag = fn(node)
        chosen = [m for m in members if _tag(m) == tag]
        if chosen:
            members = chosen
    out = []
    for m in members:
        m = _unwrap(m)
        if isinstance(m, type) and issubclass(m, BaseModel):
            out.append(m)
    return out


def _field_type(model: type[BaseModel], name: str) -> Any:
    field = model.model_fields[name]
    if field.metadata:
        return typing.Annotated[(field.annotation, *field.metadata)]
    return field.annotation


def _container(tp: Any) -> tuple[str, Any] | None:
    """("dict" | "list", value type) for a table of entries or an array, else None."""
    for m in _members(tp):
        m = _unwrap(m)
        origin = typing.get_origin(m)
        if origin is dict:
            return "dict", typing.get_args(m)[1]
        if origin is list:
            return "list", typing.get_args(m)[0]
    return None


def _describe_type(tp: Any) -> str:
    inner = _unwrap(tp)
    if inner in (float, int):
        return "a number"
    if inner is bool:
        return "a boolean"
    if inner is str:
        return "a string"
    return "a value"


# --------------------------------------------------------------------------- paths


def _fail(origin: Origin, path: str, message: str) -> SpecError:
    return SpecError([origin.diagnostic(f"{path}: {message}", key=path)])


def resolve(data: Mapping[str, Any], path: str, origin: Origin | None = None) -> Key:
    """The key path into the scenario's plain data that ``path`` (dotted, the language's
    terms) names: names of array entries become indices. Raises SpecError when a level has
    no such key, listing that level's valid keys."""
    where = origin or Origin()
    parts = path.split(".")
    if not path or any(p == "" for p in parts):
        raise _fail(where, path, "an empty key in the path (write keys separated by single dots)")
    tp: Any = models.Scenario
    node: Any = data
    key: list[str | int] = []
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        here = ".".join(parts[:i]) or "top level"
        model_choices = _models_of(tp, node) if tp is not None else []
        if model_choices:
            fields: dict[str, Any] = {}
            for m in model_choices:
                for name in m.model_fields:
                    fields.setdefault(name, _field_type(m, name))
            if part not in fields:
                raise _fail(
                    where,
                    path,
                    f"{here} has no key '{part}'{did_you_mean(part, fields)}; "
                    f"{valid_names(part, list(fields))}",
                )
            tp = fields[part]
            key.append(part)
            node = node.get(part) if isinstance(node, dict) else None
            continue
        container = _container(tp) if tp is not None else None
        if (
            container is not None
            and container[0] == "dict"
            or (tp is None and isinstance(node, dict))
        ):
            names = list(node) if isinstance(node, dict) else []
            if part not in names and not last:
                raise _fail(
                    where,
                    path,
                    f"{here} has no entry '{part}'{did_you_mean(part, names)}; "
                    f"{valid_names(part, names)}",
                )
            tp = container[1] if container is not None else None
            key.append(part)
            node = node.get(part) if isinstance(node, dict) else None
            continue
        if (
            container is not None
            and container[0] == "list"
            or (tp is None and isinstance(node, list))
        ):
            items = node if isinstance(node, list) else []
            names = [
                str(it["name"])
                for it in items
                if isinstance(it, dict) and isinstance(it.get("name"), str)
            ]
            index: int | None = None
            if part in names:
                index = next(
                    j
                    for j, it in enumerate(items)
                    if isinstance(it, dict) and it.get("name") == part
                )
            elif part.isdigit() and int(part) < len(items):
                index = int(part)
            if index is None:
                shown = [*names, f"an index 0..{len(items) - 1}"] if items else ["none (empty)"]
                raise _fail(
                    where,
                    path,
                    f"{here} has no entry '{part}'{did_you_mean(part, names)}; "
                    f"valid: {', '.join(shown)}",
                )
            tp = container[1] if container is not None else None
            key.append(index)
            node = items[index]
            continue
        if tp is None or _unwrap(tp) is Any:
            # a free-form value (a target change's fields): what the document has
            names = list(node) if isinstance(node, dict) else []
            if isinstance(node, dict) and (part in names or last):
                key.append(part)
                node = node.get(part)
                tp = None
                continue
            if isinstance(node, dict):
                raise _fail(
                    where,
                    path,
                    f"{here} has no key '{part}'{did_you_mean(part, names)}; "
                    f"{valid_names(part, names)}",
                )
        raise _fail(where, path, f"{here} is {_describe_type(tp)}: it has no key '{part}'")
    return tuple(key)


def _set(data: Any, key: Key, value: Any) -> None:
    node = data
    for k in key[:-1]:
        node = node.setdefault(k, {}) if isinstance(node, dict) else node[k]
    node[key[-1]] = copy.deepcopy(value)


def apply_to_data(
    data: Mapping[str, Any], overrides: Iterable[Override]
) -> tuple[dict[str, Any], dict[Key, Override]]:
    """A copy of a scenario's plain ``data`` with ``overrides`` set, in order (a later one
    wins), and the key path of each. Every path is resolved before any value is set."""
    out = copy.deepcopy(dict(data))
    keyed: dict[Key, Override] = {}
    resolved = [(resolve(out, o.path, o.origin), o) for o in overrides]
    for key, o in resolved:
        _set(out, key, o.value)
        keyed[key] = o
    return out, keyed


def relocate(exc: SpecError, keyed: Mapping[Key, Override]) -> SpecError:
    """``exc`` with each diagnostic about an overridden value (its key at or below an
    override's) pointed at that override instead of the document."""
    by_dotted = {_dotted_of(k): o for k, o in keyed.items()}
    out: list[Diagnostic] = []
    for d in exc.diagnostics:
        o = next(
            (o for k, o in by_dotted.items() if d.key == k or d.key.startswith((k + ".", k + "["))),
            None,
        )
        if o is None:
            out.append(d)
        else:
            out.append(o.origin.diagnostic(d.message, key=d.key))
    return SpecError(out)


def _dotted_of(key: Key) -> str:
    from lqpscen.spec.source import dotted

    return dotted(key)


def check_paths(data: Mapping[str, Any], paths: Sequence[tuple[str, Origin]]) -> None:
    """Check every path against the language (SpecError with all the bad ones)."""
    problems: list[Diagnostic] = []
    for path, origin in paths:
        try:
            resolve(data, path, origin)
        except SpecError as exc:
            problems += exc.diagnostics
    if problems:
        raise SpecError(problems)


def apply(
    scenario: models.Scenario, overrides: Iterable[Override]
) -> tuple[models.Scenario, dict[Key, Override]]:
    """A new scenario, and the key path of each override: ``scenario`` with ``overrides`` set (paths resolved first, then the
    whole document validated again). Problems of an overridden value point at its
    override; the new scenario keeps the document's path (relative paths resolve as
    before) and its source text is the new document (what a run records)."""
    from pydantic import ValidationError

    from lqpscen.spec import to_data
    from lqpscen.spec.loader import diagnostics_from
    from lqpscen.spec.source import Document, PositionMap

    items = list(overrides)
    doc: Document | None = scenario._document
    base = doc.data if doc is not None and isinstance(doc.data, dict) else to_data(scenario)
    data, keyed = apply_to_data(base, items)
    src = scenario.source
    new_doc = Document(
        path=src.path if src is not None else "<memory>",
        text=src.text if src is not None else "",
        format=src.format if src is not None else "toml",
        data=data,
        positions=doc.positions if doc is not None else PositionMap(),
    )
    try:
        new = models.Scenario.model_validate(data)
    except ValidationError as exc:
        raise relocate(SpecError(diagnostics_from(exc, new_doc)), keyed) from None
    import toml_rs

    new._source = models.SourceInfo(
        path=new_doc.path, text=str(toml_rs.dumps(to_data(new))), format="toml"
    )
    new._document = new_doc
    return new, keyed
