"""Eq. 8 with a held object whose free-flyer joins the model (paper §5.2): the
closure forces carry the box's weight into the robot's equation of motion."""

from __future__ import annotations

import numpy as np

from lqpscen.constraints import ClosureSpec, ClosureState, LoopClosure
from lqpscen.model import Robot
from lqpscen.model.objects import ObjectBody
from lqpscen.qp import Controller, ControllerSettings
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
    ctrl = Controller(robot, closures=[grasp], settings=ControllerSettings("weighted", dt=1e-3))
    posture = PostureTask("posture", robot, Fixed(robot.joint_positions(state).copy()), kp=10.0)
    levels = [[(posture.evaluate(robot, 0.0), 1.0)]]
    held = ctrl.solve(state, levels, closures={"grasp": ClosureState(active=True)})

    # eq. 1 over every row, the box's included, with the closure wrench
    J = LoopClosure(grasp).rows(robot).J
    f = held.closure_forces["grasp"]
    res = robot.M @ held.vdot + robot.h - robot.S.T @ held.tau - J.T @ f
    assert np.abs(res).max() < 1e-8 * (np.abs(robot.h).max() + np.abs(robot.S.T @ held.tau).max())
    rows = LoopClosure(grasp).rows(robot)
    np.testing.assert_allclose(rows.J @ held.vdot + rows.drift, 0.0, atol=1e-8)
    # at rest, the hand holds the box up: −f on the box is its weight
    np.testing.assert_allclose(-f[:3], [0.0, 0.0, MASS * 9.81], atol=0.05 * MASS * 9.81)

    # released, the box falls in the model and the arm no longer carries it
    free = ctrl.solve(state, levels, closures={"grasp": ClosureState(active=False)})
    assert not np.any(free.closure_forces["grasp"])
    # a closure left out of the mapping takes its spec's initial state: inactive
    default = ctrl.solve(state, levels)
    assert "closure/grasp" not in default.qps[0].blocks
    for key in ("P", "c", "A", "b", "G", "h_l", "h_u", "x_l", "x_u"):
        np.testing.assert_array_equal(getattr(default.qps[0], key), getattr(free.qps[0], key))
    box_v = robot.objects["box"].v
    assert free.vdot[box_v][:3] @ (hand.rotation.T @ [0, 0, -1.0]) > 9.0  # free fall, local axes
    i = robot.joint_index("l_shoulder_pitch")
    assert abs(held.tau[i] - free.tau[i]) > 0.5  # ≈ the box's weight times its lever arm
