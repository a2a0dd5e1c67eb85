"""How deep a document nests and how much its YAML aliases expand, checked before the
structure is built (:data:`lqpscen.spec.limits.MAX_DEPTH`,
:data:`~lqpscen.spec.limits.MAX_ALIAS_VALUES`).

The parsers cannot be trusted with hostile nesting: toml-rs crashes the interpreter
on arrays nested a few thousand deep, ruamel.yaml takes seconds to minutes on deep
flow collections, and every recursive walk of the data hits Python's recursion
limit. So the depth is found on the raw text by a small scanner that knows each
format's strings, comments and keys — exact for TOML, for YAML exact in flow
collections and by indentation in block ones — and reports where the limit is
crossed: ``(line, col, key path)``, all 1-based. The document itself is level 0;
every array or table (sequence or mapping) one level below the one that holds it,
including the tables that dotted keys and ``[a.b.c]`` headers create.

YAML aliases share nodes in the parsed document; expanding them into plain data
copies each use. :func:`yaml_alias_problem` measures, without expanding, what the
expansion would add and how deep it would nest, and finds cycles (an alias inside
its own anchor).
"""

from __future__ import annotations

import bisect
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from lqpscen.spec.limits import MAX_ALIAS_VALUES, MAX_DEPTH

Key = tuple[str | int, ...]
#: Where a problem is: (line, col, key path), 1-based.
Where = tuple[int, int, Key]


class _Lines:
    """1-based (line, col) of an offset in a text."""

    def __init__(self, text: str) -> None:
        self.starts = [0]
        i = text.find("\n")
        while i >= 0:
            self.starts.append(i + 1)
            i = text.find("\n", i + 1)

    def at(self, offset: int) -> tuple[int, int]:
        line = bisect.bisect_right(self.starts, offset)
        return line, offset - self.starts[line - 1] + 1


# --------------------------------------------------------------------------- TOML

_TOML_BARE_STOP = frozenset(" \t\r\n.=#[]{},\"'")


@dataclass
class _Frame:
    """An open inline array or table (TOML) or flow collection (YAML): its level, its
    key path, the index of its current item or its current key."""

    array: bool
    level: int
    path: Key
    index: int = 0
    key: str = ""
    #: YAML: the current item of this flow sequence is a single-pair mapping
    #: (``[a: 1]``), one level more
    pair: bool = False

    def child(self) -> Key:
        if self.array:
            return (*self.path, self.index, self.key) if self.pair else (*self.path, self.index)
        return (*self.path, self.key)

    def child_level(self) -> int:
        return self.level + (2 if self.pair else 1)


def _skip_toml_string(text: str, i: int) -> int:
    """The offset just after the string that starts at ``text[i]`` (a quote)."""
    q = text[i]
    n = len(text)
    if text.startswith(q * 3, i):
        j = i + 3
        while j < n:
            if q == '"' and text[j] == "\\":
                j += 2
                continue
            if text.startswith(q * 3, j):
                j += 3
                # up to two more quotes end the content (three quotes, then five, is "''")
                for _ in range(2):
                    if j < n and text[j] == q:
                        j += 1
                return j
            j += 1
        return n
    j = i + 1
    while j < n and text[j] != "\n":
        if q == '"' and text[j] == "\\":
            j += 2
            continue
        if text[j] == q:
            return j + 1
        j += 1
    return j


