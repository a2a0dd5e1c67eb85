"""Hostile scenario files: every one is a clean, located error (``path:line:col: key:
message``, exit 1) in bounded time and memory — never a traceback, a crash or a hang
(README, "The scenario language", limits).

The cases that crashed or hung the interpreter before the limits existed (FIFOs,
devices, nesting thousands deep, the full alias bomb) run in a child process with a
timeout, so that a regression fails its test instead of taking the test session
down. Smaller versions of the nesting and number cases are in the corpus
(``tests/spec/invalid/``), each beside its exact expected text.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from lqpscen.api import validate, validate_text
from lqpscen.cli import main
from lqpscen.errors import SpecError
from lqpscen.spec.limits import (
    MAX_DEPTH,
    MAX_FILE_SIZE_ENV,
    MAX_STEPS_ENV,
    MIN_SIMULATION_DT_ENV,
    Limits,
)
from lqpscen.spec.nesting import toml_depth_problem, yaml_depth_problem

HERE = Path(__file__).parent
ROOT = HERE.parents[1]
SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))
STAND = ROOT / "scenarios" / "stand.toml"

#: Only stops a hung child; a slow host stays far inside it. Not a timing assertion.
CHILD_BOUND = 300.0  # s
#: Every test here: the same bound on the whole test, in process.
pytestmark = pytest.mark.timeout(600)

HEAD = '[scenario]\nname = "case"\nduration = 5.0\n\n'
TOO_DEEP = f"nested more than {MAX_DEPTH} levels deep"


def child(args: list[str], env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    """``lqpscen ARGS`` in a child process, its address space bounded where the OS allows
    (2 GiB more than the interpreter needs is ample for any of these cases)."""

    def bound_memory() -> None:
        try:
            import resource

            limit = 4 << 30
            resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
        except (ImportError, ValueError, OSError):
            pass

    return subprocess.run(
        [sys.executable, "-m", "lqpscen", *args],
        capture_output=True,
        text=True,
        timeout=CHILD_BOUND,
        env={**os.environ, **(env or {})},
        preexec_fn=bound_memory if os.name == "posix" else None,
        stdin=subprocess.DEVNULL,
    )


def clean_failure(proc: subprocess.CompletedProcess[str]) -> list[str]:
    """The stdout lines of a child that exited 1 by the book: no crash, no traceback."""
    assert proc.returncode == 1, (proc.returncode, proc.stdout[-2000:], proc.stderr[-2000:])
    assert "Traceback" not in proc.stderr, proc.stderr[-2000:]
    return proc.stdout.splitlines()


def key_of(path: tuple[str | int, ...]) -> str:
    from lqpscen.spec.source import dotted

    return dotted(path)


# --------------------------------------------------------------------------- what a file is


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this system")
def test_a_fifo_is_refused_without_being_opened_for_a_blocking_read(tmp_path: Path) -> None:
    fifo = tmp_path / "scenario.toml"
    os.mkfifo(fifo)
    lines = clean_failure(child(["validate", str(fifo)]))
    assert lines == [f"{fifo}: is a FIFO (named pipe), not a scenario file"]


@pytest.mark.parametrize("device", [os.devnull, "/dev/zero"])
def test_a_device_is_refused_without_being_read(device: str) -> None:
    if not Path(device).exists():
        pytest.skip(f"no {device} on this system")
    lines = clean_failure(child(["validate", device]))
    assert lines == [f"{device}: is a character device, not a scenario file"]


def test_a_file_over_the_size_cap_is_refused_before_it_is_read(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cap = Limits().max_file_size
    big = tmp_path / "big.toml"
    big.write_text(HEAD + "#" * (cap - len(HEAD) - 1) + "\n\n", encoding="utf-8")  # cap + 1 bytes
    assert big.stat().st_size == cap + 1
    assert main(["validate", str(big)]) == 1
    assert capsys.readouterr().out == (
        f"{big}: file too large: {cap + 1} bytes, more than the limit of {cap} bytes "
        f"(set {MAX_FILE_SIZE_ENV} to raise it)\n"
    )
    # exactly at the cap it is read (and is a valid, if odd, scenario)
    big.write_text(HEAD + "#" * (cap - len(HEAD) - 1) + "\n", encoding="utf-8")
    assert validate(big).scenario.name == "case"


def test_the_size_cap_follows_its_environment_variable(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    size = STAND.stat().st_size
    monkeypatch.setenv(MAX_FILE_SIZE_ENV, str(size - 1))
    assert main(["validate", str(STAND)]) == 1
    assert capsys.readouterr().out == (
        f"{STAND}: file too large: {size} bytes, more than the limit of {size - 1} bytes "
        f"(set {MAX_FILE_SIZE_ENV} to raise it)\n"
    )
    monkeypatch.setenv(MAX_FILE_SIZE_ENV, str(size))
    assert main(["validate", str(STAND)]) == 0


@pytest.mark.parametrize(
    ("name", "value", "expected"),
    [
        (MAX_FILE_SIZE_ENV, "1MB", "a whole number of bytes >= 1"),
        (MAX_FILE_SIZE_ENV, "0", "a whole number of bytes >= 1"),
        (MAX_STEPS_ENV, "-5", "a whole number of steps >= 1"),
        (MAX_STEPS_ENV, "1e6", "a whole number of steps >= 1"),
        (MIN_SIMULATION_DT_ENV, "nan", "a number of seconds in (0, 0.1]"),
        (MIN_SIMULATION_DT_ENV, "0", "a number of seconds in (0, 0.1]"),
        (MIN_SIMULATION_DT_ENV, "inf", "a number of seconds in (0, 0.1]"),
    ],
)
def test_a_bad_limit_variable_is_a_usage_error(
    name: str,
    value: str,
    expected: str,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.setenv(name, value)
    assert main(["validate", str(STAND)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == f"error: {name}={value!r}: expected {expected}\n"


# --------------------------------------------------------------------------- nesting


def _deep_cases(n: int) -> Iterator[tuple[str, str, str, int, int, tuple[str | int, ...]]]:
    """(id, file name, text, line, col, key) of documents nested ``n`` deep, with where
    the level beyond :data:`MAX_DEPTH` starts (the document itself is level 0)."""
    over = MAX_DEPTH + 1
    yield (
        "toml-arrays",
        "arrays.toml",
        "x = " + "[" * n + "]" * n + "\n" + HEAD,
        1,
        len("x = ") + over,
        ("x", *[0] * (over - 1)),
    )
    yield (
        "toml-inline-tables",
        "tables.toml",
        "x = " + "{ a = " * n + "1" + " }" * n + "\n" + HEAD,
        1,
        len("x = ") + len("{ a = ") * (over - 1) + 1,
        ("x", *["a"] * (over - 1)),
    )
    yield (
        "toml-dotted-key",
        "dotted.toml",
        ".".join(["k"] * n) + " = 1\n" + HEAD,
        1,
        1,
        ("k",) * over,
    )
    yield (
        "toml-header",
        "header.toml",
        HEAD + "[" + ".".join(["k"] * n) + "]\n",
        HEAD.count("\n") + 1,
        1,
        ("k",) * over,
    )
    yield (
        "yaml-flow",
        "flow.yaml",
        "x: " + "[" * n + "]" * n + "\n",
        1,
        len("x: ") + over,
        ("x", *[0] * (over - 1)),
    )
    m = min(n, 1000)  # indentation grows the file quadratically: 1000 levels are 1 MB
    yield (
        "yaml-block",
        "block.yaml",
        "".join("  " * i + "k:\n" for i in range(m)) + "  " * m + "1\n",
        over + 1,
        2 * over + 1,
        ("k",) * (over + 1),
    )


DEEP = list(_deep_cases(2000))


@pytest.mark.parametrize(
    ("name", "text", "line", "col", "key"),
    [c[1:] for c in DEEP],
    ids=[c[0] for c in DEEP],
)
def test_nesting_thousands_deep_is_located_before_any_parser_sees_it(
    tmp_path: Path, name: str, text: str, line: int, col: int, key: tuple[str | int, ...]
) -> None:
    """toml-rs crashed the interpreter ~2000 deep; ruamel.yaml took seconds to minutes."""
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    lines = clean_failure(child(["validate", str(path)]))
    assert lines == [f"{path}:{line}:{col}: {key_of(key)}: {TOO_DEEP}"]


def test_nesting_a_hundred_thousand_deep_is_as_quick(tmp_path: Path) -> None:
    n = 100_000
    for case_id, name, text, line, col, key in _deep_cases(n):
        path = tmp_path / name
        path.write_text(text, encoding="utf-8")
        if path.stat().st_size > Limits().max_file_size:
            continue  # the size cap answers first (its own test)
        with pytest.raises(SpecError) as info:
            validate(path)
        d = info.value.diagnostics
        assert [(d[0].line, d[0].col, d[0].key)] == [(line, col, key_of(key))], case_id


def test_nesting_up_to_the_limit_is_fine() -> None:
    ok = "x = " + "[" * MAX_DEPTH + "]" * MAX_DEPTH + "\n"
    assert toml_depth_problem(ok) is None
    assert toml_depth_problem("x = " + "[" * (MAX_DEPTH + 1) + "]" * (MAX_DEPTH + 1)) is not None
    ok_yaml = "x: " + "[" * MAX_DEPTH + "]" * MAX_DEPTH + "\n"
    assert yaml_depth_problem(ok_yaml) is None


@pytest.mark.parametrize(
    "text",
    [
        # brackets, braces and dots inside strings and comments nest nothing
        'a = "[[[[{{{{.x.y.z"  # [[[[[[\n' * 3,
        "a = '''\n" + "[" * 200 + "\n'''\n",
        'a = """\n' + "{" * 200 + '\\"""\n"""\n',
        "# " + "[" * 200 + "\n" + 'b."c.d.e".f = 1\n',
    ],
)
def test_toml_strings_and_comments_are_not_nesting(text: str) -> None:
    assert toml_depth_problem(text, limit=4) is None


