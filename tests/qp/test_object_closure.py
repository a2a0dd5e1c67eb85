"""A held object in the controller (paper §5.2): the iCub standing with a 3 kg box welded
(or pinned) to both hands by loop closures (eq. 8) between the wrists and the box's
handle frames, the box being a free-flyer of the controller's model.

Checked against the equations themselves: eq. 1 over every row of the extended model
(robot and box), the closure accelerations, the box's own Newton–Euler equation (the
closure forces are what holds it), and that an object nobody holds leaves the robot's
solution exactly as without it."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.constraints import ClosureSpec, LoopClosure
from lqpscen.constraints.contacts import ContactSpec
from lqpscen.model import Robot, State
from lqpscen.model.objects import ObjectBody
from lqpscen.qp import Controller, ControllerSettings, Solution
from lqpscen.sim.world import Box
from lqpscen.tasks import ComTask, Fixed, FixedRotation, FrameOrientationTask, PostureTask

MASS = 3.0
G = 9.81
POSTURE = {
    "l_hip_pitch": 0.3,
    "r_hip_pitch": 0.3,
    "l_knee": -0.55,
    "r_knee": -0.55,
    "l_ankle_pitch": -0.25,
    "r_ankle_pitch": -0.25,
    "l_shoulder_pitch": -0.6,
    "r_shoulder_pitch": -0.6,
    "l_shoulder_roll": 0.3,
    "r_shoulder_roll": 0.3,
    "l_elbow": 0.9,
    "r_elbow": 0.9,
}


def _box_robot() -> tuple[Robot, State]:
    """The iCub with a box whose handles are exactly at the wrists of the standing posture."""
    plain = Robot.icub()
    state = plain.standing_state(POSTURE)
    plain.update(state)
    left = plain.frame_pose("l_hand").translation
    right = plain.frame_pose("r_hand").translation
    centre = 0.5 * (left + right) - np.array([0.0, 0.0, 0.05])
    body = ObjectBody(
        "box",
        MASS,
        Box(size=(0.12, 0.14, 0.12)).inertia(MASS),  # type: ignore[arg-type]
        points={"left_handle": left - centre, "right_handle": right - centre},
        position=centre,
    )
    return Robot.icub(objects=[body]), state


@pytest.fixture(scope="module")
def scene() -> tuple[Robot, State]:
    return _box_robot()


def _controller(robot: Robot, dofs: int, held: bool, mode: str = "weighted") -> Controller:
    contacts = []
    for name, body in (("left_foot", "l_foot"), ("right_foot", "r_foot")):
        cps = robot.contact_points(body)
        contacts.append(ContactSpec(name=name, frame=cps.frame, points=cps.points, friction=0.8))
    closures = [
        ClosureSpec(f"{hand}-box.{side}", hand, f"box.{side}", dofs=dofs, active=held)
        for hand, side in (("l_hand", "left_handle"), ("r_hand", "right_handle"))
    ]
    return Controller(
        robot,
        contacts,
        closures,
        settings=ControllerSettings(mode=mode, dt=1e-3),  # type: ignore[arg-type]
    )


def _levels(robot: Robot) -> list[list[tuple[object, float]]]:
    robot_q = robot.q[: robot.nq_robot]
    posture = PostureTask("posture", robot, Fixed(robot_q[7:].copy()), kp=10.0)
    com = ComTask("com", robot, Fixed(robot.com()), kp=50.0)
    chest = FrameOrientationTask(
        "chest", robot, FixedRotation(robot.frame_pose("chest").rotation), frame="chest", kp=30.0
    )
    return [[(com.evaluate(robot, 0.0), 10.0), (chest.evaluate(robot, 0.0), 1.0),
             (posture.evaluate(robot, 0.0), 0.1)]]  # fmt: skip


def _solve(robot: Robot, state: State, ctrl: Controller) -> Solution:
    robot.update(state)
    return ctrl.solve(state, _levels(robot))  # type: ignore[arg-type]


def _box_wrench_from_closures(robot: Robot, ctrl: Controller, sol: Solution) -> np.ndarray:
    """Generalised force the closures apply on the box's 6 coordinates."""
    out = np.zeros(robot.nv)
    for spec in ctrl.closures.values():
        rows = LoopClosure(spec).rows(robot)
        out += rows.J.T @ sol.closure_forces[spec.name]
    return out[robot.objects["box"].v]