class _TomlScan:
    """Statements (``[header]``, ``[[header]]``, ``key = value``) and the values in them.

    Whatever this scanner does not recognise as a key it scans as a value, so that no
    bracket of a malformed line goes uncounted (the parser then reports the syntax)."""

    def __init__(self, text: str, limit: int) -> None:
        self.text = text
        self.n = len(text)
        self.limit = limit
        self.lines = _Lines(text)
        self.aot: dict[tuple[str, ...], int] = {}  # [[header]] paths: their last index

    def where(self, i: int, path: Key) -> Where:
        line, col = self.lines.at(i)
        return line, col, path

    def skip_blank(self, i: int, newlines: bool) -> int:
        t, n = self.text, self.n
        while i < n:
            c = t[i]
            if c in " \t\r" or (newlines and c == "\n"):
                i += 1
            elif c == "#":
                j = t.find("\n", i)
                i = n if j < 0 else j
            else:
                break
        return i

    def key(self, i: int) -> tuple[list[str], int]:
        """A dotted key's parts and the offset after it (at '=', or where it stops)."""
        t, n = self.text, self.n
        parts: list[str] = []
        while i < n:
            i = self.skip_blank(i, newlines=False)
            if i >= n:
                break
            c = t[i]
            if c in "\"'":
                j = _skip_toml_string(t, i)
                parts.append(t[i + 1 : j - 1])
                i = j
            elif c not in _TOML_BARE_STOP:
                j = i
                while j < n and t[j] not in _TOML_BARE_STOP:
                    j += 1
                parts.append(t[i:j])
                i = j
            else:
                break
            i = self.skip_blank(i, newlines=False)
            if i < n and t[i] == ".":
                i += 1
                continue
            break
        return parts, i

    def run(self) -> Where | None:
        t, n = self.text, self.n
        table: Key = ()
        level = 0  # the level of the current [table]
        i = 0
        while i < n:
            i = self.skip_blank(i, newlines=True)
            if i >= n:
                break
            start = i
            if t[i] == "[":
                aot = t.startswith("[[", i)
                parts, i = self.key(i + (2 if aot else 1))
                if len(parts) > self.limit:
                    return self.where(start, tuple(parts[: self.limit + 1]))
                if aot:
                    self.aot[tuple(parts)] = self.aot.get(tuple(parts), -1) + 1
                # every array of tables on the way adds its element table, its last one
                steps: list[str | int] = []
                for k, part in enumerate(parts):
                    steps.append(part)
                    index = self.aot.get(tuple(parts[: k + 1]))
                    if index is not None:
                        steps.append(index)
                path: Key = tuple(steps)
                depth = len(path)
                if depth > self.limit:
                    return self.where(start, path[: self.limit + 1])
                table, level = path, depth
                for _ in range(2 if aot else 1):
                    if i < n and t[i] == "]":
                        i += 1
                found, i = self.value(i, level, table)  # anything after the header
            else:
                parts, i = self.key(i)
                if parts and i < n and t[i] == "=":
                    held = level + len(parts) - 1  # dotted keys make tables
                    if held > self.limit:
                        return self.where(start, (*table, *parts)[: self.limit + 1])
                    found, i = self.value(i + 1, held, (*table, *parts))
                else:
                    found, i = self.value(i, level, table)
            if found is not None:
                return found
        return None

    def value(self, i: int, held: int, path: Key) -> tuple[Where | None, int]:
        """Scan one statement's value, held at level ``held`` under ``path``, and all
        that nests in it: (the first place beyond the limit or None, the offset after)."""
        t, n = self.text, self.n
        stack: list[_Frame] = []
        slot = (held, path)  # where the next value goes: its holder's level, its path
        expect_key = False
        while i < n:
            i = self.skip_blank(i, newlines=bool(stack))
            if i >= n:
                break
            c = t[i]
            if c == "\n":  # the end of the statement (newlines inside [] are skipped)
                return None, i
            if expect_key and stack:
                expect_key = False
                top = stack[-1]
                parts, j = self.key(i)
                if parts and j < n and t[j] == "=":
                    lvl = top.level + len(parts) - 1
                    if lvl > self.limit:
                        return self.where(i, (*top.path, *parts)[: self.limit + 1]), j
                    slot = (lvl, (*top.path, *parts))
                    i = j + 1
                    continue
                slot = (top.level, top.path)  # not a key: scan it as a value
            if c in "[{":
                lvl = slot[0] + 1
                if lvl > self.limit:
                    return self.where(i, slot[1]), i
                frame = _Frame(c == "[", lvl, slot[1])
                stack.append(frame)
                if frame.array:
                    slot = (lvl, frame.child())
                expect_key = not frame.array
                i += 1
                continue
            if c in "]}":
                if stack:
                    stack.pop()
                i += 1
            elif c == ",":
                if stack and stack[-1].array:
                    stack[-1].index += 1
                    slot = (stack[-1].level, stack[-1].child())
                elif stack:
                    expect_key = True
                i += 1
                continue
            elif c in "\"'":
                i = _skip_toml_string(t, i)
            else:  # a number, a boolean, a date: up to the next delimiter
                j = i + 1
                while j < n and t[j] not in ",[]{}#\n\"'":
                    j += 1
                i = j
            if not stack:
                return None, i
        return None, i


