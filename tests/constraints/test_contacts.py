"""Contacts (eqs. 5–6): the friction pyramid against the Coulomb cone, the
wrench map against the point Jacobians, the 6-D rows against the point rows,
and the contact term's rows in the layout, active and inactive."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import FrozenInstanceError
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.constraints import (
    NOTHING,
    ContactSpec,
    ContactState,
    ContactTerm,
    PointContact,
    friction_pyramid,
)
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


def test_spec_is_immutable() -> None:
    points = np.zeros((4, 3))
    spec = ContactSpec("foot", "l_foot", points, normal=np.array([0.0, 0.0, 2.0]))
    with pytest.raises(FrozenInstanceError):
        spec.friction = 0.1  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        spec.points[0, 0] = 1.0
    np.testing.assert_array_equal(spec.normal, [0.0, 0.0, 1.0])
    points[0, 0] = 1.0  # the caller's array is copied, not frozen
    assert spec.points[0, 0] == 0.0


@pytest.mark.parametrize("n_points", [4, 2])
def test_term_rows_are_eqs_5_and_6(
    icub: Robot, n_points: int, make_state: MakeState, term_rows: Callable[..., Any]
) -> None:
    """Active: any v̇ meeting its equality rows gives every point zero acceleration
    (the foot at rest); its inequality rows are C fᵢ ≤ 0 per point, in its own
    columns; its force map is Σ J_ciᵀ fᵢ; it reads back (k, 3) forces and the
    points' world positions. Inactive: nothing at all, zero forces."""
    state = make_state(icub, 20 + n_points)
    icub.update(state)
    cps = icub.contact_points("r_foot")
    spec = ContactSpec("foot", cps.frame, cps.points[:n_points], friction=0.6, facets=6)
    J6 = icub.frame_jacobian(spec.frame)
    state.v = state.v - np.linalg.pinv(J6) @ (J6 @ state.v)
    icub.update(state)
    term = ContactTerm(spec)
    assert term.declare(ContactState(False)) == NOTHING
    layout, cons = term_rows(icub, [term], [ContactState(True, 3.0)], state)
    rows = layout.rows[1]
    assert layout.key[1].block == "f/foot" and cons.blocks["f/foot"] == rows.columns
    rng = np.random.default_rng(n_points)
    J = rows.A[:, : icub.nv]
    vdot = rng.normal(size=icub.nv)
    vdot -= np.linalg.pinv(J) @ (J @ vdot - rows.b)
    for p in spec.points:
        acc = icub.point_jacobian(spec.frame, p) @ vdot + icub.point_drift(spec.frame, p)
        np.testing.assert_allclose(acc, 0.0, atol=1e-9)
    C = friction_pyramid(spec.friction, spec.facets, spec.normal)
    f = rng.normal(size=(n_points, 3))
    x = np.zeros(cons.n)
    x[rows.columns] = f.ravel()
    np.testing.assert_allclose(rows.G @ x, np.concatenate([C @ fi for fi in f]), atol=1e-15)
    assert np.all(rows.upper == 0.0) and np.all(rows.lower == -np.inf)
    expected = sum(
        icub.point_jacobian(spec.frame, p).T @ fi for p, fi in zip(spec.points, f, strict=True)
    )
    np.testing.assert_allclose(rows.force_map @ f.ravel(), expected, atol=1e-10)
    reading = term.read(x[rows.columns], ContactState(True))
    np.testing.assert_array_equal(reading.forces, f)
    world = np.array([icub.point_position(spec.frame, p) for p in spec.points])
    np.testing.assert_allclose(reading.points, world, atol=1e-12)
    assert term.force_weight(ContactState(True, 3.0)) == 3.0
    off = term.read(None, ContactState(False))
    assert off.points is None and off.forces.shape == (n_points, 3) and not off.forces.any()


