"""Runs with pushes against DART: stand_push survives its lateral push and the CoM comes
back, the trace records the push and the summary what it did, and two runs are
bit-identical. Short runs: the file costs a few seconds."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lqpscen import spec
from lqpscen.control.result import RunOptions
from lqpscen.control.run import run_scenario
from lqpscen.trace import columns as C
from lqpscen.trace.reader import Trace

from .conftest import SCENARIOS  # type: ignore[import-not-found]


def test_stand_push_survives_the_lateral_push(tmp_path: Path) -> None:
    sc = spec.load(SCENARIOS / "stand_push.toml")
    out = run_scenario(
        sc, tmp_path / "run", options=RunOptions(duration=1.6), recording=False, plots=False
    )
    assert out.result.status == "ok"
    trace = Trace.load(out.trace)
    dt = float(trace.time[1] - trace.time[0])
    fy = trace.array("push/lateral/force_y")
    on = (trace.time >= 1.0 - 1e-9) & (trace.time < 1.1 - 1e-9)
    np.testing.assert_array_equal(fy[on], 50.0)  # N, world, while it acts
    assert not fy[~on].any() and not trace.array("push/frontal/force_x").any()
    assert fy.sum() * dt == pytest.approx(5.0, abs=1e-12)  # N·s
    # the point is the base origin: the base/* columns of the same rows
    np.testing.assert_allclose(trace.array("push/lateral/point_z"), trace.array("base/z"))
    summary = json.loads(out.summary.read_text())
    lateral, frontal = summary["disturbances"]
    assert frontal == {**dict.fromkeys(frontal), "name": "frontal", "applied": False}
    assert lateral["applied"] and lateral["impulse"] == pytest.approx([0.0, 5.0, 0.0])
    # 5 N·s on 33 kg: Δċ ≈ 0.15 m/s; the CoM goes ≈ 8 mm left, the ZMP stays inside
    assert 0.004 < lateral["max_com_excursion"] < 0.015
    assert lateral["min_zmp_margin"] > 0.0
    assert lateral["recovered"] and lateral["recovery_time"] < 0.5


def test_two_pushed_runs_are_bit_identical(tmp_path: Path) -> None:
    sc = spec.load(SCENARIOS / "stand_push.toml")
    for ev, at in zip(sc.events, (0.1, 0.25), strict=True):  # both pushes within 0.4 s
        ev.at = at
    traces = []
    for name in ("a", "b"):
        out = run_scenario(
            sc, tmp_path / name, options=RunOptions(duration=0.4), recording=False, plots=False
        )
        assert out.result.status == "ok"
        traces.append(Trace.load(out.trace))
    a, b = traces
    assert a.columns == b.columns and a.array("push/frontal/force_x").any()
    for c in a.columns:
        if c not in C.TIMING_COLUMNS:
            np.testing.assert_array_equal(a.array(c), b.array(c), err_msg=c)


class _Recorder:
    """A simulator stand-in that knows DART's link names and keeps the pushes it gets."""

    def __init__(self, links: list[str]) -> None:
        self.link_names = links
        self.pushes: list[object] = []

    def push(self, wrench: object) -> None:
        self.pushes.append(wrench)


def test_a_push_on_a_frame_moves_to_its_link() -> None:
    """A push on a frame that is not a simulator link (``l_sole`` on ``l_foot``) reaches
    the simulator on the link, with its point and body-axes force and torque expressed in
    the link's frame: the same world point and vectors."""
    from lqpscen.compile.command import SimAction
    from lqpscen.control.loop import ControlLoop
    from lqpscen.control.run import compile_scenario
    from lqpscen.trace.writer import TraceWriter

    program = compile_scenario(spec.load(SCENARIOS / "stand_push.toml"))
    robot = program.robot
    links = [str(f.name) for f in robot.model.frames if f.name in ("l_foot", "r_foot", "root_link")]
    sim = _Recorder(links)
    loop = ControlLoop(program, sim, lambda cols: TraceWriter(cols, {}))  # type: ignore[arg-type]
    robot.update(program.initial_state)
    push = spec.models.Push(
        body="l_sole",
        force=[1.0, 2.0, 3.0],
        torque=[0.3, -0.2, 0.1],
        point=[0.02, -0.01, 0.005],
        frame="body",
        duration=0.1,
    )
    loop._execute(SimAction("push", "p", "l_sole", push=push, time=0.5))
    (w,) = sim.pushes
    assert w.link == "l_foot" and w.local and w.start == 0.5  # type: ignore[attr-defined]
    link, frame = robot.frame_pose("l_foot"), robot.frame_pose("l_sole")
    assert not np.allclose(link.translation, frame.translation)  # a real offset
    np.testing.assert_allclose(
        link.translation + link.rotation @ np.array(w.point),  # type: ignore[attr-defined]
        frame.translation + frame.rotation @ np.array(push.point),
        atol=1e-12,
    )
    for got, given in ((w.force, push.force), (w.torque, push.torque)):  # type: ignore[attr-defined]
        np.testing.assert_allclose(
            link.rotation @ np.array(got), frame.rotation @ np.array(given), atol=1e-12
        )
