"""Reading scenario documents with source positions.

Both parsers produce plain Python data (dict, list, str, int, float, bool) and a
:class:`PositionMap` from key paths (``("tasks", "grab", "frame")``) to the
1-based line and column of the key and of its value, so that any error found
later — by pydantic or by the semantic checks — points at the right place.

- TOML: ``toml_rs.load_with_metadata`` gives positions per key and per array item;
  tables defined by a ``[header]`` carry none, so their position is found by
  looking for the header in the text.
- YAML: ruamel.yaml's round-trip loader keeps ``.lc`` positions (0-based).

Before a parser sees a file, its size and its kind are checked (:func:`read_text`:
regular files only, at most :attr:`~lqpscen.spec.limits.Limits.max_file_size` bytes)
and its text's nesting depth (:mod:`lqpscen.spec.nesting`); after YAML is parsed, what
its aliases expand to. Each is a located :class:`SpecError`, never a crash or a hang.
"""

from __future__ import annotations

import datetime
import os
import re
import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from lqpscen.errors import Diagnostic, SpecError
from lqpscen.spec.limits import MAX_DEPTH, MAX_FILE_SIZE_ENV, Limits
from lqpscen.spec.nesting import toml_depth_problem, yaml_alias_problem, yaml_depth_problem

Key = tuple[str | int, ...]
Format = Literal["toml", "yaml"]


def dotted(path: Key) -> str:
    """``("events", 2, "at")`` → ``events[2].at``."""
    out = ""
    for p in path:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += f".{p}" if out else str(p)
    return out or "top level"


@dataclass
class PositionMap:
    """Key path → ((key line, key col), (value line, value col)), all 1-based."""

    keys: dict[Key, tuple[int, int]] = field(default_factory=dict)
    values: dict[Key, tuple[int, int]] = field(default_factory=dict)
    header_finder: Any = None

    def key(self, path: Key) -> tuple[int, int]:
        """Position of the key at ``path``, or of its nearest located ancestor."""
        return self._lookup(path, self.keys, self.values)

    def value(self, path: Key) -> tuple[int, int]:
        """Position of the value at ``path``, or of its nearest located ancestor."""
        return self._lookup(path, self.values, self.keys)

    def _lookup(
        self, path: Key, first: dict[Key, tuple[int, int]], second: dict[Key, tuple[int, int]]
    ) -> tuple[int, int]:
        p = tuple(path)
        while True:
            if p in first:
                return first[p]
            if p in second:
                return second[p]
            if self.header_finder is not None and p:
                found = self.header_finder(p)
                if found is not None:
                    return found
            if not p:
                return (1, 1)
            p = p[:-1]


@dataclass
class Document:
    """A parsed scenario document: its data, positions, text and format."""

    path: str
    text: str
    format: Format
    data: Any
    positions: PositionMap


def detect_format(path: str) -> Format:
    """'yaml' for .yaml/.yml, else 'toml'."""
    return "yaml" if Path(path).suffix.lower() in (".yaml", ".yml") else "toml"


#: What a path that is not a regular file is, by its ``stat`` type.
_NOT_REGULAR = (
    (stat.S_ISDIR, "is a directory, not a scenario file"),
    (stat.S_ISFIFO, "is a FIFO (named pipe), not a scenario file"),
    (stat.S_ISCHR, "is a character device, not a scenario file"),
    (stat.S_ISBLK, "is a block device, not a scenario file"),
    (stat.S_ISSOCK, "is a socket, not a scenario file"),
)


def _not_regular(mode: int) -> str | None:
    for test, message in _NOT_REGULAR:
        if test(mode):
            return message
    return None if stat.S_ISREG(mode) else "is not a regular file, not a scenario file"


def _too_large(size: int, limit: int) -> str:
    return (
        f"file too large: {size} bytes, more than the limit of {limit} bytes "
        f"(set {MAX_FILE_SIZE_ENV} to raise it)"
    )


