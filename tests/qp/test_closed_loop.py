"""A closed loop without simulator: the fixed-base iCub integrated with
Pinocchio's forward dynamics (ABA) driven by the QP's torques."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from lqpscen.model import Robot, State
from lqpscen.qp import Controller, ControllerSettings
from lqpscen.tasks import Fixed, FramePositionTask, PostureTask


def test_fixed_base_reach_with_forward_dynamics() -> None:
    robot = Robot.icub(floating_base=False)
    dt = 0.002
    settings = ControllerSettings(mode="weighted", dt=dt, horizon=0.1)
    ctrl = Controller(robot, settings=settings)
    state = robot.state_from_posture(
        {"l_shoulder_pitch": -0.4, "l_shoulder_roll": 0.4, "l_elbow": 0.8}
    )
    robot.update(state)
    start = robot.frame_pose("l_hand").translation.copy()
    # forward and up: the elbow must nearly straighten, close to its lower limit
    target = start + np.array([0.12, 0.02, 0.12])
    hand = FramePositionTask("hand", robot, Fixed(target), frame="l_hand", kp=60.0)
    posture = PostureTask("posture", robot, Fixed(robot.joint_positions(state).copy()), kp=4.0)
    lim = robot.limits
    data = robot.model.createData()
    q, v = state.q.copy(), state.v.copy()
    worst_margin = np.inf
    for _ in range(int(round(2.0 / dt))):
        st = State(q, v)
        robot.update(st)
        levels = [[(hand.evaluate(robot, 0.0), 1.0), (posture.evaluate(robot, 0.0), 1e-3)]]
        sol = ctrl.solve(st, levels)
        # ABA with the QP's torques is the plant; it must agree with the QP's v̇
        a = pin.aba(robot.model, data, q, v, sol.tau)
        np.testing.assert_allclose(a, sol.vdot, atol=1e-6 * max(1.0, np.abs(a).max()))
        v = v + a * dt
        q = pin.integrate(robot.model, q, v * dt)
        worst_margin = min(worst_margin, float(np.min(np.minimum(q - lim.q_min, lim.q_max - q))))
    robot.update(State(q, v))
    err = np.linalg.norm(robot.frame_pose("l_hand").translation - target)
    assert err < 1e-3, f"hand {err * 1e3:.2f} mm from its target after 2 s"
    assert worst_margin >= -1e-9, f"a joint left its limits by {-worst_margin:.2e} rad"
    assert np.abs(v).max() < 0.05  # and it has come to rest
