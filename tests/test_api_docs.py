"""docs/api.md's example runs as written: its cells (the ``python`` blocks after an
``<!-- api-example -->`` marker), one after the other in a fresh process, from a
directory whose ``scenarios/`` is this repository's. The cells assert what they show."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MARKER = "<!-- api-example -->"


def cells() -> list[str]:
    text = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    return re.findall(re.escape(MARKER) + r"\s*```python\n(.*?)```", text, flags=re.S)


def test_the_api_guide_example_runs(tmp_path: Path) -> None:
    code = cells()
    assert len(code) == 4
    script = tmp_path / "example.py"
    script.write_text("\n".join(code), encoding="utf-8")
    (tmp_path / "scenarios").symlink_to(ROOT / "scenarios")
    proc = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=600
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout
    assert "did you mean 'balance'" in out and "within tolerance:" in out
    assert (tmp_path / "runs" / "api" / "sweep" / "results.parquet").exists()
