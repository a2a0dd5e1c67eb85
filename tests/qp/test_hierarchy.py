"""Strict hierarchy (§4.2): a lower level cannot change a higher level's task
residuals, and weighted QPs with growing weight ratios converge to the cascade."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from lqpscen.model import Robot
from lqpscen.qp import Controller, ControllerSettings
from lqpscen.tasks import ComTask, Fixed, FramePositionTask


def conflicting(robot: Robot, scene: Any) -> dict[str, Any]:
    """Pairs of tasks that cannot both be met, so every level keeps a non-zero
    optimal residual that the levels below must not disturb."""
    com0 = robot.com()
    hand0 = robot.frame_pose("l_hand").translation
    return {
        "com_a": ComTask("com_a", robot, Fixed(com0 + [0.03, 0.0, -0.01]), kp=40.0),
        "com_b": ComTask("com_b", robot, Fixed(com0 + [-0.02, 0.01, 0.0]), kp=40.0),
        "hand_a": FramePositionTask(
            "hand_a", robot, Fixed(hand0 + [0.1, 0.0, 0.0]), frame="l_hand", kp=30.0
        ),
        "hand_b": FramePositionTask(
            "hand_b", robot, Fixed(hand0 + [0.0, 0.05, 0.1]), frame="l_hand", kp=30.0
        ),
        "chest": scene.chest,
        "posture": scene.posture,
    }


def residual(term: Any, vdot: np.ndarray) -> np.ndarray:
    return term.J @ vdot + term.drift - term.vdot_des


@pytest.mark.parametrize("seed", [0, 1])
def test_lower_level_leaves_higher_residuals_unchanged(
    icub: Robot, scene_factory: Callable[..., Any], seed: int
) -> None:
    scene = scene_factory(icub, seed)
    tasks = conflicting(icub, scene)
    terms = {k: t.evaluate(icub, 0.0) for k, t in tasks.items()}
    level0 = [(terms["com_a"], 1.0), (terms["com_b"], 2.0)]
    level1 = [(terms["hand_a"], 1.0), (terms["hand_b"], 1.0), (terms["chest"], 0.5)]
    level2 = [(terms["posture"], 1.0)]
    settings = ControllerSettings(mode="hierarchical", dt=1e-3)
    two = Controller(icub, scene.contacts, settings=settings).solve(scene.state, [level0, level1])
    three = Controller(icub, scene.contacts, settings=settings).solve(
        scene.state, [level0, level1, level2]
    )
    assert [r.status for r in three.levels] == ["solved"] * 3
    for name in ("com_a", "com_b", "hand_a", "hand_b", "chest"):
        r2 = residual(terms[name], two.vdot)
        r3 = residual(terms[name], three.vdot)
        assert np.linalg.norm(r2) > 1e-3 or name == "chest"  # the conflicts are real
        np.testing.assert_allclose(r3, r2, atol=1e-6 * max(1.0, np.abs(r2).max()))
    # the lowest level did change the motion (else the test proves nothing)
    assert np.abs(three.vdot - two.vdot).max() > 1e-2
    # each level's own optimal cost is what its successors keep
    assert three.levels[0].task_cost == pytest.approx(two.levels[0].task_cost, rel=1e-9)


def test_weighted_approaches_the_hierarchy(icub: Robot, scene_factory: Callable[..., Any]) -> None:
    scene = scene_factory(icub, 3)
    tasks = conflicting(icub, scene)
    terms = {k: t.evaluate(icub, 0.0) for k, t in tasks.items()}
    # level-0 tasks carry a large weight inside their level too, so that the
    # regularisation (present in every level) is negligible next to them in both modes
    big = 1e6
    top = [(terms["hand_a"], big), (terms["hand_b"], big)]
    bottom = [(terms["posture"], 1.0), (terms["com_a"], 1.0)]
    hier = Controller(
        icub, scene.contacts, settings=ControllerSettings(mode="hierarchical", dt=1e-3)
    ).solve(scene.state, [top, bottom])
    errors = []
    for ratio in (1e2, 1e4, 1e6):
        weighted = Controller(
            icub, scene.contacts, settings=ControllerSettings(mode="weighted", dt=1e-3)
        ).solve(scene.state, [[(t, w * ratio / big) for t, w in top] + bottom])
        errors.append(np.linalg.norm(weighted.vdot - hier.vdot) / np.linalg.norm(hier.vdot))
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 1e-3


def test_redundant_levels_and_screening_agree_with_piqp(
    icub: Robot, scene_factory: Callable[..., Any]
) -> None:
    """Level 0 fixes every joint acceleration (posture), so the hand of level 1
    is fully determined: its rows add nothing and must not break the cascade."""
    from lqpscen.solve import SolverSettings

    scene = scene_factory(icub, 9)
    terms = [t.evaluate(icub, 0.0) for t in (scene.posture, scene.hand, scene.chest)]
    levels = [[(terms[0], 1.0)], [(terms[1], 1.0)], [(terms[2], 1.0)]]
    out = {}
    for screening in (True, False):
        settings = ControllerSettings(
            mode="hierarchical", dt=1e-3, solver=SolverSettings(screening=screening)
        )
        sol = Controller(icub, scene.contacts, settings=settings).solve(scene.state, levels)
        assert [r.status for r in sol.levels] == ["solved"] * 3
        # level 2 gets no new equality rows from level 1 (redundant with level 0)
        assert sol.qps[2].n_eq == sol.qps[1].n_eq
        out[screening] = sol.vdot
    np.testing.assert_allclose(out[True], out[False], atol=1e-6 * np.abs(out[False]).max())
