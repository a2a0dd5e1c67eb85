"""The scenario tests see the documented default limits, whatever the environment sets."""

from __future__ import annotations

import pytest

from lqpscen.spec.limits import MAX_FILE_SIZE_ENV, MAX_STEPS_ENV, MIN_SIMULATION_DT_ENV


@pytest.fixture(autouse=True)
def _default_limits(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in (MAX_FILE_SIZE_ENV, MAX_STEPS_ENV, MIN_SIMULATION_DT_ENV):
        monkeypatch.delenv(name, raising=False)