@pytest.mark.parametrize("dofs", [3, 6])
def test_held_box_satisfies_eq1_and_eq8(scene: tuple[Robot, State], dofs: int) -> None:
    robot, state = scene
    rng = np.random.default_rng(dofs)
    moving = State(state.q.copy(), 0.05 * rng.normal(size=robot.nv_robot))
    robot.set_object_state("box", robot.objects["box"].body.position, np.eye(3), np.zeros(3),
                           np.zeros(3))  # fmt: skip
    ctrl = _controller(robot, dofs, held=True)
    sol = _solve(robot, moving, ctrl)
    assert sol.vdot.shape == (robot.nv,) and sol.tau.shape == (robot.na,)
    # eq. 1 over all rows of the extended model, the gen. forces rebuilt from the Jacobians
    gen = np.zeros(robot.nv)
    for spec in ctrl.contacts.values():
        for p, fi in zip(spec.points, sol.contact_forces[spec.name], strict=True):
            gen += robot.point_jacobian(spec.frame, p).T @ fi
    for spec in ctrl.closures.values():
        gen += LoopClosure(spec).rows(robot).J.T @ sol.closure_forces[spec.name]
    res = robot.M @ sol.vdot + robot.h - robot.S.T @ sol.tau - gen
    scale = np.abs(robot.M @ sol.vdot).max() + np.abs(robot.h).max()
    assert np.abs(res).max() < 1e-8 * scale, f"EoM residual {np.abs(res).max():.3e}"
    # eq. 8: the hand points and the handles do not accelerate apart
    for spec in ctrl.closures.values():
        rows = LoopClosure(spec).rows(robot)
        np.testing.assert_allclose(rows.J @ sol.vdot + rows.drift, 0.0, atol=1e-7)
        # and the same from Pinocchio directly: classical accelerations of both points
        a = robot.point_jacobian(spec.frame_a, spec.offset_a) @ sol.vdot + robot.point_drift(
            spec.frame_a, spec.offset_a
        )
        b = robot.point_jacobian(spec.frame_b) @ sol.vdot + robot.point_drift(spec.frame_b)
        np.testing.assert_allclose(a, b, atol=1e-7)


@pytest.mark.parametrize("dofs", [3, 6])
def test_closure_forces_hold_the_box(scene: tuple[Robot, State], dofs: int) -> None:
    """At rest, the forces the closures apply on the box balance its weight: the sum of
    −f over both closures is m g up, and the box's Newton–Euler rows hold exactly."""
    robot, state = scene
    obj = robot.objects["box"]
    robot.set_object_state("box", obj.body.position, np.eye(3), np.zeros(3), np.zeros(3))
    ctrl = _controller(robot, dofs, held=True)
    sol = _solve(robot, state, ctrl)
    # Newton–Euler of the box: M_o v̇_o + h_o = Σ J_oᵀ f (its rows of eq. 1)
    vb = obj.v
    lhs = robot.M[vb, vb] @ sol.vdot[vb] + robot.h[vb]
    np.testing.assert_allclose(lhs, _box_wrench_from_closures(robot, ctrl, sol), atol=1e-7)
    on_box = -sum(sol.closure_forces[n][:3] for n in ctrl.closures)
    a_box = sol.vdot[vb][:3]  # the box frame is world-aligned here: local = world
    np.testing.assert_allclose(on_box, MASS * (a_box + np.array([0.0, 0.0, G])), atol=1e-6)
    # the tasks keep the robot (and so the box) nearly still: the hands carry the weight
    assert np.linalg.norm(a_box) < 0.05
    assert on_box[2] == pytest.approx(MASS * G, rel=0.02)
    # and the feet carry robot + box
    fz = sum(sol.contact_forces[n][:, 2].sum() for n in ctrl.contacts)
    assert fz == pytest.approx((robot.total_mass + MASS) * G, rel=0.02)


def test_an_object_not_held_does_not_disturb_the_robot(scene: tuple[Robot, State]) -> None:
    """Closures inactive: the box free-falls in the model (its rows decouple, M is
    block-diagonal) and the robot's accelerations and torques are those of the model
    without the box."""
    robot, state = scene
    plain = Robot.icub()
    obj = robot.objects["box"]
    R = pin.rpy.rpyToMatrix(0.2, -0.1, 0.4)
    robot.set_object_state("box", obj.body.position, R, np.array([0.1, 0.0, -0.2]),
                           np.array([0.3, 0.1, 0.0]))  # fmt: skip
    sol = _solve(robot, state, _controller(robot, 6, held=False))
    ref = _solve(plain, state, _controller(plain, 6, held=False))
    np.testing.assert_allclose(sol.tau, ref.tau, atol=1e-6 * np.abs(ref.tau).max())
    np.testing.assert_allclose(sol.vdot[: plain.nv], ref.vdot, atol=1e-6)
    # the box's own rows: free fall, M_o v̇_o + h_o = 0
    vb = obj.v
    np.testing.assert_allclose(robot.M[vb, vb] @ sol.vdot[vb] + robot.h[vb], 0.0, atol=1e-7)
    # p̈ = R (v̇_local + ω_local × v_local) = R v̇_local + ω × ṗ (world axes)
    classical = R @ sol.vdot[vb][:3] + np.cross([0.3, 0.1, 0.0], [0.1, 0.0, -0.2])
    np.testing.assert_allclose(classical, [0.0, 0.0, -G], atol=1e-7)


def test_hierarchical_mode_with_a_held_box(scene: tuple[Robot, State]) -> None:
    robot, state = scene
    obj = robot.objects["box"]
    robot.set_object_state("box", obj.body.position, np.eye(3), np.zeros(3), np.zeros(3))
    ctrl = _controller(robot, 6, held=True, mode="hierarchical")
    robot.update(state)
    levels = _levels(robot)[0]
    sol = ctrl.solve(state, [[levels[0]], levels[1:]])  # type: ignore[list-item]
    assert ctrl.eom_residual(sol) < 1e-8 * np.abs(robot.h).max()
    on_box = -sum(sol.closure_forces[n][:3] for n in ctrl.closures)
    assert on_box[2] == pytest.approx(MASS * G, rel=0.02)
