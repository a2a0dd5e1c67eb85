"""Dependent kinematic equalities (lqpscen.qp.reduction): the reduced rows span the same
directions, are consistent (the least-squares set of the original rows), leave the rows
with forces untouched; and a robot whose thighs rest on a seat while its feet are on the
ground — 18 contact rows of rank 17 — gets a solved QP."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from lqpscen.constraints import ContactSpec
from lqpscen.model import Robot
from lqpscen.qp import Controller, ControllerSettings
from lqpscen.qp.reduction import KinematicRows, reduce_kinematic_rows


def _system(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, int]:
    """6 rows with forces (nv = 8, 4 force columns) on top of 7 kinematic rows of rank 5,
    with an inconsistent right-hand side."""
    nv, nf = 8, 4
    dyn = rng.normal(size=(6, nv + nf))
    K = rng.normal(size=(5, nv))
    K = np.vstack((K, rng.normal(size=(2, 5)) @ K))  # two dependent rows
    A = np.vstack((dyn, np.hstack((K, np.zeros((7, nf))))))
    b = rng.normal(size=13)
    return A, b, nv


def test_full_rank_rows_are_left_alone() -> None:
    rng = np.random.default_rng(1)
    A = np.hstack((rng.normal(size=(7, 8)), np.zeros((7, 3))))
    assert reduce_kinematic_rows(A, rng.normal(size=7), 8) is None
    # more rows than velocities: necessarily dependent
    A = np.hstack((rng.normal(size=(9, 8)), np.zeros((9, 3))))
    assert reduce_kinematic_rows(A, rng.normal(size=9), 8) is not None


def test_dependent_rows_become_independent_and_consistent() -> None:
    rng = np.random.default_rng(2)
    A, b, nv = _system(rng)
    reduced = reduce_kinematic_rows(A, b, nv)
    assert reduced is not None
    A2, b2 = reduced
    assert A2.shape == (11, A.shape[1])
    np.testing.assert_array_equal(A2[:6], A[:6])  # the rows with forces, exactly
    np.testing.assert_array_equal(b2[:6], b[:6])
    K, k = A[6:, :nv], b[6:]
    R, r = A2[6:, :nv], b2[6:]
    assert not A2[6:, nv:].any()
    assert np.linalg.matrix_rank(A2) == 11  # full row rank
    # the same row space as K
    assert np.linalg.matrix_rank(np.vstack((K, R))) == 5
    # the reduced set is the least-squares set of K x = k: its minimum-norm point is
    # K's pseudo-inverse solution, and the original rows' residual there is orthogonal
    # to K's range (the normal equations)
    x = np.linalg.lstsq(R, r, rcond=None)[0]
    np.testing.assert_allclose(x, np.linalg.pinv(K) @ k, atol=1e-12)
    np.testing.assert_allclose(K.T @ (K @ x - k), 0.0, atol=1e-12)
    assert np.linalg.norm(K @ x - k) > 1e-3  # the original rows had no solution


def test_a_robot_on_a_seat_and_its_feet_gets_a_solved_qp(
    icub: Robot, scene_factory: Callable[..., Any]
) -> None:
    scene = scene_factory(icub, 21)
    r = icub
    r.update(scene.state)
    # one point under each upper leg, where the thigh is now: the feet, the thighs and
    # the legs' joints leave the pelvis one motion (tilting about the hip axis)
    thighs = []
    for link in ("l_upper_leg", "r_upper_leg"):
        thighs.append(ContactSpec(f"seat_{link}", link, np.array([[-0.05, 0.0, 0.05]])))
    ctrl = Controller(
        r, [*scene.contacts, *thighs], settings=ControllerSettings(mode="weighted", dt=1e-3)
    )
    levels = [[(scene.com.evaluate(r, 0.0), 10.0), (scene.posture.evaluate(r, 0.0), 0.01)]]
    sol = ctrl.solve(scene.state, levels)
    assert sol.levels[0].status == "solved"
    assert ctrl.eom_residual(sol) < 1e-8 * np.abs(r.h).max()
    K = np.vstack(
        [r.frame_jacobian(f) for f in ("l_foot", "r_foot")]
        + [r.point_jacobian(c.frame, c.points[0]) for c in thighs]
    )
    assert K.shape[0] == 18 and np.linalg.matrix_rank(K, tol=1e-8) == 17
    # the contact points' accelerations are the least-squares ones of the rows: the
    # normal equations Kᵀ (K v̇ + drift) = 0 hold, while the rows themselves cannot
    drift = np.concatenate(
        [r.frame_drift(f) for f in ("l_foot", "r_foot")]
        + [r.point_drift(c.frame, c.points[0]) for c in thighs]
    )
    np.testing.assert_allclose(K.T @ (K @ sol.vdot + drift), 0.0, atol=1e-6)


def _kinematic_system(K: np.ndarray, nf: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """``K`` (kinematic rows) under 2 rows with forces, as the layout stacks them."""
    nv = K.shape[1]
    dyn = np.hstack((np.ones((2, nv)), np.ones((2, nf))))
    A = np.vstack((dyn, np.hstack((K, np.zeros((K.shape[0], nf))))))
    return A, np.arange(A.shape[0], dtype=float)


def test_kinematic_rows_reuse_a_decision_only_where_the_function_makes_it() -> None:
    """Rows moving towards a dependent set (their last row tends to a combination of
    the others): at every step KinematicRows gives what reduce_kinematic_rows gives,
    and every step it decided by its perturbation bound is one the function finds of
    full rank; the bound decides the early steps and stops well before the rows
    become dependent."""
    rng = np.random.default_rng(4)
    nv = 10
    K0 = rng.normal(size=(6, nv))
    target = K0.copy()
    target[5] = K0[:5].T @ rng.normal(size=5)  # rank 5 at s = 1
    rows = KinematicRows()
    certified_at = []
    for s in np.linspace(0.0, 1.0, 201):
        A, b = _kinematic_system((1.0 - s) * K0 + s * target)
        before = rows.certified
        got = rows(A, b, nv)
        ref = reduce_kinematic_rows(A, b, nv)
        assert (got is None) == (ref is None)
        if got is not None and ref is not None:
            np.testing.assert_array_equal(got[0], ref[0])
            np.testing.assert_array_equal(got[1], ref[1])
        if rows.certified > before:
            assert ref is None
            certified_at.append(s)
    assert certified_at and certified_at[0] < 0.05  # reused from the second step on
    assert max(certified_at) < 0.999  # never up to the dependent rows
    assert reduce_kinematic_rows(*_kinematic_system(target), nv) is not None


def test_kinematic_rows_on_the_robot_are_certified_while_it_moves(
    icub: Robot, scene_factory: Callable[..., Any]
) -> None:
    """Both feet's rows (12) along a short motion of the robot: decided by the bound
    after the first step, and the controller's QPs are those of the function's rows
    (None: the rows kept as they are)."""
    scene = scene_factory(icub, 5)
    ctrl = Controller(icub, scene.contacts, settings=ControllerSettings(mode="weighted"))
    state = scene.state
    for k in range(5):
        state.q[7:] += 1e-3 * k  # the joints move a little at every step
        icub.update(state)
        levels = [[(scene.com.evaluate(icub, 0.0), 10.0), (scene.posture.evaluate(icub, 0.0), 0.1)]]
        sol = ctrl.solve(state, levels)
        cons_A = sol.qps[0].A
        assert reduce_kinematic_rows(cons_A, sol.qps[0].b, icub.nv) is None
        assert cons_A.shape[0] == 18  # eq. 1's 6 base rows and the feet's 12, unreduced
    assert ctrl._kinematic.certified == 4
