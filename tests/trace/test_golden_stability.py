"""The project's golden traces survive last-bit differences (README, "What a golden
failure means"; ``tools/golden_stability.py``).

Initial joint angles perturbed by 1e-12 rad — the size of the differences between
PIQP's AVX2 and AVX-512 builds — must still pass the stored golden trace. Before the
runs started their feet a hair inside the ground, exactly this failed: whether a foot
touched at the first step depended on the last bit.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _tool():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location(
        "golden_stability", ROOT / "tools/golden_stability.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_stand_golden_is_stable_under_a_1e12_perturbation() -> None:
    result = _tool().perturbed_check(ROOT / "scenarios/stand.toml", ROOT / "tests/golden", 1e-12)
    assert result.passed, result.explain()
    worst = result.report.channels[0]
    assert worst.score < 1e-3  # far inside the tolerance, not at its edge
