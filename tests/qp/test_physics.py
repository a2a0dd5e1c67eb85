"""The controller's solutions satisfy the original equations: eq. 1 (with the
recovered τ), eq. 2, eq. 3, eq. 4, eqs. 5–6 for every contact point, eq. 8 —
on seeded random states of the standing iCub, dense and sparse, through the
KKT screening and through PIQP, and with the inequalities made active."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from lqpscen.constraints import (
    ClosureSpec,
    ClosureState,
    ContactState,
    LoopClosure,
    friction_pyramid,
)
from lqpscen.model import LimitOverride, Robot
from lqpscen.qp import Controller, ControllerSettings, Solution
from lqpscen.solve import SolverSettings
from lqpscen.tasks import Fixed, FramePositionTask, PostureTask

TOL = 1e-6  # solver tolerance on inequality rows, in their own units
#: the settings these tests' figures were made with (weighted mode, 1 ms)
WEIGHTED = ControllerSettings(mode="weighted", dt=1e-3)


def levels_of(scene: Any, t: float = 0.0) -> list[list[tuple[Any, float]]]:
    r = scene.robot
    return [
        [
            (scene.com.evaluate(r, t), 10.0),
            (scene.chest.evaluate(r, t), 1.0),
            (scene.hand.evaluate(r, t), 1.0),
            (scene.posture.evaluate(r, t), 0.01),
        ]
    ]


def check_equations(
    ctrl: Controller,
    scene: Any,
    sol: Solution,
    contacts: Mapping[str, ContactState] | None = None,
    closures: Mapping[str, ClosureState] | None = None,
) -> dict[str, float]:
    """Assert every original equation, with the contact and closure states the
    solution was solved with; return how close each inequality came."""
    robot, state, s = scene.robot, scene.state, ctrl.settings
    contacts, closures = contacts or {}, closures or {}
    active = {
        n: contacts[n].active if n in contacts else c.active for n, c in ctrl.contacts.items()
    }
    held = {
        n: closures[n] if n in closures else ClosureState(c.active)
        for n, c in ctrl.closures.items()
    }
    M, h, S = robot.M, robot.h, robot.S
    # eq. 1 from the point forces and closure forces, rebuilt from point Jacobians
    gen = np.zeros(robot.nv)
    for spec in ctrl.contacts.values():
        f = sol.contact_forces[spec.name]
        for p, fi in zip(spec.points, f, strict=True):
            gen += robot.point_jacobian(spec.frame, p).T @ fi
    for cs in ctrl.closures.values():
        if held[cs.name].active:
            J = LoopClosure(cs).rows(robot, held[cs.name].offset_a).J
            gen += J.T @ sol.closure_forces[cs.name]
        else:
            np.testing.assert_array_equal(sol.closure_forces[cs.name], 0.0)
    res = M @ sol.vdot + h - S.T @ sol.tau - gen
    scale = np.abs(M @ sol.vdot).max() + np.abs(h).max() + np.abs(S.T @ sol.tau).max()
    assert np.abs(res).max() < 1e-8 * scale, f"EoM residual {np.abs(res).max():.3e}"
    np.testing.assert_allclose(sol.generalised_forces, gen, atol=1e-9 * scale)
    assert ctrl.eom_residual(sol) < 1e-8 * scale
    margins: dict[str, float] = {}
    # eqs. 5–6: every point of every active contact, and its cone
    cone_margin = -np.inf
    for spec in ctrl.contacts.values():
        f = sol.contact_forces[spec.name]
        if not active[spec.name]:
            np.testing.assert_array_equal(f, 0.0)
            assert spec.name not in sol.contact_points
            continue
        C = friction_pyramid(spec.friction, spec.facets, spec.normal)
        for p, fi in zip(spec.points, f, strict=True):
            acc = robot.point_jacobian(spec.frame, p) @ sol.vdot + robot.point_drift(spec.frame, p)
            assert np.abs(acc).max() < 1e-7, f"{spec.name} point acceleration {acc}"
            cone_margin = max(cone_margin, float(np.max(C @ fi)))
            assert fi @ spec.normal >= -TOL
    assert cone_margin <= TOL
    margins["cone"] = cone_margin
    # eq. 8
    for cs in ctrl.closures.values():
        if held[cs.name].active:
            rows = LoopClosure(cs).rows(robot, held[cs.name].offset_a)
            np.testing.assert_allclose(rows.J @ sol.vdot + rows.drift, 0.0, atol=1e-7)
    lim = robot.limits
    # eq. 2
    if s.torque_limits:
        margins["torque"] = float(np.max(np.abs(sol.tau) - lim.tau_max))
        assert margins["torque"] <= TOL * (1 + lim.tau_max.max())
    qj, vj = robot.joint_positions(state), robot.joint_velocities(state)
    aj = sol.vdot[robot.n_base :]
    # eq. 3 (where the cap does not act: the state is inside its limits)
    if s.joint_limits:
        hz = s.horizon
        pred = qj + vj * hz + 0.5 * aj * hz * hz
        margins["position"] = float(np.max(np.maximum(lim.q_min - pred, pred - lim.q_max)))
        assert margins["position"] <= TOL
    # eq. 4
    if s.velocity_limits:
        nxt = vj + aj * s.dt
        margins["velocity"] = float(np.max(np.abs(nxt) - lim.v_max))
        assert margins["velocity"] <= TOL
    return margins


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("screening", [True, False])
def test_weighted_solution_satisfies_the_equations(
    icub: Robot, scene_factory: Callable[..., Any], seed: int, screening: bool
) -> None:
    scene = scene_factory(icub, seed)
    ctrl = Controller(
        icub,
        scene.contacts,
        settings=replace(WEIGHTED, solver=SolverSettings(screening=screening)),
    )
    sol = ctrl.solve(scene.state, levels_of(scene))
    assert sol.levels[0].status == "solved"
    check_equations(ctrl, scene, sol)
    total_fz = sum(f[:, 2].sum() for f in sol.contact_forces.values())
    assert total_fz > 0.5 * icub.total_mass * 9.81  # the feet carry the robot


def test_sparse_and_dense_agree(icub: Robot, scene_factory: Callable[..., Any]) -> None:
    scene = scene_factory(icub, 4)
    xs = []
    for backend in ("dense", "sparse"):
        settings = replace(WEIGHTED, solver=SolverSettings(backend=backend, screening=False))  # type: ignore[arg-type]
        sol = Controller(icub, scene.contacts, settings=settings).solve(
            scene.state, levels_of(scene)
        )
        check_equations(Controller(icub, scene.contacts, settings=settings), scene, sol)
        xs.append(sol.x)
    np.testing.assert_allclose(xs[0], xs[1], atol=1e-5 * np.abs(xs[0]).max())


def test_active_torque_limits_hold(scene_factory: Callable[..., Any]) -> None:
    arm = ("l_shoulder_pitch", "l_shoulder_roll", "l_elbow")
    weak = Robot.icub(limit_overrides={j: LimitOverride(tau_max=0.8) for j in arm})
    scene = scene_factory(weak, 5)
    scene.hand.kp = 400.0
    ctrl = Controller(weak, scene.contacts, settings=WEIGHTED)
    sol = ctrl.solve(scene.state, levels_of(scene))
    margins = check_equations(ctrl, scene, sol)
    assert margins["torque"] > -1e-4  # a bound is active: the test exercises eq. 2
    assert sol.levels[0].iterations > 0  # and PIQP decided it


def test_active_friction_cones_hold(icub: Robot, scene_factory: Callable[..., Any]) -> None:
    scene = scene_factory(icub, 6)
    scene.contacts = [replace(c, friction=0.05) for c in scene.contacts]
    scene.com.set_reference(Fixed(icub.com() + np.array([0.3, 0.2, 0.0])))
    scene.com.kp = 200.0
    ctrl = Controller(icub, scene.contacts, settings=WEIGHTED)
    sol = ctrl.solve(scene.state, levels_of(scene))
    margins = check_equations(ctrl, scene, sol)
    assert margins["cone"] > -1e-4  # some point force is on the pyramid's boundary


def test_active_horizon_and_velocity_limits_hold(
    icub: Robot, scene_factory: Callable[..., Any]
) -> None:
    scene = scene_factory(icub)
    lim = icub.limits
    i = icub.joint_index("l_elbow")
    qj, vj = icub.joint_positions(scene.state), icub.joint_velocities(scene.state)
    qj[i] = lim.q_max[i] - 0.05  # close to the limit
    vj[i] = 0.9 * lim.v_max[i] if lim.v_max[i] < 2.0 else 1.5  # moving towards it
    icub.update(scene.state)
    target = icub.joint_positions(scene.state).copy()
    target[i] = lim.q_max[i] + 0.5  # the posture task pulls past the limit
    push = PostureTask("push", icub, Fixed(target), kp=400.0)
    settings = ControllerSettings(mode="weighted", horizon=0.05, dt=0.001)
    ctrl = Controller(icub, scene.contacts, settings=settings)
    levels = [[(push.evaluate(icub, 0.0), 1.0)]]
    sol = ctrl.solve(scene.state, levels)
    margins = check_equations(ctrl, scene, sol)
    assert margins["position"] > -1e-6  # eq. 3 is what stops the elbow


def test_inactive_contact_carries_no_force_and_frees_its_points(
    icub: Robot, scene_factory: Callable[..., Any]
) -> None:
    scene = scene_factory(icub, 7)
    ctrl = Controller(icub, scene.contacts, settings=WEIGHTED)
    lifted = {"r_foot": ContactState(active=False)}
    lift = FramePositionTask(
        "lift",
        icub,
        Fixed(icub.frame_pose("r_foot").translation + np.array([0, 0, 0.05])),
        frame="r_foot",
        kp=100.0,
    )
    levels = levels_of(scene)
    levels[0].append((lift.evaluate(icub, 0.0), 1.0))
    sol = ctrl.solve(scene.state, levels, lifted)
    check_equations(ctrl, scene, sol, lifted)
    np.testing.assert_array_equal(sol.contact_forces["r_foot"], 0.0)
    assert "f/r_foot" not in sol.qps[0].blocks
    acc = icub.frame_jacobian("r_foot") @ sol.vdot + icub.frame_drift("r_foot")
    assert acc[2] > 0.1  # the free foot accelerates upwards


def test_force_weight_shifts_load_between_feet(
    icub: Robot, scene_factory: Callable[..., Any]
) -> None:
    scene = scene_factory(icub)
    ctrl = Controller(icub, scene.contacts, settings=replace(WEIGHTED, force_regularisation=1e-3))
    shares = []
    for w in (1.0, 10.0, 100.0):
        states = {"l_foot": ContactState(active=True, weight=w)}
        sol = ctrl.solve(scene.state, levels_of(scene), states)
        check_equations(ctrl, scene, sol, states)
        fl = sol.contact_forces["l_foot"][:, 2].sum()
        fr = sol.contact_forces["r_foot"][:, 2].sum()
        shares.append(fl / (fl + fr))
    assert shares[0] > shares[1] > shares[2]


def test_loop_closure_between_the_hands() -> None:
    """Eq. 8 on a fixed-base robot: the hands hold a rigid bar between them."""
    robot = Robot.icub(floating_base=False)
    state = robot.state_from_posture({"l_elbow": 0.9, "r_elbow": 0.9, "l_shoulder_pitch": -0.5})
    state.v = np.random.default_rng(8).normal(scale=0.2, size=robot.nv)
    robot.update(state)
    pa = robot.frame_pose("l_hand")
    pb = robot.frame_pose("r_hand")
    offset_b = pb.rotation.T @ (pa.translation - pb.translation)  # same world point
    for dofs in (3, 6):
        closure = ClosureSpec(
            "bar", "l_hand", "r_hand", np.zeros(3), offset_b, dofs=dofs, active=True
        )
        J = LoopClosure(closure).rows(robot).J
        state.v = state.v - np.linalg.pinv(J) @ (J @ state.v)  # a motion the bar allows
        robot.update(state)
        ctrl = Controller(robot, closures=[closure], settings=WEIGHTED)
        hand = FramePositionTask(
            "hand",
            robot,
            Fixed(pa.translation + np.array([0.05, 0, 0.05])),
            frame="l_hand",
            kp=20.0,
        )
        post = PostureTask("posture", robot, Fixed(robot.joint_positions(state).copy()), kp=5.0)
        sol = ctrl.solve(
            state, [[(hand.evaluate(robot, 0.0), 1.0), (post.evaluate(robot, 0.0), 0.01)]]
        )

        class _Scene:
            pass

        sc: Any = _Scene()
        sc.robot, sc.state = robot, state
        check_equations(ctrl, sc, sol)
        assert sol.closure_forces["bar"].shape == (dofs,)
        assert np.abs(sol.closure_forces["bar"]).max() > 1e-3  # the bar does work
