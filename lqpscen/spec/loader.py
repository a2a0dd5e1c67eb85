"""Loading a scenario document into a :class:`~lqpscen.spec.models.Scenario`.

Every problem becomes a :class:`~lqpscen.errors.Diagnostic` at ``path:line:col``
whose message starts with the dotted key it concerns. pydantic reports errors
at ``loc`` tuples that also contain the union tags chosen by the discriminators
(``kind=frame``, ``ref=fixed`` …); those are stripped by walking the ``loc``
through the raw data, and the remaining key path is looked up in the
document's :class:`~lqpscen.spec.source.PositionMap`.
"""

from __future__ import annotations

import re
import types
import typing
from pathlib import Path
from typing import Any, Union

from pydantic import BaseModel, ValidationError

from lqpscen.errors import Diagnostic, SpecError, did_you_mean
from lqpscen.spec import kinds as kinds_registry
from lqpscen.spec import models
from lqpscen.spec.limits import Limits
from lqpscen.spec.source import (
    Document,
    Format,
    Key,
    detect_format,
    dotted,
    parse,
    read_text,
)

_TAG_PREFIXES = ("kind=", "ref=", "cond=", "switch=")


def describe(value: Any) -> str:
    """A short description of a value for 'expected X, got Y' messages."""
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, int | float):
        return f"number {value}"
    if isinstance(value, str):
        shown = value if len(value) <= 40 else value[:37] + "..."
        return f"string '{shown}'"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return "an array"
    if value is None:
        return "null"
    return type(value).__name__


# --------------------------------------------------------------------------- types along a loc


def _unwrap(tp: Any) -> Any:
    while typing.get_origin(tp) is typing.Annotated:
        tp = typing.get_args(tp)[0]
    return tp


def _union_members(tp: Any) -> list[Any]:
    tp = _unwrap(tp)
    if typing.get_origin(tp) in (Union, types.UnionType):
        return list(typing.get_args(tp))
    return [tp]


def _tag_of(member: Any) -> str | None:
    if typing.get_origin(member) is typing.Annotated:
        for meta in typing.get_args(member)[1:]:
            tag = getattr(meta, "tag", None)
            if isinstance(tag, str):
                return tag
    return None


def _discriminator_of(tp: Any) -> Any:
    """The callable discriminator of a (possibly Optional) annotated union, if any."""
    for member in [tp, *_union_members(tp)]:
        if typing.get_origin(member) is typing.Annotated:
            for meta in typing.get_args(member)[1:]:
                fn = getattr(meta, "discriminator", None)
                if callable(fn):
                    return fn
    return None


def _step(tp: Any, elem: str | int) -> Any:
    """The type one ``loc`` element below ``tp``, or None when unknown."""
    members = _union_members(tp)
    if isinstance(elem, str) and elem.startswith(_TAG_PREFIXES):
        for m in members:
            inner = _union_members(m)
            for mm in [m, *inner]:
                if _tag_of(mm) == elem:
                    return mm  # keep its metadata (lengths, bounds) for the messages
        return None
    for m in members:
        m = _unwrap(m)
        if m is type(None):
            continue
        if isinstance(m, type) and issubclass(m, BaseModel):
            field = m.model_fields.get(str(elem))
            if field is not None:
                # pydantic moves Annotated metadata (lengths, bounds) into the FieldInfo.
                if field.metadata:
                    return typing.Annotated[(field.annotation, *field.metadata)]
                return field.annotation
            continue
        origin = typing.get_origin(m)
        if origin is dict:
            return typing.get_args(m)[1]
        if origin is list and isinstance(elem, int):
            return typing.get_args(m)[0]
    return None


def _type_at(loc: tuple[Any, ...], root: Any = None) -> Any:
    tp: Any = models.Scenario if root is None else root
    for elem in loc:
        if tp is None:
            return None
        # An inner discriminated union may sit behind Optional: pick it from the tag.
        tp = _step(tp, elem)
    return tp


def _model_at(loc: tuple[Any, ...], root: Any = None) -> type[BaseModel] | None:
    tp = _type_at(loc, root)
    for m in _union_members(tp) if tp is not None else []:
        m = _unwrap(m)
        if isinstance(m, type) and issubclass(m, BaseModel):
            return m
    return None


# --------------------------------------------------------------------------- loc → key path