@pytest.mark.parametrize(
    "text",
    [
        "a: '[[[[{{{{'  # [[[[[[\n" * 3,
        "a: |\n" + "".join("  " * (i + 1) + "- x:\n" for i in range(100)),
        "a: plain text\n" + "".join("  " * (i + 1) + "- and more\n" for i in range(100)),
        'a: "quoted\n' + "  [[[[[[[[ still quoted\n" * 3 + '  "\n',
        "a: it's [not] {nested}\n",
    ],
)
def test_yaml_scalars_and_comments_are_not_nesting(text: str) -> None:
    assert yaml_depth_problem(text, limit=2) is None


# --------------------------------------------------------------------------- YAML aliases


def _alias_bomb(levels: int) -> str:
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for k in range(1, levels):
        lines.append(f"a{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * 9) + "]")
    return "scenario: {name: case, duration: 5.0}\nx-bomb:\n" + "".join(f"  {ln}\n" for ln in lines)


def test_the_full_alias_bomb_is_refused_at_the_alias_that_crosses_the_limit(
    tmp_path: Path,
) -> None:
    """Nine levels expand to 9⁹ values: 99 s and 6 GB before a MemoryError, formerly."""
    path = tmp_path / "bomb.yaml"
    path.write_text(_alias_bomb(9), encoding="utf-8")
    lines = clean_failure(child(["validate", str(path)]))
    # the aliases of a1..a4 add 74 718 values, the first *a4 of a5 66 430 more: located
    # at a5 (ruamel gives an alias in a sequence its anchor's position)
    assert lines == [
        f"{path}:8:3: x-bomb.a5[0]: expanding the aliases adds more than 100000 values"
    ]


