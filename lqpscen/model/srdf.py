"""What lqpscen reads from a robot's SRDF: named joint configurations (``group_state``)
and the link pairs whose self-collision is disabled (``disable_collisions``)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from lqpscen.errors import ModelError


@dataclass(frozen=True)
class Srdf:
    """An SRDF file's ``states`` (name → joint → values; a 1-DoF joint has one value,
    the root joint of a floating base its 7 pose coordinates) and ``disabled_collisions``
    (link pairs, each sorted, with the reason the file gives)."""

    path: Path
    states: dict[str, dict[str, tuple[float, ...]]]
    disabled_collisions: tuple[tuple[str, str, str], ...]

    def posture(self, state: str, joints: tuple[str, ...] | list[str]) -> dict[str, float]:
        """The state's positions (rad) of the 1-DoF ``joints`` it names; raises
        ModelError for an unknown state, listing the valid ones."""
        if state not in self.states:
            from lqpscen.errors import unknown_name

            valid = ", ".join(self.states) or "none"
            raise ModelError(
                f"{unknown_name('SRDF state', state, self.states)} in {self.path.name}; "
                f"valid: {valid}"
            )
        known = set(joints)
        return {j: v[0] for j, v in self.states[state].items() if j in known and len(v) == 1}


def read_srdf(path: Path) -> Srdf:
    """Parse ``path``; raises ModelError when it cannot be read or a value is not a number."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ModelError(f"cannot read SRDF '{path}': {exc}") from exc
    states: dict[str, dict[str, tuple[float, ...]]] = {}
    for gs in root.iter("group_state"):
        name = gs.get("name", "")
        joints = states.setdefault(name, {})
        for j in gs.findall("joint"):
            try:
                joints[str(j.get("name"))] = tuple(float(x) for x in j.get("value", "").split())
            except ValueError as exc:
                raise ModelError(
                    f"SRDF '{path}': state '{name}', joint '{j.get('name')}': {exc}"
                ) from exc
    pairs = []
    for dc in root.iter("disable_collisions"):
        a, b = sorted((dc.get("link1", ""), dc.get("link2", "")))
        pairs.append((a, b, dc.get("reason", "")))
    return Srdf(Path(path), states, tuple(pairs))
