"""Eq. 8 with a held object whose free-flyer joins the model (paper §5.2): the
closure forces carry the box's weight into the robot's equation of motion."""

from __future__ import annotations

import numpy as np

from lqpscen.constraints import ClosureSpec
from lqpscen.model import Robot
from lqpscen.model.objects import ObjectBody
from lqpscen.qp import Controller
from lqpscen.tasks import Fixed, PostureTask

POSTURE = {"l_shoulder_pitch": -0.6, "l_shoulder_roll": 0.3, "l_elbow": 1.0}
MASS = 3.0


def test_weld_to_a_free_box_carries_its_weight() -> None:
    bare = Robot.icub(floating_base=False)
    state = bare.state_from_posture(POSTURE)
    bare.update(state)
    hand = bare.frame_pose("l_hand")
    handle = np.array([0.0, 0.0, 0.05])
    box = ObjectBody(
        "box",
        MASS,
        np.diag([0.02, 0.02, 0.02]),
        points={"handle": handle},
        position=hand.translation - hand.rotation @ handle,
        rotation=hand.rotation,
    )
    robot = Robot.icub(floating_base=False, objects=[box])
    assert robot.nv == bare.nv + 6
    state = robot.state_from_posture(POSTURE)
    robot.update(state)
    np.testing.assert_allclose(
        robot.frame_pose("box.handle").translation, hand.translation, atol=1e-12
    )
    grasp = ClosureSpec("grasp", "l_hand", "box.handle", dofs=6)
    ctrl = Controller(robot, closures=[grasp])
    posture = PostureTask("posture", robot, Fixed(robot.joint_positions(state).copy()), kp=10.0)
    levels = [[(posture.evaluate(robot, 0.0), 1.0)]]
    held = ctrl.solve(state, levels)

    # eq. 1 over every row, the box's included, with the closure wrench
    J = ctrl._closure_models["grasp"].rows(robot).J
    f = held.closure_forces["grasp"]
    res = robot.M @ held.vdot + robot.h - robot.S.T @ held.tau - J.T @ f
    assert np.abs(res).max() < 1e-8 * (np.abs(robot.h).max() + np.abs(robot.S.T @ held.tau).max())
    rows = ctrl._closure_models["grasp"].rows(robot)
    np.testing.assert_allclose(rows.J @ held.vdot + rows.drift, 0.0, atol=1e-8)
    # at rest, the hand holds the box up: −f on the box is its weight
    np.testing.assert_allclose(-f[:3], [0.0, 0.0, MASS * 9.81], atol=0.05 * MASS * 9.81)

    # released, the box falls in the model and the arm no longer carries it
    ctrl.set_closure("grasp", active=False)
    free = ctrl.solve(state, levels)
    box_v = robot.objects["box"].v
    assert free.vdot[box_v][:3] @ (hand.rotation.T @ [0, 0, -1.0]) > 9.0  # free fall, local axes
    i = robot.joint_index("l_shoulder_pitch")
    assert abs(held.tau[i] - free.tau[i]) > 0.5  # ≈ the box's weight times its lever arm
