"""DART's ContactConstraint parameters set through ``lqpscen.sim.dart_contact``: each one
reads back what was set, ``reset`` restores DART's defaults, a simulator applies its
settings' allowance, and bad names or values are refused."""

from __future__ import annotations

import pytest

from lqpscen.errors import SimulationError
from lqpscen.model import Robot
from lqpscen.sim import dart_contact
from lqpscen.sim.dartsim import DartSimulator
from lqpscen.sim.world import SimSettings


def test_each_parameter_reads_back_and_resets() -> None:
    defaults = {name: dart_contact.get_parameter(name) for name in dart_contact.PARAMETERS}
    try:
        for name in dart_contact.PARAMETERS:
            value = 3.0 * defaults[name] + 1e-4
            dart_contact.set_parameter(name, value)
            assert dart_contact.get_parameter(name) == value
    finally:
        dart_contact.reset()
    assert {n: dart_contact.get_parameter(n) for n in dart_contact.PARAMETERS} == defaults
    assert defaults["error_allowance"] == 0.0  # DART's own default


def test_a_simulator_applies_its_allowance(icub: Robot) -> None:
    settings = SimSettings(ground=False, contact_error_allowance=2e-4)
    try:
        sim = DartSimulator(
            icub.urdf_path, floating_base=True, settings=settings, joint_names=icub.joint_names
        )
        sim.close()
        assert dart_contact.get_parameter("error_allowance") == 2e-4
    finally:
        dart_contact.reset()


def test_unknown_parameter_and_negative_allowance_are_refused() -> None:
    with pytest.raises(SimulationError, match="error_allowance"):
        dart_contact.set_parameter("error_allowanse", 1e-4)
    with pytest.raises(SimulationError, match="contact_error_allowance"):
        SimSettings(contact_error_allowance=-1e-4)
