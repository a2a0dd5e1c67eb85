"""DART's ContactConstraint parameters set through ``lqpscen.sim.dart_contact``: each one
reads back what was set, ``reset`` restores DART's defaults, a simulator applies its
settings' allowance and constraint-force mixing, and bad names or values are refused."""

from __future__ import annotations

import pytest

from lqpscen.errors import SimulationError
from lqpscen.model import Robot
from lqpscen.sim import dart_contact
from lqpscen.sim.dartsim import DartSimulator
from lqpscen.sim.world import SimSettings

try:
    dart_contact.get_parameter("error_allowance")
    EXPORTED = True
except dart_contact.DartContactParameterError:  # another platform's dartpy build
    EXPORTED = False
needs_symbols = pytest.mark.skipif(
    not EXPORTED, reason="this dartpy build does not export ContactConstraint's setters"
)


def _restore(values: dict[str, float]) -> None:
    # the parameters are process-wide: leave them as this test found them (a simulator
    # built earlier in the session set the allowance)
    for name, value in values.items():
        dart_contact.set_parameter(name, value)


@needs_symbols
def test_each_parameter_reads_back_and_resets() -> None:
    before = {name: dart_contact.get_parameter(name) for name in dart_contact.PARAMETERS}
    try:
        for name in dart_contact.PARAMETERS:
            value = 3.0 * before[name] + 1e-4
            dart_contact.set_parameter(name, value)
            assert dart_contact.get_parameter(name) == value
        dart_contact.reset()
        # DART's own defaults
        assert {n: dart_contact.get_parameter(n) for n in dart_contact.PARAMETERS} == {
            "error_allowance": 0.0,
            "error_reduction": 0.01,
            "constraint_force_mixing": 1e-5,
        }
    finally:
        _restore(before)


@needs_symbols
def test_a_simulator_applies_its_allowance_and_force_mixing(icub: Robot) -> None:
    settings = SimSettings(ground=False, contact_error_allowance=2e-4, contact_force_mixing=3e-3)
    before = {name: dart_contact.get_parameter(name) for name in dart_contact.PARAMETERS}
    try:
        sim = DartSimulator(
            icub.urdf_path, floating_base=True, settings=settings, joint_names=icub.joint_names
        )
        sim.close()
        assert dart_contact.get_parameter("error_allowance") == 2e-4
        assert dart_contact.get_parameter("constraint_force_mixing") == 3e-3
    finally:
        _restore(before)


def test_unknown_parameter_and_negative_allowance_are_refused() -> None:
    with pytest.raises(SimulationError, match="error_allowance"):
        dart_contact.set_parameter("error_allowanse", 1e-4)
    with pytest.raises(SimulationError, match="contact_error_allowance"):
        SimSettings(contact_error_allowance=-1e-4)
    for cfm in (0.0, 0.2, float("nan")):
        with pytest.raises(SimulationError, match=r"contact_force_mixing must be within \[1e-09"):
            SimSettings(contact_force_mixing=cfm)


def test_a_build_without_the_setters_runs_with_dart_default_and_warns(
    icub: Robot, monkeypatch: pytest.MonkeyPatch
) -> None:
    def missing(name: str, value: float) -> None:
        raise dart_contact.DartContactParameterError(f"no {name} here")

    monkeypatch.setattr(dart_contact, "set_parameter", missing)
    settings = SimSettings(ground=False, contact_error_allowance=3e-4, contact_force_mixing=4e-3)
    with pytest.warns(RuntimeWarning) as warned:
        sim = DartSimulator(
            icub.urdf_path, floating_base=True, settings=settings, joint_names=icub.joint_names
        )
    sim.close()
    assert sorted(str(w.message) for w in warned) == [
        "simulation.contact_error_allowance not applied: no error_allowance here",
        "simulation.contact_force_mixing not applied: no constraint_force_mixing here",
    ]
