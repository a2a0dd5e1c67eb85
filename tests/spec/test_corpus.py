"""The invalid corpus (each case beside its exact expected text) and the valid corpus,
checked through the API and through the CLI."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from lqpscen.api import validate
from lqpscen.cli import main
from lqpscen.errors import SpecError

HERE = Path(__file__).parent
ROOT = HERE.parents[1]
INVALID = HERE / "invalid"
CASES = sorted(p.name for p in INVALID.iterdir() if p.suffix != ".expected")
VALID = sorted(
    [
        *(ROOT / "scenarios").glob("*.toml"),
        *(HERE / "valid").glob("*.toml"),
        *(HERE / "valid").glob("*.yaml"),
    ]
)


def expected(case: str) -> str:
    return (INVALID / f"{Path(case).stem}.expected").read_text(encoding="utf-8")


def test_corpus_is_large_and_mixed() -> None:
    assert len(CASES) >= 40
    assert sum(c.endswith(".yaml") for c in CASES) >= 10
    assert all((INVALID / f"{Path(c).stem}.expected").is_file() for c in CASES)


@pytest.mark.parametrize("case", CASES)
def test_invalid_case_api(case: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(INVALID)
    with pytest.raises(SpecError) as info:
        validate(case)
    assert str(info.value) + "\n" == expected(case)
    # Every diagnostic is located (line > 0) except for unreadable or empty files.
    for d in info.value.diagnostics:
        assert d.path == case
        assert d.line > 0 or d.line == d.col == 0


@pytest.mark.parametrize("case", CASES)
def test_invalid_case_cli(
    case: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(INVALID)
    assert main(["validate", case]) == 1
    out = capsys.readouterr().out
    assert out == expected(case)


@pytest.mark.parametrize("path", VALID, ids=lambda p: p.name)
def test_valid_corpus_api(path: Path) -> None:
    s = validate(path)
    assert s.source is not None
    assert s.source.text == path.read_text(encoding="utf-8")  # kept for provenance


def test_valid_corpus_cli(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", *map(str, VALID)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out == [f"{p}: ok" for p in VALID]


def test_cli_mixed_and_json(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import json

    monkeypatch.chdir(INVALID)
    good = str(ROOT / "scenarios" / "stand.toml")
    assert main(["validate", "--json", good, "unknown_frame.toml", "no_such_file.toml"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert [r["valid"] for r in report] == [True, False, False]
    err = report[1]["errors"][0]
    assert (err["line"], err["col"], err["key"]) == (18, 9, "tasks.reach.frame")
    assert err["message"].startswith("tasks.reach.frame: unknown frame 'l_hnd'")
    assert report[2]["errors"][0]["message"] == "file not found"


def test_cli_usage_and_unreadable(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    assert main(["validate"]) == 2  # no files: a usage error
    assert main(["validate", str(tmp_path)]) == 1  # a directory
    assert capsys.readouterr().out.strip() == f"{tmp_path}: is a directory, not a scenario file"
    locked = tmp_path / "locked.toml"
    locked.write_text("[scenario]\n")
    # Whether chmod 0 makes a file unreadable depends on the user (root reads it anyway):
    # the operating system's refusal to open it is stood in for, so every user checks
    # the message.
    import os

    real_open = os.open

    def refusing_open(path: Any, flags: int, *args: Any, **kwargs: Any) -> int:
        if os.fspath(path) == str(locked):
            raise PermissionError(13, "Permission denied", str(path))
        return real_open(path, flags, *args, **kwargs)

    monkeypatch.setattr(os, "open", refusing_open)
    assert main(["validate", str(locked)]) == 1
    assert capsys.readouterr().out.strip() == f"{locked}: permission denied"


def test_validate_imports_neither_dart_nor_rerun() -> None:
    import subprocess
    import sys

    code = (
        "import sys; from lqpscen.cli import main; "
        f"rc = main(['validate', {str(ROOT / 'scenarios' / 'stand.toml')!r}]); "
        "print(rc, 'dartpy' in sys.modules, 'rerun' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "0 False False"
