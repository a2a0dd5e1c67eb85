"""``tools/bench_sole_geometry.py``'s sole boxes and ``tools/bench_dart_step.py``'s
binning by contact count: TALOS standing in ``talos_stand.toml``'s initial state touches
the ground with many points of its foot meshes; with the boxes DART reports exactly the
four corners of each profile sole, where the profile puts them (the box's bottom face is
the sole's rectangle in the body's frame)."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def test_by_contacts_bins_times_by_contact_count(
    tool_script: Callable[[str], ModuleType],
) -> None:
    bench = tool_script("bench_dart_step")
    us = [1.0, 3.0, 2.0, 10.0, 30.0, 20.0, 100.0]
    contacts = [0, 9, 5, 10, 19, 12, 41]
    rows = bench._by_contacts(us, contacts)
    assert [r["contacts"] for r in rows] == ["0-9", "10-19", "40-49"]
    assert [r["substeps"] for r in rows] == [3, 3, 1]
    assert [r["median_us"] for r in rows] == [2.0, 20.0, 100.0]
    assert rows[0]["p10_us"] == pytest.approx(float(np.percentile([1.0, 3.0, 2.0], 10)))


def _contacts_per_body(sim, robot, program):  # type: ignore[no-untyped-def]
    sim.reset(program.initial_state)
    for _ in range(3):
        sim.world.step(False)
    found = sim.contacts()
    names = found.names
    per_body = Counter(names[i] for i in found.body)
    return per_body, found


def test_sole_boxes_touch_at_the_profile_soles_corners(
    tool_script: Callable[[str], ModuleType],
) -> None:
    geometry = tool_script("bench_sole_geometry")
    from lqpscen import api
    from lqpscen.control.run import compile_scenario, make_simulator

    scenario = api.validate(ROOT / "scenarios/talos_stand.toml")
    program = compile_scenario(scenario)
    robot = program.robot
    soles = robot.profile.soles
    mesh_sim = make_simulator(scenario, robot)
    try:
        mesh_counts, _ = _contacts_per_body(mesh_sim, robot, program)
    finally:
        mesh_sim.close()
    box_sim = make_simulator(scenario, robot)
    try:
        assert geometry._sole_boxes(box_sim, robot) == len(soles)
        box_counts, found = _contacts_per_body(box_sim, robot, program)
        skeleton = box_sim.robot_skeleton
        for body_name, sole in soles.items():
            # the mesh's flat bottom gives far more points than a box's four corners
            assert mesh_counts[body_name] > 8
            assert box_counts[body_name] == 4
            pose = skeleton.getBodyNode(body_name).getWorldTransform()
            rotation, origin = pose.rotation(), pose.translation()
            x, y, z = sole.offset
            corners = np.array(
                [
                    [x + sx * sole.length / 2, y + sy * sole.width / 2, z]
                    for sx in (-1, 1)
                    for sy in (-1, 1)
                ]
            )
            corners_world = corners @ rotation.T + origin
            body_index = found.names.index(body_name)
            points = found.points[found.body == body_index]
            # each reported point is a corner of the sole (to the contact's depth, < 1 mm)
            distance = np.linalg.norm(points[:, None, :] - corners_world[None], axis=2)
            assert distance.min(axis=1).max() < 1e-3
            assert sorted(distance.argmin(axis=1)) == [0, 1, 2, 3]
    finally:
        box_sim.close()
