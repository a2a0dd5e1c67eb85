"""The momentum, relative_frame, gaze, cop and force kinds: Jacobians and drifts against
finite differences on random free-floating iCub configurations, eq. 11, the
force-space rows against the wrenches and centres of pressure they stand for, and a
force task steering the QP's force variables."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.constraints import ContactSpec
from lqpscen.model import Robot, State
from lqpscen.qp import Controller, ControllerSettings
from lqpscen.tasks import ComTask, Fixed, PostureTask, Task
from lqpscen.tasks.cop import CopTask
from lqpscen.tasks.force import ForceTask
from lqpscen.tasks.frame_pose import PoseReference
from lqpscen.tasks.gaze import GazeTask
from lqpscen.tasks.momentum import MomentumTask
from lqpscen.tasks.references import FixedRotation, RefSample, StackedReference, Trajectory
from lqpscen.tasks.relative_frame import RelativeFrameTask

from .conftest import check_drift, check_jacobian, rows  # type: ignore[import-not-found]

RS = Callable[[Robot, int], State]
SEEDS = [0, 1]


def _builders(robot: Robot) -> dict[str, Callable[[], Task]]:
    rot = pin.rpy.rpyToMatrix(0.3, -0.2, 0.1)
    return {
        "momentum": lambda: MomentumTask("m", robot, Fixed(np.zeros(6)), kp=0.0, kd=5.0),
        "momentum_angular": lambda: MomentumTask(
            "m", robot, Fixed(np.ones(6)), kp=1.0, mask=[0, 0, 0, 1, 1, 1]
        ),
        "relative_frame": lambda: RelativeFrameTask(
            "rel",
            robot,
            PoseReference(Fixed([0.0, 0.3, 0.0]), FixedRotation(rot)),
            frame="l_hand",
            relative_to="r_hand",
            kp=20.0,
        ),
        "relative_frame_masked": lambda: RelativeFrameTask(
            "rel",
            robot,
            PoseReference(Fixed([0.1, 0.0, 0.2]), FixedRotation(rot)),
            frame="head",
            relative_to="l_sole",
            kp=20.0,
            mask=[1, 0, 1, 0, 1, 1],
        ),
        "gaze": lambda: GazeTask(
            "g", robot, Fixed([1.5, 0.3, 0.9]), frame="head", axis=[1.0, 0.2, 0.0], kp=30.0
        ),
    }


KINDS = [
    "momentum",
    "momentum_angular",
    "relative_frame",
    "relative_frame_masked",
    "gaze",
]


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("kind", [k for k in KINDS if not k.startswith("momentum")])
def test_jacobian_matches_finite_differences(
    icub: Robot, random_state: RS, kind: str, seed: int
) -> None:
    check_jacobian(_builders(icub)[kind](), icub, random_state(icub, seed), seed)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("kind", KINDS)
def test_drift_is_the_derivative_of_J_along_v(
    icub: Robot, random_state: RS, kind: str, seed: int
) -> None:
    check_drift(_builders(icub)[kind](), icub, random_state(icub, seed))


@pytest.mark.parametrize("kind", KINDS)
def test_eq_11_with_a_fixed_reference(icub: Robot, random_state: RS, kind: str) -> None:
    """err_d = ẋref − ẋ = −J v (the reference at rest), v̇des = Kp err + Kd err_d; the
    momentum, a velocity-level quantity, has err_p = href − h and err_d = 0."""
    task = _builders(icub)[kind]()
    s = random_state(icub, 5)
    icub.update(s)
    term = task.evaluate(icub, 0.0)
    ref = task.reference.sample(0.0)
    if kind.startswith("momentum"):
        np.testing.assert_allclose(term.error, ref.value[rows(task)] - term.J @ s.v, atol=1e-9)
        np.testing.assert_allclose(term.error_dot, 0.0)
    else:
        np.testing.assert_allclose(
            term.error_dot, ref.velocity[rows(task)] - term.J @ s.v, atol=1e-9
        )
    np.testing.assert_allclose(
        term.vdot_des, task.kp * term.error + task.kd * term.error_dot, atol=1e-9
    )


def test_momentum_is_the_centroidal_momentum(icub: Robot, random_state: RS) -> None:
    """Linear rows = m J_com (m ċ); angular rows: Σ over bodies of Iᵢωᵢ + mᵢ (cᵢ − c) × vᵢ
    about the CoM, computed body by body; the error is href − h."""
    s = random_state(icub, 3)
    icub.update(s)
    ref = np.arange(6.0)
    task = MomentumTask("m", icub, Fixed(ref), kp=3.0)
    term = task.evaluate(icub, 0.0)
    m = icub.total_mass
    np.testing.assert_allclose(term.J[:3], m * icub.com_jacobian(), atol=1e-9)
    model, data = icub.model, icub.model.createData()
    pin.forwardKinematics(model, data, s.q, s.v)
    c = pin.centerOfMass(model, data, s.q)
    L = np.zeros(3)
    for i in range(1, model.njoints):
        Y, M = model.inertias[i], data.oMi[i]
        v_local = data.v[i]
        h_local = Y * v_local  # spatial momentum in the joint frame
        L += M.rotation @ h_local.angular + np.cross(M.translation - c, M.rotation @ h_local.linear)
    h = task.current(icub)
    np.testing.assert_allclose(h[3:], L, atol=1e-9)
    np.testing.assert_allclose(term.error, ref - h, atol=1e-9)
    np.testing.assert_allclose(term.vdot_des, task.kp * (ref - h), atol=1e-9)


def test_gaze_error_vanishes_when_the_axis_points_at_the_point(icub: Robot) -> None:
    state = icub.standing_state({})
    icub.update(state)
    pose = icub.frame_pose("head")
    axis = np.array([0.3, -0.2, 1.0])
    target = pose.translation + 1.7 * pose.rotation @ (axis / np.linalg.norm(axis))
    task = GazeTask("g", icub, Fixed(target), frame="head", axis=axis, kp=10.0)
    np.testing.assert_allclose(task.evaluate(icub, 0.0).error, 0.0, atol=1e-12)
    off = GazeTask("g", icub, Fixed(target + [0.0, 0.0, 0.5]), frame="head", axis=axis, kp=10.0)
    assert np.linalg.norm(off.evaluate(icub, 0.0).error) > 0.1


def _feet(robot: Robot) -> list[ContactSpec]:
    out = []
    for body in ("l_foot", "r_foot"):
        cps = robot.contact_points(body)
        out.append(ContactSpec(body, cps.frame, cps.points))
    return out


def test_cop_rows_are_the_moment_of_the_normal_forces(icub: Robot, random_state: RS) -> None:
    """J f = (c(f) − c_ref) Σ fₙ with c(f) the CoP computed from the point forces, so
    J f = 0 exactly when c_ref is the CoP."""
    s = random_state(icub, 4)
    icub.update(s)
    foot = _feet(icub)[0]
    rng = np.random.default_rng(0)
    f = rng.normal(size=(foot.n_points, 3))
    f[:, 2] = rng.uniform(10.0, 40.0, foot.n_points)
    sole = icub.frame_pose("l_sole")
    body = icub.frame_pose(foot.frame)
    pts = (foot.points @ body.rotation.T + body.translation - sole.translation) @ sole.rotation
    fn = f @ sole.rotation[:, 2]
    cop = (pts[:, :2] * fn[:, None]).sum(axis=0) / fn.sum()
    c_ref = np.array([0.01, -0.005, 0.0])
    task = CopTask(
        "c", icub, Fixed(c_ref), contact=foot.name, body_frame=foot.frame, points=foot.points,
        frame="l_sole",
    )  # fmt: skip
    term = task.evaluate(icub, 0.0)
    assert term.block == "f/l_foot" and term.J.shape == (2, 3 * foot.n_points)
    np.testing.assert_allclose(term.J @ f.ravel(), (cop - c_ref[:2]) * fn.sum(), atol=1e-9)
    task.set_reference(Fixed([*cop, 0.0]))
    np.testing.assert_allclose(task.evaluate(icub, 0.0).J @ f.ravel(), 0.0, atol=1e-9)


def test_force_rows_are_the_resultant_wrench(icub: Robot, random_state: RS) -> None:
    s = random_state(icub, 6)
    icub.update(s)
    foot = _feet(icub)[1]
    f = np.random.default_rng(1).normal(size=(foot.n_points, 3))
    ref = StackedReference(Fixed([1.0, 2.0, 3.0]), Fixed([0.1, 0.2, 0.3]))
    task = ForceTask("f", icub, ref, block="f/r_foot", frame=foot.frame, points=foot.points)
    term = task.evaluate(icub, 0.0)
    pose = icub.frame_pose(foot.frame)
    world = foot.points @ pose.rotation.T + pose.translation
    torque = np.cross(world - pose.translation, f).sum(axis=0)
    np.testing.assert_allclose(term.J @ f.ravel(), [*f.sum(axis=0), *torque], atol=1e-12)
    np.testing.assert_allclose(term.vdot_des, [1.0, 2.0, 3.0, 0.1, 0.2, 0.3])


def test_a_force_task_reports_the_reference_of_its_last_evaluation(icub: Robot) -> None:
    icub.update(icub.standing_state({}))
    foot = _feet(icub)[1]
    ref = StackedReference(
        Trajectory([0.0, 0.0, 0.0], [0.0, 0.0, 40.0], 0.0, 1.0), Fixed([0.0] * 3)
    )
    task = ForceTask("f", icub, ref, block="f/r_foot", frame=foot.frame, points=foot.points)
    np.testing.assert_allclose(task.current(icub), 0.0)  # before any evaluation: t = 0
    task.evaluate(icub, 0.5)
    np.testing.assert_allclose(task.current(icub), [0.0, 0.0, 20.0, 0.0, 0.0, 0.0], atol=1e-12)
    task.evaluate(icub, 2.0)
    np.testing.assert_allclose(task.current(icub)[2], 40.0)


def _standing(robot: Robot) -> tuple[State, list[ContactSpec], list]:
    state = robot.standing_state({"l_knee": -0.5, "r_knee": -0.5, "l_hip_pitch": 0.25,
                                   "r_hip_pitch": 0.25, "l_ankle_pitch": -0.25,
                                   "r_ankle_pitch": -0.25})  # fmt: skip
    robot.update(state)
    contacts = _feet(robot)
    com = ComTask("com", robot, Fixed(robot.com().copy()), kp=20.0)
    posture = PostureTask("p", robot, Fixed(robot.joint_positions(state).copy()), kp=10.0)
    return state, contacts, [(com.evaluate(robot, 0.0), 10.0), (posture.evaluate(robot, 0.0), 0.01)]


@pytest.mark.parametrize("mode", ["weighted", "hierarchical"])
def test_a_force_task_moves_the_load_between_the_feet(icub: Robot, mode: str) -> None:
    """A force task on the left foot's force variables asks for 70 % of the weight there:
    the QP puts it there (the other foot takes the rest), where the plain QP shares it
    about equally; a CoP task on the same foot puts the CoP where asked."""
    state, contacts, tasks = _standing(icub)
    weight = icub.total_mass * 9.81
    settings = ControllerSettings(mode=mode)  # type: ignore[arg-type]
    plain = Controller(icub, contacts, settings=settings).solve(state, [tasks])
    left = plain.contact_forces["l_foot"].sum(axis=0)[2]
    assert abs(left / weight - 0.5) < 0.15
    target = StackedReference(Fixed([0.0, 0.0, 0.7 * weight]), Fixed(np.zeros(3)))
    lf = contacts[0]
    force = ForceTask("f", icub, target, block="f/l_foot", frame=lf.frame, points=lf.points,
                      mask=[0, 0, 1, 0, 0, 0])  # fmt: skip
    cop_ref = np.array([0.02, 0.0, 0.0])
    cop = CopTask("c", icub, Fixed(cop_ref), contact="l_foot", body_frame=lf.frame,
                  points=lf.points, frame="l_sole")  # fmt: skip
    ctrl = Controller(icub, contacts, settings=settings)
    icub.update(state)
    levels = [tasks + [(force.evaluate(icub, 0.0), 1.0), (cop.evaluate(icub, 0.0), 1.0)]]
    if mode == "hierarchical":
        levels = [[(force.evaluate(icub, 0.0), 1.0), (cop.evaluate(icub, 0.0), 1.0)], tasks]
    sol = ctrl.solve(state, levels)
    f_left = sol.contact_forces["l_foot"]
    assert f_left.sum(axis=0)[2] == pytest.approx(0.7 * weight, rel=2e-3)
    assert sol.contact_forces["r_foot"].sum(axis=0)[2] == pytest.approx(0.3 * weight, rel=2e-2)
    sole = icub.frame_pose("l_sole")
    pts = (sol.contact_points["l_foot"] - sole.translation) @ sole.rotation
    fn = f_left @ sole.rotation[:, 2]
    np.testing.assert_allclose((pts[:, :2] * fn[:, None]).sum(0) / fn.sum(), cop_ref[:2],
                               atol=1e-3)  # fmt: skip
    assert ctrl.eom_residual(sol) < 1e-6


def test_a_force_task_on_an_inactive_contact_is_void(icub: Robot) -> None:
    from lqpscen.constraints import ContactState

    state, contacts, tasks = _standing(icub)
    lf = contacts[0]
    target = StackedReference(Fixed([0.0, 0.0, 100.0]), Fixed(np.zeros(3)))
    force = ForceTask("f", icub, target, block="f/l_foot", frame=lf.frame, points=lf.points)
    ctrl = Controller(icub, contacts)
    sol = ctrl.solve(
        state, [[*tasks, (force.evaluate(icub, 0.0), 1.0)]], {"l_foot": ContactState(False)}
    )
    assert np.all(sol.contact_forces["l_foot"] == 0.0)
    assert sol.levels[0].status == "solved"


RETARGETS = [
    ("momentum", {"angular": {"target": [0.0, 0.0, 0.0]}}, "angular", [0.0, 0.0, 2.0], 3),
    (
        "relative_frame",
        {"frame": "l_hand", "relative_to": "r_hand", "position": {"target": "initial"}},
        "position",
        [0.0, 0.25, 0.0],
        0,
    ),
    ("gaze", {"frame": "head", "point": {"target": [2.0, 0.0, 1.0]}}, "point", [2, 1, 0.5], 0),
    ("cop", {"contact": "left_foot", "frame": "l_sole"}, "position", [0.01, 0.0, 0.0], 0),
    ("force", {"contact": "left_foot", "force": {"target": [0, 0, 50]}}, "force", [0, 0, 90], 0),
]


@pytest.mark.parametrize(("kind_name", "data", "field", "goal", "at"), RETARGETS)
def test_events_retarget_the_new_kinds(
    icub: Robot, kind_name: str, data: dict, field: str, goal: list, at: int
) -> None:
    """Through the registry: the spec builds, and a set_target trajectory ends at its goal."""
    from pydantic import TypeAdapter

    from lqpscen.spec import models as sm
    from lqpscen.spec.kinds import task_kind
    from lqpscen.tasks import BuildContext

    state, _, _ = _standing(icub)
    icub.update(state)
    cps = icub.contact_points("l_foot")

    def point(name: str) -> tuple[np.ndarray, np.ndarray]:
        return icub.frame_pose(name).translation.copy(), np.zeros(3)

    def rotation(name: str) -> tuple[np.ndarray, np.ndarray]:
        return icub.frame_pose(name).rotation.copy(), np.zeros(3)

    ctx = BuildContext(icub, state, 0.002, point, rotation, {"left_foot": cps})
    kind = task_kind(kind_name)
    task = kind.build("t", kind.spec.model_validate({"kind": kind_name, **data}), ctx)
    change = {"target": goal, "duration": 1.0}
    refs = {field: TypeAdapter(sm.REFERENCE_UNIONS[kind.targets[field]]).validate_python(change)}
    assert kind.retarget is not None
    kind.retarget(task, refs, ctx, 2.0)
    end = np.asarray(task.reference.sample(3.5).value)
    if end.shape == (4, 4):
        end = end[:3, 3]
    np.testing.assert_allclose(end[at : at + 3], goal, atol=1e-12)
    task.evaluate(icub, 2.5)  # evaluates mid-way without error


class _Parabola:
    """A point moving as ``p0 + ṫ t + ẗ t²/2`` (a test reference with known rates)."""

    shape = (3,)

    def __init__(self, p0: np.ndarray, vel: np.ndarray, acc: np.ndarray) -> None:
        self.p0, self.vel, self.acc = p0, vel, acc

    def sample(self, t: float) -> RefSample:
        return RefSample(
            self.p0 + self.vel * t + 0.5 * self.acc * t**2, self.vel + self.acc * t, self.acc
        )


@pytest.mark.parametrize("seed", SEEDS)
def test_gaze_rates_with_a_moving_point(icub: Robot, random_state: RS, seed: int) -> None:
    """With the point moving (ṫ, ẗ) and the robot along v at v̇ = 0: −err_d is the time
    derivative of x and drift + acc_ref its second derivative, by finite differences in
    time of ``current`` — the rows of ṫ and ẗ that the fixed-point checks do not see."""
    rng = np.random.default_rng(seed + 40)
    s = random_state(icub, seed)
    icub.update(s)
    head = icub.frame_pose("head")
    axis = np.array([0.2, -0.1, 1.0])
    p0 = head.translation + head.rotation @ np.array([0.3, -0.2, 1.2])  # 0.3 rad off the axis
    ref = _Parabola(p0, rng.normal(size=3), rng.normal(size=3))
    task = GazeTask("g", icub, ref, frame="head", axis=axis, kp=30.0)
    term = task.evaluate(icub, 0.0)
    h = 1e-4

    def x_at(tau: float) -> np.ndarray:
        icub.update(State(pin.integrate(icub.model, s.q, s.v * tau), s.v))
        return GazeTask(
            "g", icub, Fixed(ref.sample(tau).value), frame="head", axis=axis, kp=1.0
        ).current(icub)

    xm, x0, xp = x_at(-h), x_at(0.0), x_at(h)
    np.testing.assert_allclose(-term.error, x0, atol=1e-12)
    np.testing.assert_allclose(-term.error_dot, (xp - xm) / (2 * h), atol=1e-7)
    acc = term.vdot_des - task.kp * term.error - task.kd * term.error_dot  # acc_ref
    np.testing.assert_allclose(term.drift + acc, (xp - 2 * x0 + xm) / h**2, atol=1e-5)


def test_gaze_quantity_is_the_angle_in_the_image_plane(icub: Robot) -> None:
    """Two rows, ‖x‖ = 2 sin(θ/2) for the angle θ between the axis and the direction to
    the point, along the image-plane direction towards it; monotonic up to θ = π; the
    Jacobian has rank 2 (the direction seen from the camera)."""
    state = icub.standing_state({})
    icub.update(state)
    pose = icub.frame_pose("head")
    axis = np.array([0.0, 0.0, 1.0])
    for theta in (0.1, 1.0, 2.0, 3.0):
        d = np.array([np.sin(theta), 0.0, np.cos(theta)])  # turned about the camera's y
        task = GazeTask(
            "g",
            icub,
            Fixed(pose.translation + 0.8 * pose.rotation @ d),
            frame="head",
            axis=axis,
            kp=1.0,
        )
        x = task.current(icub)
        assert x.shape == (2,)
        np.testing.assert_allclose(np.linalg.norm(x), 2 * np.sin(theta / 2), atol=1e-12)
        np.testing.assert_allclose(
            task.basis[:, :2] @ x / np.linalg.norm(x), [1.0, 0.0, 0.0], atol=1e-12
        )
        assert np.linalg.matrix_rank(task.evaluate(icub, 0.0).J, tol=1e-6) == 2
