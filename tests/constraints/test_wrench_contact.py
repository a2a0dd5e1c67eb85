"""Planar contacts as one wrench in its cone: the cone holds every wrench of forces in
the corners' pyramids, and standing on wrench contacts gives the point contacts'
solution (up to the force regularisation)."""

from __future__ import annotations

import numpy as np
import pytest

from lqpscen.constraints import ContactSpec, friction_pyramid
from lqpscen.constraints.wrench_contact import WrenchContactTerm, wrench_cone
from lqpscen.errors import CompileError
from lqpscen.model import Robot
from lqpscen.qp import Controller, ControllerSettings
from lqpscen.tasks import ComTask, Fixed, PostureTask


def test_the_cone_holds_the_corner_pyramids_wrenches() -> None:
    """Forces in each corner's 4-facet pyramid sum to a wrench (about the centre) the
    cone accepts; the cone's CoP rows are tight at a corner."""
    mu, X, Y = 0.7, 0.08, 0.035
    corners = np.array([[X, Y, 0], [X, -Y, 0], [-X, Y, 0], [-X, -Y, 0]])
    U = wrench_cone(mu, X, Y)
    C = friction_pyramid(mu, 4, np.array([0.0, 0.0, 1.0]))
    rng = np.random.default_rng(0)
    mu4 = mu * np.cos(np.pi / 4)  # the aligned 4-facet pyramid: |f_x|, |f_y| ≤ μ' f_z
    for _ in range(300):
        fz = rng.uniform(0.1, 5.0, 4)
        f = np.column_stack((rng.uniform(-1, 1, (4, 2)) * mu4 * fz[:, None], fz))
        assert (f @ C.T).max() <= 1e-9
        w = np.concatenate((f.sum(0), np.cross(corners, f).sum(0)))
        assert (U @ w).max() <= 1e-9
    at_corner = np.array([0.0, 0.0, 10.0, Y * 10.0, -X * 10.0, 0.0])  # CoP at (X, Y)
    assert (U @ at_corner).max() == pytest.approx(0.0, abs=1e-12)
    assert (U @ (at_corner * [1, 1, 1, 1.01, 1, 1])).max() > 0


def _feet(robot: Robot, model: str) -> list[ContactSpec]:
    out = []
    for body in ("l_foot", "r_foot"):
        cps = robot.contact_points(body)
        out.append(ContactSpec(body, cps.frame, cps.points, friction=0.8, model=model))
    return out


def test_standing_on_wrench_contacts_is_standing_on_points(icub: Robot) -> None:
    state = icub.standing_state({"l_knee": -0.5, "r_knee": -0.5, "l_hip_pitch": 0.25,
                                  "r_hip_pitch": 0.25, "l_ankle_pitch": -0.25,
                                  "r_ankle_pitch": -0.25})  # fmt: skip
    icub.update(state)
    com = ComTask("com", icub, Fixed(icub.com() + [0.01, 0.02, 0.0]), kp=30.0)
    posture = PostureTask("p", icub, Fixed(icub.joint_positions(state) + 0.05), kp=10.0)
    levels = [[(com.evaluate(icub, 0.0), 10.0), (posture.evaluate(icub, 0.0), 0.01)]]
    # the same cost on (v̇, wrenches) but the force regularisation (‖w‖² against Σ‖fᵢ‖²):
    # made negligible, the two QPs have the same minimiser
    settings = ControllerSettings(force_regularisation=1e-10)
    points = Controller(icub, _feet(icub, "points"), settings=settings).solve(state, levels)
    ctrl = Controller(icub, _feet(icub, "wrench"), settings=settings)
    wrench = ctrl.solve(state, levels)
    assert wrench.levels[0].status == "solved"
    assert wrench.qps[0].n == icub.nv + 12  # 6 per contact instead of 3 × 4
    assert ctrl.eom_residual(wrench) < 1e-6
    np.testing.assert_allclose(wrench.vdot, points.vdot, atol=1e-4)
    np.testing.assert_allclose(wrench.tau, points.tau, atol=1e-3)
    for name in ("l_foot", "r_foot"):
        fp, fw = points.contact_forces[name], wrench.contact_forces[name]
        np.testing.assert_allclose(fw.sum(0), fp.sum(0), rtol=1e-4, atol=0.01)  # N
        pts = points.contact_points[name]
        np.testing.assert_allclose(
            np.cross(pts, fw).sum(0), np.cross(pts, fp).sum(0), rtol=1e-4, atol=0.01
        )  # N·m: the same resultant wrench from the equivalent point forces


def test_a_wrench_contact_needs_a_surface(icub: Robot) -> None:
    spec = ContactSpec("tip", "l_hand", np.zeros((1, 3)), model="wrench")
    with pytest.raises(CompileError, match="non-collinear points"):
        WrenchContactTerm(spec)


def test_a_damped_wrench_contact_brings_its_frame_to_rest(icub: Robot) -> None:
    """Contact damping K on a wrench contact: the solution's frame acceleration is
    J v̇ + J̇ v = −K J v, as on point contacts (lqpscen.constraints.contacts)."""
    state = icub.standing_state({"l_knee": -0.5, "r_knee": -0.5})
    rng = np.random.default_rng(3)
    state.v[:] = rng.normal(0.0, 0.05, icub.nv)  # the feet are moving
    icub.update(state)
    posture = PostureTask("p", icub, Fixed(icub.joint_positions(state)), kp=10.0)
    levels = [[(posture.evaluate(icub, 0.0), 1.0)]]
    K = 20.0
    feet = [
        ContactSpec(c.name, c.frame, c.points, friction=0.8, model="wrench", damping=K)
        for c in _feet(icub, "points")
    ]
    sol = Controller(icub, feet).solve(state, levels)
    assert sol.levels[0].status == "solved"
    icub.update(state)
    for c in feet:
        acc = icub.frame_jacobian(c.frame) @ sol.vdot + icub.frame_drift(c.frame)
        np.testing.assert_allclose(acc, -K * icub.frame_velocity(c.frame), atol=1e-6)
