"""The project's golden traces survive last-bit differences (README, "What a golden
failure means"; ``tools/golden_stability.py``).

Initial joint angles perturbed by 1e-12 rad — the size of the differences between
PIQP's AVX2 and AVX-512 builds — must still pass the stored golden trace. Before the
runs started their feet a hair inside the ground, exactly this failed: whether a foot
touched at the first step depended on the last bit.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[2]


def test_stand_golden_is_stable_under_a_1e12_perturbation(
    tool_script: Callable[[str], ModuleType],
) -> None:
    result = tool_script("golden_stability").perturbed_check(
        ROOT / "scenarios/stand.toml", ROOT / "tests/golden", 1e-12
    )
    assert result.passed, result.explain()
    worst = result.report.channels[0]
    assert worst.score < 1e-3  # far inside the tolerance, not at its edge