def _read_bounded(name: str, limit: int) -> bytes:
    """At most ``limit`` bytes of a regular file. Its kind and size are checked with
    ``stat`` before it is opened (a FIFO or a device would block or never end), then
    again on the open file, which is opened non-blocking in case it was swapped; the
    read stops after ``limit + 1`` bytes whatever the size claimed (``/proc`` files
    claim 0)."""

    def fail(message: str) -> SpecError:
        return SpecError([Diagnostic(name, 0, 0, message)])

    try:
        st = os.stat(name)
        problem = _not_regular(st.st_mode)
        if problem is not None:
            raise fail(problem)
        if st.st_size > limit:
            raise fail(_too_large(st.st_size, limit))
        fd = os.open(name, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise fail("file not found") from None
    except IsADirectoryError:
        raise fail("is a directory, not a scenario file") from None
    except PermissionError:
        raise fail("permission denied") from None
    except OSError as exc:
        raise fail(f"cannot read: {exc.strerror or exc}") from None
    try:
        problem = _not_regular(os.fstat(fd).st_mode)
        if problem is not None:
            raise fail(problem)
        chunks: list[bytes] = []
        got = 0
        while got <= limit:
            chunk = os.read(fd, min(1 << 16, limit + 1 - got))
            if not chunk:
                break
            chunks.append(chunk)
            got += len(chunk)
    except OSError as exc:
        raise fail(f"cannot read: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    if got > limit:
        raise fail(
            f"file too large: more than the limit of {limit} bytes "
            f"(set {MAX_FILE_SIZE_ENV} to raise it)"
        )
    return b"".join(chunks)


def read_text(path: str | Path, limits: Limits | None = None) -> str:
    """The file's text as UTF-8, or a :class:`SpecError` saying why it cannot be read:
    not a regular file, larger than ``limits.max_file_size`` (default: from the
    environment, :meth:`Limits.from_environment`), unreadable, binary or not UTF-8."""
    name = str(path)
    lim = limits if limits is not None else Limits.from_environment()
    raw = _read_bounded(name, lim.max_file_size)
    if b"\x00" in raw:
        raise SpecError(
            [Diagnostic(name, 0, 0, "binary file, not a scenario (contains NUL bytes)")]
        )
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        col = exc.start - (raw.rfind(b"\n", 0, exc.start) + 1) + 1
        raise SpecError(
            [Diagnostic(name, line, col, f"not UTF-8 text (byte 0x{raw[exc.start]:02x})")]
        ) from None


def _too_deep(path: str, line: int, col: int, key: Key) -> SpecError:
    where = dotted(key)
    return SpecError(
        [Diagnostic(path, line, col, f"{where}: nested more than {MAX_DEPTH} levels deep", where)]
    )


def parse(text: str, path: str, fmt: Format) -> Document:
    """Parse ``text`` into data and positions; syntax errors become a located SpecError."""
    if not text.strip() or all(
        not ln.strip() or ln.lstrip().startswith("#") for ln in text.splitlines()
    ):
        raise SpecError([Diagnostic(path, 0, 0, "empty scenario file")])
    if fmt == "toml":
        found = toml_depth_problem(text)
        if found is not None:
            raise _too_deep(path, *found)
        return _parse_toml(text, path)
    if fmt == "yaml":
        found = yaml_depth_problem(text)
        if found is not None:
            raise _too_deep(path, *found)
        return _parse_yaml(text, path)
    raise SpecError([Diagnostic(path, 0, 0, f"unknown format '{fmt}' (valid: toml, yaml)")])


# --------------------------------------------------------------------------- TOML


def _first(v: Any) -> int:
    # toml_rs gives a column (or line) either as an int or as a [start, end] span.
    if isinstance(v, list | tuple):
        return int(v[0])
    return int(v)


def _is_wrapper(node: Any) -> bool:
    # A key/value node carries positions; a table defined by a [header] is a plain
    # mapping of its children (whose values are always nodes, i.e. dicts).
    return isinstance(node, dict) and any(
        isinstance(node.get(k), int | list | tuple) for k in ("value_line", "key_line")
    )


def _parse_toml(text: str, path: str) -> Document:
    import toml_rs

    try:
        doc = toml_rs.load_with_metadata(text)
    except toml_rs.TOMLDecodeError as exc:
        lines = [ln.strip() for ln in str(exc.msg).splitlines() if ln.strip()]
        detail = lines[-1] if lines else "syntax error"
        raise SpecError(
            [Diagnostic(path, int(exc.lineno), int(exc.colno), f"TOML syntax error: {detail}")]
        ) from None
    except (ValueError, TypeError) as exc:  # e.g. out-of-range dates, odd numbers
        raise SpecError([Diagnostic(path, 1, 1, f"TOML syntax error: {exc}")]) from None
    positions = PositionMap()

    def walk_children(children: dict[str, Any], prefix: Key) -> None:
        for k, node in children.items():
            walk(node, (*prefix, k))

    def walk(node: Any, key: Key) -> None:
        if _is_wrapper(node):
            if "key_line" in node:
                positions.keys[key] = (_first(node["key_line"]), _first(node["key_col"]))
            if "value_line" in node:
                positions.values[key] = (_first(node["value_line"]), _first(node["value_col"]))
            else:
                positions.values[key] = positions.keys[key]
            if key not in positions.keys:
                positions.keys[key] = positions.values[key]
            inner = node.get("value")
            if isinstance(inner, dict):
                walk_children(inner, key)
            elif isinstance(inner, list):
                for i, item in enumerate(inner):
                    walk(item, (*key, i))
        elif isinstance(node, dict):
            walk_children(node, key)

    walk_children(doc.meta.get("nodes", {}), ())
    positions.header_finder = _toml_header_finder(text)
    data = _plain(doc.value)
    return Document(path, text, "toml", data, positions)


def _toml_header_finder(text: str) -> Any:
    lines = text.splitlines()

    def find(path: Key) -> tuple[int, int] | None:
        parts = [p for p in path if isinstance(p, str)]
        if len(parts) != len(path):
            return None
        pat = r"\s*\.\s*".join(
            rf"(?:{re.escape(p)}|\"{re.escape(p)}\"|'{re.escape(p)}')" for p in parts
        )
        rx = re.compile(rf"^\s*\[\[?\s*{pat}\s*(\]|\.)")
        for i, ln in enumerate(lines):
            m = rx.match(ln)
            if m:
                return (i + 1, len(ln) - len(ln.lstrip()) + 1)
        return None

    return find


def _plain(v: Any) -> Any:
    """Plain JSON-like Python data; dates and times are kept as their ISO text so that
    pydantic reports them as wrong types rather than crashing."""
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_plain(x) for x in v]
    if isinstance(v, bool):
        return bool(v)
    if isinstance(v, int):
        return int(v)
    if isinstance(v, float):
        return float(v)
    if isinstance(v, str):
        return str(v)
    if isinstance(v, datetime.date | datetime.time):
        return v.isoformat()
    if v is None:
        return None
    return str(v)


# --------------------------------------------------------------------------- YAML


def _parse_yaml(text: str, path: str) -> Document:
    from ruamel.yaml import YAML
    from ruamel.yaml.comments import CommentedMap, CommentedSeq
    from ruamel.yaml.error import MarkedYAMLError, YAMLError

    yaml = YAML(typ="rt")
    try:
        raw = yaml.load(text)
    except MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line, col = (mark.line + 1, mark.column + 1) if mark is not None else (1, 1)
        what = exc.problem or exc.context or "syntax error"
        raise SpecError([Diagnostic(path, line, col, f"YAML syntax error: {what}")]) from None
    except (YAMLError, ValueError, TypeError, RecursionError) as exc:
        raise SpecError([Diagnostic(path, 1, 1, f"YAML syntax error: {exc}")]) from None
    # Aliases share nodes; the walk below copies each use: measure that first.
    problem = yaml_alias_problem(raw)
    if problem is not None:
        where = dotted(problem.key)
        raise SpecError(
            [Diagnostic(path, problem.line, problem.col, f"{where}: {problem.message}", where)]
        )
    positions = PositionMap()

    def walk(node: Any, key: Key) -> Any:
        if isinstance(node, CommentedMap):
            out: dict[str, Any] = {}
            for k in node:
                sk = str(k)
                try:
                    kl, kc = node.lc.key(k)
                    vl, vc = node.lc.value(k)
                    positions.keys[(*key, sk)] = (kl + 1, kc + 1)
                    positions.values[(*key, sk)] = (vl + 1, vc + 1)
                except (KeyError, TypeError, AttributeError):
                    pass  # merged keys (<<) have no position of their own
                out[sk] = walk(node[k], (*key, sk))
            return out
        if isinstance(node, CommentedSeq):
            items = []
            for i, x in enumerate(node):
                try:
                    il, ic = node.lc.item(i)
                    positions.keys[(*key, i)] = positions.values[(*key, i)] = (il + 1, ic + 1)
                except (KeyError, TypeError, AttributeError):
                    pass
                items.append(walk(x, (*key, i)))
            return items
        return _plain(node)

    try:
        data = walk(raw, ())
    except RecursionError:
        raise SpecError([Diagnostic(path, 1, 1, "YAML document nested too deeply")]) from None
    if isinstance(raw, CommentedMap):
        positions.keys[()] = positions.values[()] = (1, 1)
    return Document(path, text, "yaml", data, positions)