def toml_depth_problem(text: str, limit: int = MAX_DEPTH) -> Where | None:
    """Where a TOML text first nests deeper than ``limit`` levels, or None."""
    return _TomlScan(text, limit).run()


# --------------------------------------------------------------------------- YAML


@dataclass
class _Block:
    """An open block collection: the column of its keys or dashes, its current key or
    item index."""

    col: int
    seq: bool
    key: str | int


def _end_of_quote(t: str, i: int, q: str, end: int) -> int:
    """The offset after the quote ``q`` that closes a scalar, searching ``t[i:end]``; -1
    when the scalar goes on past ``end``."""
    while i < end:
        c = t[i]
        if q == '"' and c == "\\":
            i += 2
            continue
        if c == q:
            if q == "'" and i + 1 < end and t[i + 1] == "'":
                i += 2
                continue
            return i + 1
        i += 1
    return -1


def _skip_properties(t: str, pos: int, end: int) -> int:
    """Skip anchors (``&a``), tags (``!t``) and the spaces after them."""
    while pos < end and t[pos] in "&!":
        while pos < end and t[pos] not in " \t":
            pos += 1
        while pos < end and t[pos] in " \t":
            pos += 1
    return pos


def _yaml_key(t: str, pos: int, end: int) -> tuple[str | None, int]:
    """A block mapping key at ``pos`` (plain or quoted, then ':' and a space or the end
    of the line): (the key, the offset after the ':'), else (None, pos)."""
    if pos < end and t[pos] in "\"'":
        j = _end_of_quote(t, pos + 1, t[pos], end)
        if j < 0:
            return None, pos
        k = j
        while k < end and t[k] in " \t":
            k += 1
        if k < end and t[k] == ":" and (k + 1 >= end or t[k + 1] in " \t"):
            return t[pos + 1 : j - 1], k + 1
        return None, pos
    if pos < end and t[pos] in "[{|>&!*#%@`":
        return None, pos
    j = pos
    while j < end:
        if t[j] == ":" and (j + 1 >= end or t[j + 1] in " \t"):
            return t[pos:j].strip(), j + 1
        if t[j] == "#" and t[j - 1] in " \t":
            break
        j += 1
    return None, pos