def _raw_path(loc: tuple[Any, ...], data: Any) -> tuple[Key, bool]:
    """Strip discriminator tags and ``[key]`` markers; True when the last element
    does not exist in the data (a missing key)."""
    path: list[str | int] = []
    node = data
    missing = False
    for elem in loc:
        if elem == "[key]":
            continue
        if (
            isinstance(node, dict)
            and elem in node
            or isinstance(node, list)
            and isinstance(elem, int)
            and 0 <= elem < len(node)
        ):
            path.append(elem)
            node = node[elem]
        elif isinstance(elem, str) and elem.startswith(_TAG_PREFIXES):
            continue
        else:
            path.append(elem)
            node = None
            missing = True
    return tuple(path), missing


def _choices(expected: str) -> list[str]:
    return re.findall(r"'([^']*)'", expected)


def _message(err: Any, path: Key, root: Any = None, prefix: Key = ()) -> tuple[str, bool | Key]:
    """(message, where to point) for one pydantic error: True = at the key,
    False = at the value, or the key path whose value to point at. ``root`` is the
    validated type (default: Scenario) and ``prefix`` the key path of its value."""
    typ = err["type"]
    ctx = err.get("ctx") or {}
    inp = err.get("input")
    loc = tuple(err["loc"])
    path = (*prefix, *path)
    where = dotted(path)
    if typ == "missing":
        return f"{dotted(path[:-1])}: missing required key '{path[-1]}'", True
    if typ == "extra_forbidden":
        model = _model_at(loc[:-1], root)
        valid = sorted(model.model_fields) if model is not None else []
        hint = did_you_mean(str(path[-1]), valid)
        if not hint and valid:
            hint = f"; valid: {', '.join(valid)}"
        return f"{dotted(path[:-1])}: unknown key '{path[-1]}'{hint}", True
    if typ == "literal_error":
        valid = _choices(str(ctx.get("expected", "")))
        shown = describe(inp) if not isinstance(inp, str) else f"'{inp}'"
        hint = did_you_mean(inp, valid) if isinstance(inp, str) else ""
        return f"{where}: unknown value {shown}{hint}; valid: {', '.join(valid)}", False
    if typ in ("union_tag_not_found", "union_tag_invalid"):
        fn = _discriminator_of(_type_at(loc, root))
        if fn is kinds_registry.task_tag or fn is kinds_registry.constraint_tag:
            what = "task" if fn is kinds_registry.task_tag else "constraint"
            registered = (
                kinds_registry.task_kinds() if what == "task" else kinds_registry.constraint_kinds()
            )
            names = list(registered)
            kinds = ", ".join(names)
            if not isinstance(inp, dict):
                return f"{where}: expected a table, got {describe(inp)}", False
            if "kind" not in inp:
                return f"{where}: missing required key 'kind' (one of {kinds})", True
            kind = inp["kind"]
            if not isinstance(kind, str):
                return f"{where}.kind: expected a string, got {describe(kind)}", (*path, "kind")
            hint = did_you_mean(kind, names)
            msg = f"{where}.kind: unknown {what} kind '{kind}'{hint}; valid: {kinds}"
            return msg, (*path, "kind")
        if fn is models._cond_tag:
            if not isinstance(inp, dict):
                return f"{where}: expected a table, got {describe(inp)}", False
            keys = ", ".join(models.CONDITION_KEYS)
            given = ", ".join(f"'{k}'" for k in inp) or "none"
            return f"{where}: a condition needs one of the keys {keys} (got {given})", True
        return f"{where}: expected a table, got {describe(inp)}", False
    expected = {
        "string_type": "a string",
        "float_type": "a number",
        "int_type": "an integer",
        "bool_type": "a boolean (true or false)",
        "list_type": "an array",
        "dict_type": "a table",
        "model_type": "a table",
        "model_attributes_type": "a table",
    }.get(typ)
    if expected is not None:
        return f"{where}: expected {expected}, got {describe(inp)}", False
    if typ == "finite_number":
        return f"{where}: expected a finite number, got {inp}", False
    if typ in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<"}.get(typ, "<=")
        bound = next(iter(ctx.values())) if ctx else "?"
        shown = f"{bound:g}" if isinstance(bound, int | float) else str(bound)
        return f"{where}: must be {op} {shown}, got {inp}", False
    if typ in ("too_short", "too_long"):
        lo, actual = ctx.get("min_length"), ctx.get("actual_length")
        hi = ctx.get("max_length")
        model = _type_at(loc, root)
        lo = lo if lo is not None else _len_bound(model, "min_length")
        hi = hi if hi is not None else _len_bound(model, "max_length")
        if lo is not None and lo == hi:
            return f"{where}: expected exactly {lo} items, got {actual}", False
        if typ == "too_short":
            return (
                f"{where}: expected at least {lo} item{'s' if lo != 1 else ''}, got {actual}",
                False,
            )
        return f"{where}: expected at most {hi} items, got {actual}", False
    if typ == "string_pattern_mismatch":
        if "[key]" in loc:
            return (
                f"{dotted(path[:-1])}: invalid name '{path[-1]}': use letters, digits, '_' or "
                "'-', starting with a letter or '_'",
                True,
            )
        if str(ctx.get("pattern", "")).startswith("^x?y?z?"):
            return f"{where}: invalid axes '{inp}': a subset of 'xyz' in that order", False
        return f"{where}: invalid name '{inp}': use letters, digits, '_' or '-'", False
    if typ == "string_too_short":
        return f"{where}: must not be empty", False
    if typ == "value_error":
        msg = str(err.get("msg", "")).removeprefix("Value error, ")
        return f"{where}: {msg}", True
    return f"{where}: {err.get('msg', typ)}", False


