"""Simulators of one robot in one process share its parsed URDF: each gets a clone of
the parsed, pruned skeleton (lqpscen/sim/dartsim.py), which must be the same rigid-body
system as a fresh parse and independent of the other simulators' robots."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from lqpscen.model import Robot
from lqpscen.sim import DartSimulator, SimSettings, dartsim

NO_GROUND = SimSettings(ground=False)


def _counting_parse(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    calls: list[int] = []
    original = dartsim.dart.utils.DartLoader.parseSkeletonString

    def parse(self: Any, *args: Any) -> Any:
        calls.append(1)
        return original(self, *args)

    monkeypatch.setattr(dartsim.dart.utils.DartLoader, "parseSkeletonString", parse)
    return calls


def _sim(urdf: Path, icub: Robot) -> DartSimulator:
    return DartSimulator(urdf, floating_base=True, settings=NO_GROUND, joint_names=icub.joint_names)


def test_a_second_simulator_clones_the_parsed_robot(
    icub: Robot, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls = _counting_parse(monkeypatch)
    with _sim(icub.urdf_path, icub) as first:
        parsed_before = len(calls)  # 0 when an earlier test parsed it already
        with _sim(icub.urdf_path, icub) as second:
            assert len(calls) == parsed_before  # no second parse
            a, b = first.robot_skeleton, second.robot_skeleton
            assert a is not b
            assert a.getNumBodyNodes() == b.getNumBodyNodes() == 39
            rng = np.random.default_rng(3)
            q = rng.uniform(-0.5, 0.5, a.getNumDofs())
            a.setPositions(q)
            b.setPositions(q)
            # the same system to the last bit (a fresh parse's is checked against
            # Pinocchio's in test_dart_model.py)
            assert np.array_equal(a.getMassMatrix(), b.getMassMatrix())
            # independent: one simulator's robot changed leaves the other's as parsed
            body = a.getBodyNode("chest")
            mass = body.getMass()
            body.setMass(mass + 1.0)
            assert b.getBodyNode("chest").getMass() == mass


def test_another_urdf_is_parsed_again(
    icub: Robot, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls = _counting_parse(monkeypatch)
    root = ET.parse(icub.urdf_path).getroot()
    mass = next(link for link in root.iter("link") if link.get("name") == "chest").find(
        "inertial/mass"
    )
    assert mass is not None
    mass.set("value", repr(float(mass.get("value") or 0.0) + 1.0))
    copy = tmp_path / "model.urdf"
    copy.write_text(ET.tostring(root, encoding="unicode"))
    with _sim(icub.urdf_path, icub) as original:
        before = len(calls)  # the original parsed here or cached by an earlier test
        with _sim(copy, icub) as edited:
            assert len(calls) == before + 1  # the edited copy is parsed, not cloned
            assert edited.robot_mass == pytest.approx(original.robot_mass + 1.0, abs=1e-9)