def test_state_defaults_to_the_spec_and_refuses_bad_weights(icub: Robot) -> None:
    cps = icub.contact_points("l_foot")
    term = ContactTerm(ContactSpec("foot", cps.frame, cps.points, active=False))
    assert term.declare(None) == NOTHING and term.force_weight(None) == 1.0
    assert term.declare(ContactState(True)).forces == 3 * len(cps.points)
    for bad in (-1.0, np.inf, np.nan):
        with pytest.raises(CompileError, match="contact 'foot': weight must be ≥ 0"):
            term.force_weight(ContactState(True, bad))


@pytest.mark.parametrize("n_points", [4, 1])
def test_damping_brings_a_moving_contact_to_rest(
    icub: Robot, n_points: int, make_state: MakeState, term_rows: Callable[..., Any]
) -> None:
    """Damping K: any v̇ meeting the rows gives the frame (4 points: 6 rows) or each
    point (1 point: two moving points cannot both, their distance is fixed) the acceleration −K times its velocity — the layout's rows and
    PointContact.rows alike; K = 0 is eq. 5."""
    state = make_state(icub, 40 + n_points)  # a moving foot: v not in J's null space
    icub.update(state)
    cps = icub.contact_points("r_foot")
    K = 20.0
    spec = ContactSpec("foot", cps.frame, cps.points[:n_points], damping=K)
    layout, _ = term_rows(icub, [ContactTerm(spec)], [ContactState(True)], state)
    rows = layout.rows[1]
    J, b = rows.A[:, : icub.nv], rows.b
    reference = PointContact(spec).rows(icub)
    np.testing.assert_allclose(J, reference.J, atol=1e-12)
    np.testing.assert_allclose(b, -reference.drift, atol=1e-9)
    vdot = np.random.default_rng(n_points).normal(size=icub.nv)
    vdot -= np.linalg.pinv(J) @ (J @ vdot - b)
    if n_points == 4:
        v6 = icub.frame_velocity(spec.frame)
        acc6 = icub.frame_jacobian(spec.frame) @ vdot + icub.frame_drift(spec.frame)
        np.testing.assert_allclose(acc6, -K * v6, atol=1e-8)
        assert np.linalg.norm(v6) > 0.1  # the test moves the foot
    else:
        for p in spec.points:
            acc = icub.point_jacobian(spec.frame, p) @ vdot + icub.point_drift(spec.frame, p)
            vel = icub.point_velocity(spec.frame, p)
            np.testing.assert_allclose(acc, -K * vel, atol=1e-8)
    with pytest.raises(CompileError, match="damping"):
        ContactSpec("foot", cps.frame, cps.points, damping=-1.0)


@pytest.mark.parametrize(
    ("n_points", "collinear", "damping"), [(1, False, 0.0), (2, False, 0.0), (3, True, 5.0)]
)
def test_point_rows_filled_equal_the_point_contact_rows(
    icub: Robot,
    n_points: int,
    collinear: bool,
    damping: float,
    make_state: MakeState,
    term_rows: Callable[..., Any],
) -> None:
    """Point rows (1, 2 or 3 collinear points: no frame rows) at a moving state: the
    layout's J, right-hand side and force map are PointContact.rows' to rounding."""
    state = make_state(icub, 60 + n_points, speed=1.5)
    icub.update(state)
    cps = icub.contact_points("l_foot")
    points = cps.points[:n_points].copy()
    if collinear:
        points = np.array([points[0], 0.5 * (points[0] + points[1]), points[1]])
    spec = ContactSpec("foot", cps.frame, points, damping=damping)
    term = ContactTerm(spec)
    assert not term.model.frame_rows
    layout, _ = term_rows(icub, [term], [ContactState(True)], state)
    rows = layout.rows[1]
    ref = PointContact(spec).rows(icub)
    np.testing.assert_allclose(rows.A[:, : icub.nv], ref.J, rtol=0, atol=1e-13)
    np.testing.assert_allclose(-rows.b, ref.drift, rtol=1e-12, atol=1e-11)
    np.testing.assert_allclose(rows.force_map, ref.force_map, rtol=0, atol=1e-13)
    np.testing.assert_allclose(
        term.read(np.zeros(3 * n_points), None).points, ref.points, atol=1e-15
    )
    assert np.abs(ref.drift).max() > 1.0  # the state moves: the centripetal terms count
