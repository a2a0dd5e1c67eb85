"""``Controller.build``: the QPs of one step, named, saved and replayed in isolation."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from lqpscen.constraints import ClosureState, ContactState
from lqpscen.errors import CompileError, SolverError
from lqpscen.model import Robot
from lqpscen.qp import Controller, ControllerSettings
from lqpscen.solve import QP, Solver, SolverSettings


def test_build_save_and_replay_each_level(
    icub: Robot, scene_factory: Callable[..., Any], tmp_path: Path
) -> None:
    scene = scene_factory(icub, 11)
    r = icub
    terms = [t.evaluate(r, 0.5) for t in (scene.com, scene.chest, scene.hand, scene.posture)]
    levels = [[(terms[0], 1.0)], [(terms[1], 1.0), (terms[2], np.array([1.0, 2.0, 3.0]))]]
    levels.append([(terms[3], 1.0)])
    names = [["com"], ["chest", "hand"], ["posture"]]
    ctrl = Controller(
        icub, scene.contacts, settings=ControllerSettings(mode="hierarchical", dt=1e-3)
    )
    sol = ctrl.solve(scene.state, levels, names=names, meta={"time": 0.5})
    qps = ctrl.build(scene.state, levels, names=names, meta={"time": 0.5})
    assert [q.name for q in qps] == ["level 0", "level 1", "level 2"]
    assert qps[1].meta["tasks"] == [
        {"name": "chest", "rows": 3, "weight": 1.0},
        {"name": "hand", "rows": 3, "weight": [1.0, 2.0, 3.0]},
    ]
    assert qps[0].blocks["vdot"] == slice(0, icub.nv)
    assert set(qps[0].blocks) == {"vdot", "f/l_foot", "f/r_foot"}
    for k, qp in enumerate(qps):
        assert qp.meta["time"] == 0.5
        loaded = QP.load(qp.save(tmp_path / f"level{k}.npz"))
        x = Solver(SolverSettings(screening=False)).solve(loaded).x
        ref = Solver(SolverSettings(screening=False)).solve(qp).x
        np.testing.assert_array_equal(x, ref)
    np.testing.assert_allclose(Solver().solve(qps[-1]).x, sol.x, atol=1e-6 * np.abs(sol.x).max())


def test_bad_inputs_are_the_librarys_errors(icub: Robot, scene_factory: Callable[..., Any]) -> None:
    scene = scene_factory(icub)
    term = scene.com.evaluate(icub, 0.0)
    ctrl = Controller(icub, scene.contacts, settings=ControllerSettings("weighted", dt=1e-3))
    with pytest.raises(CompileError, match="weights must be finite"):
        ctrl.solve(scene.state, [[(term, -1.0)]])
    with pytest.raises(
        CompileError,
        match=r"unknown contact 'l_fot' \(did you mean 'l_foot' or 'r_foot'\?\); "
        r"valid contacts: l_foot, r_foot$",
    ):
        ctrl.solve(scene.state, [[(term, 1.0)]], {"l_fot": ContactState(active=False)})
    with pytest.raises(CompileError, match="unknown closure 'grasp'.*valid closures: none"):
        ctrl.solve(scene.state, [[(term, 1.0)]], closures={"grasp": ClosureState(active=True)})
    with pytest.raises(CompileError, match="contact 'l_foot': weight must be ≥ 0"):
        ctrl.solve(scene.state, [[(term, 1.0)]], {"l_foot": ContactState(True, float("nan"))})
    with pytest.raises(CompileError, match="valid modes"):
        ControllerSettings(mode="strict")  # type: ignore[arg-type]
    with pytest.raises(CompileError, match="horizon"):
        Controller(icub, scene.contacts, settings=ControllerSettings(horizon=1e-4, dt=1e-3))
    bad = term._replace(vdot_des=np.full(3, np.nan))
    with pytest.raises(SolverError) as info:
        ctrl.solve(scene.state, [[(bad, 1.0)]])
    assert info.value.status == "non_finite_input"
    assert isinstance(info.value.problem, QP)