def test_a_few_aliases_are_fine() -> None:
    text = (
        "scenario: {name: case, duration: 5.0}\n"
        "contacts:\n"
        "  left_foot: &foot {body: l_foot, friction: 0.7}\n"
        "  right_foot: {<<: *foot, body: r_foot}\n"
        "tasks:\n"
        "  balance: {kind: com, axes: xy}\n"
    )
    s = validate_text(text, "aliases.yaml", "yaml")
    assert s.contacts["right_foot"].friction == 0.7


# --------------------------------------------------------------------------- numbers


def _located(text: str, name: str = "case.toml", fmt: str = "toml") -> list[str]:
    with pytest.raises(SpecError) as info:
        validate_text(text, name, fmt)  # type: ignore[arg-type]
    return [str(d) for d in info.value.diagnostics]


FEET = '[contacts.left_foot]\nbody = "l_foot"\n\n[contacts.right_foot]\nbody = "r_foot"\n\n'
BALANCE = '[tasks.balance]\nkind = "com"\naxes = "xy"\n'


def test_lists_that_size_work_are_bounded() -> None:
    points = ", ".join(["[0.0, 0.0, 0.0]"] * 65)
    text = HEAD + f'[contacts.left_foot]\nbody = "l_foot"\npoints = [{points}]\n\n' + BALANCE
    assert _located(text) == [
        "case.toml:7:10: contacts.left_foot.points: expected at most 64 items, got 65"
    ]
    waypoints = ", ".join(f"{{ time = {i * 1e-4:.4f}, value = 0.1 }}" for i in range(10_001))
    text = (
        HEAD
        + FEET
        + f'[tasks.knee]\nkind = "joint"\njoint = "l_knee"\nposition = {{ waypoints = [{waypoints}] }}\n'
    )
    assert _located(text) == [
        "case.toml:14:26: tasks.knee.position.waypoints: expected at most 10000 items, got 10001"
    ]
    steps = ", ".join(['{ foot = "left", position = [0.1, 0.05] }'] * 1001)
    text = HEAD + FEET + BALANCE + f'\n[tasks.walk]\nkind = "walk"\nfootsteps = [{steps}]\n'
    assert _located(text) == [
        "case.toml:17:13: tasks.walk.footsteps: expected at most 1000 items, got 1001"
    ]


