"""Semantic checks shared by task kinds (``TaskKind.check`` in :mod:`lqpscen.spec.kinds`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from lqpscen.spec.kinds import Checks
    from lqpscen.spec.source import Key


def point_force_contact(key: Key, contact: str, checks: Checks) -> None:
    """``contact`` (at ``key + ("contact",)``) names a contact of the scenario whose
    forces are point forces (``model = "points"``): the kinds addressing the QP's
    block ``f/<contact>`` point by point (``cop``, ``force``) need them — a contact
    modelled as one wrench has none."""
    if not checks.contact((*key, "contact"), contact):
        return
    model = getattr(checks.scenario.contacts[contact], "model", "points")
    if model != "points":
        checks.err(
            (*key, "contact"),
            f"contact '{contact}' is modelled as one wrench (model = '{model}'): this task "
            "addresses point forces (model = 'points')",
        )
