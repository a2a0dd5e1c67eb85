"""Shared helpers for the control-loop tests: scenarios written to tmp dirs, runs."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"

#: A standing iCub, written small so failure cases can vary one thing at a time.
STAND = """
[scenario]
name = "{name}"
duration = {duration}

[robot]
model = "icub"
initial_posture = {{ l_hip_pitch = 0.3, r_hip_pitch = 0.3, l_knee = -0.55, r_knee = -0.55, l_ankle_pitch = -0.25, r_ankle_pitch = -0.25, l_shoulder_roll = 0.4, r_shoulder_roll = 0.4, l_elbow = 0.7, r_elbow = 0.7 }}
initial_base = {base}
{limits}

[controller]
mode = "hierarchical"
dt = 0.002
{controller}

{contacts}

[tasks.balance]
kind = "com"
axes = "xy"
stiffness = 50.0

[tasks.posture]
kind = "posture"
level = 1
weight = 0.1
stiffness = 10.0
"""

FEET = """
[contacts.left_foot]
body = "l_foot"

[contacts.right_foot]
body = "r_foot"
"""


def stand_text(
    name: str = "t",
    duration: float = 1.0,
    base: str = "{ rpy = [0.0, 0.0, 3.14159265] }",
    limits: str = "",
    contacts: str = FEET,
    controller: str = "",
) -> str:
    return STAND.format(
        name=name,
        duration=duration,
        base=base,
        limits=limits,
        contacts=contacts,
        controller=controller,
    )


@pytest.fixture
def write_scenario(tmp_path: Path):  # type: ignore[no-untyped-def]
    def write(text: str, name: str = "scenario.toml") -> Path:
        path = tmp_path / name
        path.write_text(text)
        return path

    return write
