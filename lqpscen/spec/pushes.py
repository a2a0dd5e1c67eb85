"""The pushes of a scenario by name: the events' ``push`` actions
(:class:`lqpscen.spec.models.Push`), named once here for the checks, the compiler and
the trace (``push/<name>/*`` columns).

A push's name is its ``name``, or else its event's label (the event's ``name``, or
``event<i>`` for the i-th event of the file), with ``_<j>`` appended for the j-th push
of an event that holds several.
"""

from __future__ import annotations

from dataclasses import dataclass

from lqpscen.spec import models as m


def event_label(event: m.Event, index: int) -> str:
    """The label of the ``index``-th event of a scenario (trace and summary)."""
    return event.name or f"event{index}"


@dataclass(frozen=True)
class NamedPush:
    """A push with its resolved ``name``, its event's index and its own in the event."""

    name: str
    event: int
    index: int
    spec: m.Push


def scenario_pushes(scenario: m.Scenario) -> list[NamedPush]:
    """Every push of the scenario's events, in file order (names may repeat: the
    semantic checks report it)."""
    out: list[NamedPush] = []
    for i, ev in enumerate(scenario.events):
        pushes = ev.push or []
        label = event_label(ev, i)
        for j, p in enumerate(pushes):
            default = label if len(pushes) == 1 else f"{label}_{j}"
            out.append(NamedPush(p.name or default, i, j, p))
    return out
