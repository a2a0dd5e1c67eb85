"""Seated on the chair of ``scenarios/walk.toml`` against DART, its first 0.3 s: the
thighs on the seat and the feet on the ground over-constrain the legs (their contact
rows are dependent, reduced by :mod:`lqpscen.qp.reduction`); every QP must still be
solved, the seat and the feet must carry the robot's weight in the simulator as the
controller asks (from the first step), and nothing may slide."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lqpscen.cli import main
from lqpscen.model import Robot
from lqpscen.trace.continuity import TORQUE_STEP_GOAL
from lqpscen.trace.reader import Trace

from .conftest import SCENARIOS  # type: ignore[import-not-found]

DURATION = 0.3  # s
CONTACTS = ("left_foot", "right_foot", "seat_left", "seat_right")


@pytest.fixture(scope="module")
def seated(tmp_path_factory: pytest.TempPathFactory) -> Trace:
    out = tmp_path_factory.mktemp("chair")
    args = ["run", str(SCENARIOS / "walk.toml"), "--out", str(out), "--quiet", "--no-recording"]
    assert main([*args, "--no-plots", "--duration", str(DURATION)]) == 0
    summary = json.loads((Path(out) / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["failure"] is None
    return Trace.load(out)


def test_every_qp_is_solved(seated: Trace) -> None:
    assert not np.any(seated.array("solver/status")[1:])


def test_the_seat_and_the_feet_carry_the_weight_as_the_controller_asks(seated: Trace) -> None:
    weight = Robot.icub().total_mass * 9.81
    sim = {c: seated.array(f"sim_force/{c}/z") for c in CONTACTS}
    qp = {c: seated.array(f"qp_force/{c}/z") for c in CONTACTS}
    late = seated.time > 0.05  # after DART has settled the placement
    total = sum(sim.values())
    assert np.median(total[late]) == pytest.approx(weight, rel=0.02)
    # each thigh carries a large share at first (the seat is unloaded over 1.2 s)
    for c in ("seat_left", "seat_right"):
        assert np.median(sim[c][late & (seated.time < 0.15)]) > 0.25 * weight
    # the simulator's forces are the controller's: medians within 5 % of the weight
    for c in CONTACTS:
        gap = np.abs(sim[c][late] - qp[c][late])
        assert np.nanmedian(gap) < 0.05 * weight, c


def test_every_support_carries_its_share_from_the_first_step(seated: Trace) -> None:
    """The seat and the soles start inside DART's contact set (scenarios/walk.toml's seat
    comment): from the first simulated step each carries the force the controller asked
    for at that step, so the torques start without a step (the continuity goal). A seat
    started above the thighs left it unloaded for 6 ms while the robot dropped onto it."""
    weight = Robot.icub().total_mass * 9.81
    first = slice(1, 26)  # rows 1-25: the first 50 ms (row 0 precedes any simulated step)
    for c in CONTACTS:
        sim = seated.array(f"sim_force/{c}/z")[first]
        qp = seated.array(f"qp_force/{c}/z")[first]
        assert np.max(np.abs(sim - qp)) < 0.02 * weight, c
    tau = np.stack([seated.array(col) for col in seated.columns if col.startswith("tau/")], axis=1)
    assert np.max(np.abs(np.diff(tau[:26], axis=0))) <= TORQUE_STEP_GOAL


def test_nothing_slides_on_the_seat(seated: Trace) -> None:
    for c in ("seat_left", "seat_right"):
        for axis in "xy":
            p = seated.array(f"contact/{c}/p0/{axis}")
            assert np.ptp(p) < 2e-3, (c, axis)
