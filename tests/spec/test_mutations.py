"""Property: a valid scenario mutated anywhere — a key misspelt, a number replaced by
text, the file truncated, random text — gives located SpecErrors, never a traceback."""

from __future__ import annotations

import re
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lqpscen.api import validate_text
from lqpscen.errors import SpecError

HERE = Path(__file__).parent
ROOT = HERE.parents[1]
SOURCES = {
    "box.toml": (ROOT / "scenarios" / "box.toml").read_text(),
    "walk.toml": (ROOT / "scenarios" / "walk.toml").read_text(),
    "features.toml": (HERE / "valid" / "features.toml").read_text(),
    "reach.yaml": (HERE / "valid" / "reach.yaml").read_text(),
}
KEY = re.compile(r"(?m)(?:^|[{,]\s*)([A-Za-z_][A-Za-z0-9_]*)\s*[=:]")
NUMBER = re.compile(r"(?<![\w.\"'])-?\d+(?:\.\d+)?(?:e-?\d+)?(?![\w.])")
SETTINGS = settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True
)


def check(text: str, name: str) -> None:
    """Validation either succeeds or raises SpecError whose diagnostics are all located."""
    fmt = "yaml" if name.endswith(".yaml") else "toml"
    try:
        validate_text(text, name, fmt)
    except SpecError as exc:
        assert exc.diagnostics, "a SpecError must carry at least one diagnostic"
        for d in exc.diagnostics:
            assert d.path == name
            assert d.line >= 1 or d.message == "empty scenario file", str(d)
            assert d.message


def misspell(word: str, i: int, how: int) -> str:
    i %= len(word)
    if how == 0:
        return word[:i] + word[i + 1 :] or "x"
    if how == 1:
        return word[:i] + word[i] + word[i:]
    return word[:i] + "q" + word[i + 1 :]


names = st.sampled_from(sorted(SOURCES))


@SETTINGS
@given(name=names, which=st.integers(0, 10_000), pos=st.integers(0, 100), how=st.integers(0, 2))
def test_misspelt_key(name: str, which: int, pos: int, how: int) -> None:
    text = SOURCES[name]
    matches = list(KEY.finditer(text))
    m = matches[which % len(matches)]
    start, end = m.span(1)
    mutated = text[:start] + misspell(m.group(1), pos, how) + text[end:]
    check(mutated, name)


@SETTINGS
@given(
    name=names,
    which=st.integers(0, 10_000),
    replacement=st.sampled_from(
        ['"fast"', "fast", "1.2.3", "[]", "{}", "true", '""', "-", "1e999"]
    ),
)
def test_number_replaced_by_text(name: str, which: int, replacement: str) -> None:
    text = SOURCES[name]
    matches = list(NUMBER.finditer(text))
    m = matches[which % len(matches)]
    check(text[: m.start()] + replacement + text[m.end() :], name)


@SETTINGS
@given(name=names, cut=st.floats(0.0, 1.0))
def test_truncated(name: str, cut: float) -> None:
    text = SOURCES[name]
    check(text[: int(len(text) * cut)], name)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(text=st.text(max_size=200), fmt=st.sampled_from(["x.toml", "x.yaml"]))
def test_random_text(text: str, fmt: str) -> None:
    check(text, fmt)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(
    name=names,
    at=st.integers(0, 10_000),
    junk=st.text(alphabet=st.characters(codec="utf-8"), min_size=1, max_size=8),
)
def test_random_insertion(name: str, at: int, junk: str) -> None:
    text = SOURCES[name]
    i = at % len(text)
    check(text[:i] + junk + text[i:], name)