class _YamlScan:
    """Lines of block collections (their indentation, dashes and keys) and the flow
    collections in them.

    Block scalars (``|``, ``>``) and quoted scalars that span lines are skipped; a plain
    scalar's continuation lines open nothing. Where this scanner is unsure it counts
    less, never more, so that no valid document is refused: the expanded document's
    depth is checked exactly after parsing (:func:`yaml_alias_problem`)."""

    def __init__(self, text: str, limit: int) -> None:
        self.text = text
        self.limit = limit
        self.lines = _Lines(text)
        self.blocks: list[_Block] = []

    def path(self) -> Key:
        return tuple(b.key for b in self.blocks)

    def push(self, block: _Block, pos: int) -> Where | None:
        self.blocks.append(block)
        if len(self.blocks) - 1 > self.limit:  # the document's own collection is level 0
            return (*self.lines.at(pos), self.path())
        return None

    def run(self) -> Where | None:
        t = self.text
        offset = 0
        text_indent: int | None = None  # lines indented more than this are a scalar's
        open_quote = ""  # the quote of a scalar that goes on past its line
        flow: list[_Frame] = []
        for raw in t.split("\n"):
            line_start = offset
            offset += len(raw) + 1
            line = raw.rstrip("\r")
            end = line_start + len(line)
            stripped = line.lstrip(" ")
            indent = len(line) - len(stripped)
            pos = line_start + indent
            if text_indent is not None:
                if not stripped or indent > text_indent:
                    continue
                text_indent = None
            if open_quote:
                j = _end_of_quote(t, pos, open_quote, end)
                if j < 0:
                    continue
                open_quote = ""
                if not flow:
                    continue
                pos = j
            if flow:
                found, open_quote = self.flow(flow, pos, end)
                if found is not None:
                    return found
                continue
            if not stripped or stripped.startswith("#"):
                continue
            if indent == 0 and line.startswith(("---", "...", "%")):
                self.blocks.clear()  # a new document (several are refused later)
                rest = line[3:].lstrip() if line.startswith("---") else ""
                if not rest or rest.startswith("#"):
                    continue
                pos = end - len(rest)
            col = pos - line_start
            while self.blocks and self.blocks[-1].col > col:
                self.blocks.pop()
            if not (t.startswith("-", pos) and (pos + 1 >= end or t[pos + 1] in " \t")):
                # a key at the column of a sequence's dashes ends that sequence
                while self.blocks and self.blocks[-1].col == col and self.blocks[-1].seq:
                    self.blocks.pop()
            while pos < end and t[pos] in "-?:" and (pos + 1 >= end or t[pos + 1] in " \t"):
                if t[pos] == "-":
                    top = self.blocks[-1] if self.blocks else None
                    if top is not None and top.col == col and top.seq:
                        top.key = int(top.key) + 1
                    else:
                        found = self.push(_Block(col, True, 0), pos)
                        if found is not None:
                            return found
                pos += 1
                while pos < end and t[pos] in " \t":
                    pos += 1
                col = pos - line_start
            pos = _skip_properties(t, pos, end)
            key, after = _yaml_key(t, pos, end)
            if key is not None:
                top = self.blocks[-1] if self.blocks else None
                if top is not None and top.col == col and not top.seq:
                    top.key = key
                else:
                    found = self.push(_Block(col, False, key), pos)
                    if found is not None:
                        return found
                pos = _skip_properties(t, after, end)
                while pos < end and t[pos] in " \t":
                    pos += 1
                pos = _skip_properties(t, pos, end)
            if pos >= end:
                continue
            c = t[pos]
            if c in "|>":
                text_indent = indent
            elif c in "[{":
                found, open_quote = self.flow(flow, pos, end)
                if found is not None:
                    return found
            elif c in "\"'":
                if _end_of_quote(t, pos + 1, c, end) < 0:
                    open_quote = c
            elif c != "#":
                # a plain scalar: more indented lines continue it (or are an error)
                text_indent = self.blocks[-1].col if self.blocks else -1
        return None

    def pair(self, frame: _Frame) -> bool:
        """Mark the current item of a flow sequence a single-pair mapping; True when that
        mapping is beyond the limit."""
        frame.pair = True
        return frame.level + 1 > self.limit

    def flow(self, stack: list[_Frame], pos: int, end: int) -> tuple[Where | None, str]:
        """Scan flow collections from ``pos`` to the end of its line; ``stack`` carries
        what stays open to the next line. Returns (the first place beyond the limit or
        None, the quote of a scalar left open at the end of the line or '')."""
        t = self.text
        at_node = True
        while pos < end:
            c = t[pos]
            if c in " \t\r":
                pos += 1
                continue
            if c == "#" and t[pos - 1] in " \t\n":
                return None, ""
            top = stack[-1] if stack else None
            if c in "[{":
                if top is not None:
                    level, here = top.child_level(), top.child()
                else:
                    level, here = len(self.blocks), self.path()
                if level > self.limit:
                    return (*self.lines.at(pos), here), ""
                stack.append(_Frame(c == "[", level, here))
                pos += 1
                at_node = True
                continue
            if c in "]}":
                if stack:
                    stack.pop()
                if not stack:
                    return None, ""
                pos += 1
                at_node = False
                continue
            if c == ",":
                if top is not None and top.array:
                    top.index += 1
                    top.pair = False
                pos += 1
                at_node = True
                continue
            if c in "\"'" and at_node:
                j = _end_of_quote(t, pos + 1, c, end)
                if j < 0:
                    return None, c
                k = j
                while k < end and t[k] in " \t":
                    k += 1
                if top is not None and k < end and t[k] == ":":
                    top.key = t[pos + 1 : j - 1]
                    if top.array and self.pair(top):
                        return (*self.lines.at(pos), top.child()), ""
                    j = k + 1
                    at_node = True
                else:
                    at_node = False
                pos = j
                continue
            # a plain scalar or key, up to a flow indicator, ': ' or a comment
            j = pos
            while j < end and t[j] not in ",[]{}":
                if t[j] == ":" and (j + 1 >= end or t[j + 1] in " \t,[]{}"):
                    break
                if t[j] == "#" and t[j - 1] in " \t":
                    break
                j += 1
            if j < end and t[j] == ":":
                if top is not None and j > pos:
                    top.key = t[pos:j].strip()
                    if top.array and self.pair(top):
                        return (*self.lines.at(pos), top.child()), ""
                j += 1
                at_node = True
            else:
                at_node = False
            pos = max(j, pos + 1)
        return None, ""


