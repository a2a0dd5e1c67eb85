"""Contacts (eqs. 5–6): the friction pyramid against the Coulomb cone, the
wrench map against the point Jacobians, the 6-D rows against the point rows."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.constraints import ContactSpec, PointContact, friction_pyramid
from lqpscen.errors import CompileError
from lqpscen.model import Robot, State

MakeState = Callable[..., State]


def tangent_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t1 = np.cross(n, [0.3, 0.5, 0.7])
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(n, t1)


@pytest.mark.parametrize("facets", [3, 4, 8])
@pytest.mark.parametrize("normal", [(0, 0, 1), (0.3, -0.2, 0.9)])
def test_pyramid_is_inscribed_in_the_coulomb_cone(facets: int, normal: tuple[float, ...]) -> None:
    mu = 0.7
    n = np.asarray(normal, dtype=float)
    n /= np.linalg.norm(n)
    C = friction_pyramid(mu, facets, n)
    t1, t2 = tangent_basis(n)
    rng = np.random.default_rng(facets)
    for _ in range(300):
        fn = rng.uniform(0.0, 10.0)
        ang = rng.uniform(0, 2 * np.pi)
        rad = rng.uniform(0, 1.5) * mu * fn
        f = fn * n + rad * (np.cos(ang) * t1 + np.sin(ang) * t2)
        inside_pyramid = bool(np.all(C @ f <= 1e-12))
        # inscribed: inside the pyramid ⇒ inside the true cone
        if inside_pyramid:
            assert rad <= mu * fn * (1 + 1e-12)
        # and the pyramid contains the cone of the reduced coefficient μ cos(π/N)
        if rad <= mu * np.cos(np.pi / facets) ** 2 * fn:
            assert inside_pyramid
    # C f ≤ 0 implies a pushing normal force
    f = -n + 0.01 * t1
    assert np.any(C @ f > 0)


def test_spec_validation_names_the_contact() -> None:
    with pytest.raises(CompileError, match="contact 'l_foot': friction"):
        ContactSpec("l_foot", "l_foot", np.zeros((4, 3)), friction=-1.0)
    with pytest.raises(CompileError, match="contact 'x': facets"):
        ContactSpec("x", "l_foot", np.zeros((1, 3)), facets=2)
    with pytest.raises(CompileError, match="k×3"):
        ContactSpec("x", "l_foot", np.zeros((2, 2)))


def foot(robot: Robot, body: str = "l_foot") -> ContactSpec:
    cps = robot.contact_points(body)
    return ContactSpec(body, cps.frame, cps.points)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_force_map_equals_sum_of_point_jacobians(
    icub: Robot, seed: int, make_state: MakeState
) -> None:
    icub.update(make_state(icub, seed))
    spec = foot(icub)
    rows = PointContact(spec).rows(icub)
    f = np.random.default_rng(seed).normal(size=(spec.n_points, 3))
    expected = sum(
        icub.point_jacobian(spec.frame, p).T @ fi for p, fi in zip(spec.points, f, strict=True)
    )
    np.testing.assert_allclose(rows.force_map @ f.ravel(), expected, atol=1e-10)
    world = np.array([icub.point_position(spec.frame, p) for p in spec.points])
    np.testing.assert_allclose(rows.points, world, atol=1e-12)


def test_rank_detection_chooses_frame_or_point_rows(icub: Robot) -> None:
    pts = icub.contact_points("l_foot").points
    assert PointContact(ContactSpec("a", "l_foot", pts)).frame_rows
    assert not PointContact(ContactSpec("b", "l_foot", pts[:1])).frame_rows
    assert not PointContact(ContactSpec("c", "l_foot", pts[:2])).frame_rows
    collinear = np.array([[0, 0, 0], [0.1, 0, 0], [0.2, 0, 0]], dtype=float)
    assert not PointContact(ContactSpec("d", "l_foot", collinear)).frame_rows


@pytest.mark.parametrize("seed", [3, 4])
def test_point_rows_are_each_points_acceleration(
    icub: Robot, seed: int, make_state: MakeState
) -> None:
    state = make_state(icub, seed)
    icub.update(state)
    pts = icub.contact_points("r_foot").points[:2]
    spec = ContactSpec("two", "r_foot", pts)
    rows = PointContact(spec).rows(icub)
    vdot = np.random.default_rng(seed).normal(size=icub.nv)
    for i, p in enumerate(pts):
        J = icub.point_jacobian("r_foot", p)
        d = icub.point_drift("r_foot", p)
        np.testing.assert_allclose(rows.J[3 * i : 3 * i + 3], J, atol=1e-12)
        np.testing.assert_allclose(rows.drift[3 * i : 3 * i + 3], d, atol=1e-10)
    # and, by finite differences of the point velocity along the motion
    eps = 1e-6
    vel = np.array([icub.point_velocity("r_foot", p) for p in pts])
    q2 = pin.integrate(icub.model, state.q, state.v * eps)
    icub.update(State(q2, state.v + vdot * eps))
    vel2 = np.array([icub.point_velocity("r_foot", p) for p in pts])
    np.testing.assert_allclose(
        (vel2 - vel).ravel() / eps, rows.J @ vdot + rows.drift, rtol=1e-4, atol=1e-4
    )


@pytest.mark.parametrize("seed", [5, 6])
def test_six_d_rows_give_zero_point_accelerations_at_rest(
    icub: Robot, seed: int, make_state: MakeState
) -> None:
    """With the foot at rest (v in the null space of its Jacobian), any v̇ meeting
    the 6 frame rows gives every contact point a zero acceleration (eq. 5)."""
    state = make_state(icub, seed)
    icub.update(state)
    spec = foot(icub, "r_foot")
    J6 = icub.frame_jacobian(spec.frame)
    state.v = state.v - np.linalg.pinv(J6) @ (J6 @ state.v)
    icub.update(state)
    rows = PointContact(spec).rows(icub)
    assert rows.J.shape == (6, icub.nv)
    rng = np.random.default_rng(seed)
    vdot = rng.normal(size=icub.nv)
    vdot -= np.linalg.pinv(rows.J) @ (rows.J @ vdot + rows.drift)  # meet the 6 rows
    for p in spec.points:
        acc = icub.point_jacobian(spec.frame, p) @ vdot + icub.point_drift(spec.frame, p)
        np.testing.assert_allclose(acc, 0.0, atol=1e-9)
