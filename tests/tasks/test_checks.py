"""The semantic checks shared by task kinds (lqpscen.tasks.checks)."""

from __future__ import annotations

from pathlib import Path

import pytest

from lqpscen.api import validate_text
from lqpscen.errors import SpecError

ROOT = Path(__file__).resolve().parents[2]


def test_cop_and_force_tasks_reject_a_contact_modelled_as_one_wrench() -> None:
    text = (ROOT / "scenarios" / "stand.toml").read_text()
    text += (
        '\n[tasks.cop]\nkind = "cop"\ncontact = "left_foot"\n'
        "position = { target = [0.0, 0.0, 0.0] }\n"
        '\n[tasks.press]\nkind = "force"\ncontact = "left_foot"\n'
        "force = { target = [0.0, 0.0, 100.0] }\n"
    )
    validate_text(text, "s.toml")  # the contact's points pass the check
    wrench = text.replace('body = "l_foot"', 'model = "wrench"\nbody = "l_foot"', 1)
    with pytest.raises(SpecError) as err:
        validate_text(wrench, "s.toml")
    lines = [x for x in str(err.value).splitlines() if "modelled as one wrench" in x]
    assert len(lines) == 2
    assert "tasks.cop.contact: contact 'left_foot'" in lines[0]
    assert "tasks.press.contact: contact 'left_foot'" in lines[1]