def test_levels_are_bounded_wherever_they_are_given() -> None:
    text = (
        HEAD
        + FEET
        + BALANCE
        + "level = 64\n\n[[events]]\nat = 1.0\nset_level = { balance = 99999999999 }\n"
    )
    assert _located(text) == [
        "case.toml:14:9: tasks.balance.level: must be <= 63, got 64",
        "case.toml:18:25: events[0].set_level.balance: must be <= 63, got 99999999999",
    ]


def test_the_step_budget_and_the_smallest_step_follow_their_variables(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    fine = HEAD.replace("5.0", "0.5") + "[controller]\ndt = 0.0001\n\n[simulation]\ndt = 5e-6\n\n"
    text = fine + FEET + BALANCE
    assert _located(text) == [
        "case.toml:9:6: simulation.dt: simulation step 5e-06 s is below the smallest allowed, "
        f"1e-05 s (set {MIN_SIMULATION_DT_ENV} to lower it)"
    ]
    monkeypatch.setenv(MIN_SIMULATION_DT_ENV, "1e-6")
    assert validate_text(text, "case.toml").simulation.dt == 5e-6  # 10⁵ steps: in budget
    monkeypatch.setenv(MAX_STEPS_ENV, "1000")
    assert _located(text) == [
        "case.toml:3:12: scenario.duration: 0.5 s at simulation.dt = 5e-06 s is 1e+05 "
        f"simulation steps, more than the budget of 1000 (set {MAX_STEPS_ENV} to raise it)"
    ]


EDGES = ("nan", "inf", "-inf", "1e308", "-1e308", "1e-320", "-1", "99999999999")
NUMBER = re.compile(r"(?<![\w.\"'-])-?\d+(?:\.\d+)?(?:e-?\d+)?(?![\w.\"'])")


@pytest.mark.parametrize(
    "source",
    [*SCENARIOS, HERE / "valid" / "features.toml", HERE / "valid" / "footsteps.toml"],
    ids=lambda p: p.name,
)
def test_every_number_of_a_valid_scenario_at_every_edge(source: Path) -> None:
    """Each number replaced by NaN, ±inf, ±1e308, a subnormal, -1 and a huge integer:
    the scenario stays valid or gets located errors, never an exception; a non-finite
    number is always an error on its own line."""
    text = source.read_text(encoding="utf-8")
    # numbers in values only (not in comments or strings)
    spans = [
        m.span()
        for m in NUMBER.finditer(text)
        if "#" not in text[text.rfind("\n", 0, m.start()) + 1 : m.start()]
        and text[text.rfind("\n", 0, m.start()) + 1 : m.start()].count('"') % 2 == 0
    ]
    assert spans
    for start, end in spans:
        line = text.count("\n", 0, start) + 1
        for edge in EDGES:
            mutated = text[:start] + edge + text[end:]
            try:
                validate_text(mutated, source.name)
            except SpecError as exc:
                assert exc.diagnostics
                for d in exc.diagnostics:
                    assert d.path == source.name and d.line >= 1, str(d)
                if edge in ("nan", "inf", "-inf"):
                    assert any(d.line == line for d in exc.diagnostics), (edge, line, str(exc))
            else:
                assert edge not in ("nan", "inf", "-inf"), (edge, line)


def test_bundled_scenarios_are_far_inside_the_limits() -> None:
    """What :mod:`lqpscen.spec.limits` claims: each resource bound is at least a hundred
    times what the bundled scenarios need, the depth ten times."""
    lim = Limits()
    for path in SCENARIOS:
        s = validate(path)
        assert path.stat().st_size * 100 <= lim.max_file_size, path.name
        assert s.scenario.duration / s.simulation.dt * 100 <= lim.max_steps * 1.0001, path.name
        assert s.simulation.dt >= lim.min_simulation_dt * 100, path.name
        assert toml_depth_problem(path.read_text(encoding="utf-8"), MAX_DEPTH // 10) is None