def yaml_depth_problem(text: str, limit: int = MAX_DEPTH) -> Where | None:
    """Where a YAML text first nests deeper than ``limit`` levels, or None."""
    return _YamlScan(text, limit).run()


# --------------------------------------------------------------------------- YAML aliases


@dataclass(frozen=True)
class AliasProblem:
    """Why a YAML document's aliases cannot be expanded, and where."""

    line: int
    col: int
    key: Key
    message: str


def _children(node: Any) -> Iterator[tuple[str | int, Any, tuple[int, int] | None]]:
    """(key, child, 1-based position or None) of a ruamel mapping or sequence: a
    mapping entry's position is its key's, a sequence item's its own — except that
    ruamel gives an alias item its anchor's position (see :func:`yaml_alias_problem`)."""
    lc = getattr(node, "lc", None)
    if isinstance(node, dict):
        for k in node:
            pos = None
            try:
                line, col = lc.key(k)  # type: ignore[union-attr]
                pos = (line + 1, col + 1)
            except (KeyError, TypeError, AttributeError):
                pass  # a merged key (<<) has no position of its own
            yield str(k), node[k], pos
    else:
        for i, x in enumerate(node):
            pos = None
            try:
                line, col = lc.item(i)  # type: ignore[union-attr]
                pos = (line + 1, col + 1)
            except (KeyError, TypeError, AttributeError, IndexError):
                pass
            yield i, x, pos


class _AliasFound(Exception):
    def __init__(self, problem: AliasProblem) -> None:
        self.problem = problem


def yaml_alias_problem(
    root: Any, max_added: int = MAX_ALIAS_VALUES, max_depth: int = MAX_DEPTH
) -> AliasProblem | None:
    """What is wrong with expanding the aliases of a document parsed by ruamel.yaml's
    round-trip loader, if anything: more than ``max_added`` values added, nesting
    deeper than ``max_depth``, or a cycle.

    The walk follows the document order, visiting each shared mapping or sequence
    once (its first use is its anchor, later ones are aliases): at each alias it adds
    the size the anchored node expands to, measured when that node was done.
    Recursion follows the text's nesting (checked by :func:`yaml_depth_problem`
    first), never an alias. A problem at an alias in a sequence is located at the
    sequence (ruamel positions such an item at its anchor, elsewhere in the file)."""
    done: dict[int, tuple[int, int]] = {}  # id → (values once expanded, levels below)
    open_: set[int] = set()
    added = 0

    def problem(where: tuple[int, int], key: Key, message: str) -> _AliasFound:
        return _AliasFound(AliasProblem(where[0], where[1], key, message))

    def visit(
        node: Any, level: int, where: tuple[int, int], at_alias: tuple[int, int], key: Key
    ) -> tuple[int, int]:
        nonlocal added
        if not isinstance(node, dict | list):
            return 1, 0
        ident = id(node)
        if ident in open_:
            raise problem(at_alias, key, "an alias refers to a node that contains it")
        if ident in done:
            size, below = done[ident]
            added += size
            if level + below > max_depth:
                raise problem(
                    at_alias, key, f"expanding the aliases nests more than {max_depth} levels deep"
                )
            if added > max_added:
                raise problem(
                    at_alias, key, f"expanding the aliases adds more than {max_added} values"
                )
            return size, below
        if level > max_depth:
            raise problem(where, key, f"nested more than {max_depth} levels deep")
        open_.add(ident)
        size, below = 1, 0
        in_sequence = isinstance(node, list)
        for k, child, pos in _children(node):
            here = pos or where
            s, b = visit(child, level + 1, here, where if in_sequence else here, (*key, k))
            size += s
            below = max(below, b + 1)
        open_.discard(ident)
        done[ident] = (size, below)
        return size, below

    try:
        visit(root, 0, (1, 1), (1, 1), ())
    except _AliasFound as exc:
        return exc.problem
    return None


__all__ = ["AliasProblem", "toml_depth_problem", "yaml_alias_problem", "yaml_depth_problem"]