def _len_bound(tp: Any, name: str) -> int | None:
    if tp is None:
        return None
    for meta in getattr(tp, "__metadata__", ()):
        v = getattr(meta, name, None)
        if v is not None:
            return int(v)
        for m in getattr(meta, "metadata", ()) or ():
            v = getattr(m, name, None)
            if v is not None:
                return int(v)
    return None


def diagnostics_from(exc: ValidationError, doc: Document) -> list[Diagnostic]:
    """Located diagnostics for every error of a pydantic ValidationError."""
    out: list[Diagnostic] = []
    seen: set[tuple[int, int, str]] = set()
    for err in exc.errors(include_url=False):
        path, _missing = _raw_path(tuple(err["loc"]), doc.data)
        msg, at_key = _message(err, path)
        if isinstance(at_key, tuple):
            line, col = doc.positions.value(at_key)
        else:
            line, col = doc.positions.key(path) if at_key else doc.positions.value(path)
        if (line, col, msg) in seen:
            continue
        seen.add((line, col, msg))
        out.append(Diagnostic(doc.path, line, col, msg, key=dotted(path)))
    out.sort(key=lambda d: (d.line, d.col))
    return out


# --------------------------------------------------------------------------- public


def parse_document(text: str, path_name: str, fmt: Format | None = None) -> Document:
    """Parse text (TOML or YAML) into a :class:`Document` with positions."""
    return parse(text, path_name, fmt or detect_format(path_name))


def from_document(doc: Document) -> models.Scenario:
    """Validate a parsed document's structure into a Scenario (no robot checks)."""
    if not isinstance(doc.data, dict):
        raise SpecError(
            [
                Diagnostic(
                    doc.path, 1, 1, f"expected a table at the top level, got {describe(doc.data)}"
                )
            ]
        )
    kinds_registry.ensure_language()
    try:
        scenario = models.Scenario.model_validate(doc.data)
    except ValidationError as exc:
        raise SpecError(diagnostics_from(exc, doc)) from None
    except (RecursionError, ValueError, TypeError) as exc:  # defensive: never a traceback
        raise SpecError([Diagnostic(doc.path, 1, 1, f"invalid document: {exc}")]) from None
    scenario._source = models.SourceInfo(path=doc.path, text=doc.text, format=doc.format)
    scenario._document = doc
    return scenario


def loads(text: str, path_name: str = "<string>", fmt: Format = "toml") -> models.Scenario:
    """Load a scenario from text; raises SpecError with every located diagnostic."""
    return from_document(parse(text, path_name, fmt))


def load(
    path: str | Path, fmt: Format | None = None, limits: Limits | None = None
) -> models.Scenario:
    """Load a scenario file (TOML, or YAML for .yaml/.yml); raises SpecError.
    ``limits`` bound the file's size (default: from the environment)."""
    name = str(path)
    text = read_text(path, limits)
    return from_document(parse(text, name, fmt or detect_format(name)))
