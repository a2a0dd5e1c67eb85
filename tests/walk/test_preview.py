"""Kajita preview control on the cart-table model, against its own maths.

The gains are checked against the Riccati equation they solve, the law against
a direct solution of the finite-horizon LQ problem it claims to solve, and the
motion against the cart-table identities and the footstep plan it tracks.
"""

from __future__ import annotations

import numpy as np
import pytest

from lqpscen.errors import CompileError
from lqpscen.walk import (
    CartTableState,
    FootPose,
    Footprint,
    FootstepPlan,
    PreviewController,
    PreviewTracker,
    signed_distance,
)

ICUB_COM_HEIGHT = 0.53  # m, iCub standing with bent knees
ICUB_SOLE = Footprint(length=0.16, width=0.072)


def _plan(n_steps: int = 4, **kwargs: object) -> FootstepPlan:
    left = FootPose([0.0, 0.07, 0.0])
    right = FootPose([0.0, -0.07, 0.0])
    # The walk starts 1 s after the preview does: the CoM needs the lead to shift smoothly.
    options: dict[str, object] = {"step_length": 0.1, "step_width": 0.1, "start_time": 1.0}
    options.update(kwargs)
    return FootstepPlan.generate(left, right, n_steps=n_steps, **options)  # type: ignore[arg-type]


def _augmented(pc: PreviewController) -> tuple[np.ndarray, np.ndarray]:
    m = pc.model
    at = np.zeros((4, 4))
    at[0, 0] = 1.0
    at[0, 1:] = m.c @ m.a
    at[1:, 1:] = m.a
    bt = np.concatenate([[m.c @ m.b], m.b])
    return at, bt


@pytest.mark.parametrize("dt", [0.005, 0.001])
@pytest.mark.parametrize("com_height", [ICUB_COM_HEIGHT, 0.814])
def test_gains_solve_the_riccati_equation_and_stabilise(dt: float, com_height: float) -> None:
    pc = PreviewController(dt, com_height)
    g = pc.gains
    at, bt = _augmented(pc)
    p = g.riccati
    q = np.diag([g.q_e, g.q_x, g.q_x, g.q_x])
    pb = p @ bt
    residual = at.T @ p @ at - p - np.outer(at.T @ pb, at.T @ pb) / (g.r + bt @ pb) + q
    assert np.abs(residual).max() < 1e-9 * np.abs(p).max()
    # The closed-loop matrix is the one of the gains, and stable.
    k = np.concatenate([[g.integral], g.state])
    np.testing.assert_allclose(g.closed_loop, at - np.outer(bt, k), rtol=0, atol=1e-9)
    assert np.abs(np.linalg.eigvals(g.closed_loop)).max() < 1.0


@pytest.mark.parametrize("dt", [0.005, 0.001])
def test_preview_gains_decay_and_sum_to_shift_invariance(dt: float) -> None:
    pc = PreviewController(dt, ICUB_COM_HEIGHT, horizon=1.6)
    g = pc.gains
    assert pc.n_preview == round(1.6 / dt)
    assert g.preview[0] == pytest.approx(-g.integral, rel=1e-12)
    # By the end of a 1.6 s horizon the far future hardly matters any more.
    assert abs(g.preview[-1]) < 0.01 * abs(g.preview[0])
    assert np.abs(g.preview[-len(g.preview) // 10 :]).max() < 0.02 * np.abs(g.preview).max()
    # Shifting the CoM and the whole reference by a constant changes nothing:
    # G_x[0] + sum over all j of G_p(j) = 0 (the tail is the sum beyond N).
    total = g.state[0] + g.preview.sum() + g.tail
    assert abs(total) < 1e-9 * abs(g.state[0])


def test_weights_are_rescaled_to_the_period() -> None:
    """The same weights give the same continuous-time closed-loop poles at any period."""

    def poles(dt: float) -> np.ndarray:
        eig = np.linalg.eigvals(PreviewController(dt, ICUB_COM_HEIGHT).gains.closed_loop)
        return np.sort_complex(np.log(eig.astype(complex)) / dt)

    coarse, fine = poles(0.005), poles(0.001)
    np.testing.assert_allclose(fine, coarse, rtol=0.05)


def _direct_lq_first_increment(
    pc: PreviewController, state: CartTableState, window: np.ndarray, axis: int
) -> float:
    """First jerk increment of the finite-horizon LQ problem, solved as least squares.

    Decision du_0..du_{N-1}; X_{i+1} = At X_i + Bt du_i - I1 dr_i with
    dr_i = r_{i+1} - r_i; cost sum_{i<N} X_i' Q X_i + R du_i^2 + X_N' P X_N,
    where P (the infinite-horizon cost-to-go) is exact because the reference
    holds after the window.
    """
    g = pc.gains
    n = pc.n_preview
    at, bt = _augmented(pc)
    x, xp = state.x[:, axis], state.x_previous[:, axis]
    r = window[:, axis]
    x0 = np.concatenate([[pc.model.c @ x - r[0]], x - xp])
    dr = np.diff(r[: n + 1])
    s_mat = np.zeros((4 * (n + 1), n))
    s_vec = np.zeros(4 * (n + 1))
    s_vec[:4] = x0
    for i in range(n):
        rows, prev = slice(4 * (i + 1), 4 * (i + 2)), slice(4 * i, 4 * (i + 1))
        s_mat[rows] = at @ s_mat[prev]
        s_mat[rows, i] += bt
        s_vec[rows] = at @ s_vec[prev]
        s_vec[4 * (i + 1)] -= dr[i]
    q = np.diag([g.q_e, g.q_x, g.q_x, g.q_x])
    w = np.zeros((4 * (n + 1), 4 * (n + 1)))
    for i in range(n):
        w[4 * i : 4 * (i + 1), 4 * i : 4 * (i + 1)] = q
    w[4 * n :, 4 * n :] = g.riccati
    hessian = s_mat.T @ w @ s_mat + g.r * np.eye(n)
    du = np.linalg.solve(hessian, -s_mat.T @ w @ s_vec)
    return float(du[0])


@pytest.mark.parametrize("k0", [40, 95, 170])
def test_step_is_the_first_move_of_the_optimal_lq_sequence(k0: int) -> None:
    pc = PreviewController(0.01, ICUB_COM_HEIGHT, horizon=0.8)
    plan = _plan(n_steps=3, start_time=0.2)
    tracker = PreviewTracker(pc, plan, 0.0)
    for _ in range(k0):
        tracker.step()
    state = tracker.state
    assert np.abs(state.com_velocity).max() > 1e-3  # a generic, moving state
    window = tracker.window(tracker.k)
    out = pc.step(state, window)
    for axis in (0, 1):
        du = _direct_lq_first_increment(pc, state, window, axis)
        increment = out.jerk[axis] - state.jerk_previous[axis]
        assert increment == pytest.approx(du, rel=1e-6, abs=1e-9 * abs(out.jerk[axis]) + 1e-9)


def test_constant_reference_draws_the_com_onto_it() -> None:
    pc = PreviewController(0.005, ICUB_COM_HEIGHT)
    state = CartTableState.at_rest([0.03, -0.02])
    window = np.zeros((pc.window_length, 2))
    errors = []
    for _ in range(int(4.0 / pc.dt)):
        out = pc.step(state, window)
        state = out.state
        errors.append(np.abs(out.zmp_error).max())
    np.testing.assert_allclose(state.com, 0.0, atol=1e-5)
    np.testing.assert_allclose(state.com_velocity, 0.0, atol=1e-5)
    assert errors[-1] < 1e-5
    assert errors[0] == pytest.approx(0.03)


def test_com_at_rest_on_a_constant_reference_stays_put_anywhere() -> None:
    pc = PreviewController(0.001, ICUB_COM_HEIGHT)
    centre = np.array([5.0, -3.0])
    out = pc.step(CartTableState.at_rest(centre), np.tile(centre, (pc.window_length, 1)))
    np.testing.assert_allclose(out.jerk, 0.0, atol=1e-9)
    np.testing.assert_allclose(out.state.com, centre, rtol=0, atol=1e-15)


def _walk(pc: PreviewController, plan: FootstepPlan, t0: float, t_end: float) -> dict:
    tracker = PreviewTracker(pc, plan, t0)
    rows: dict[str, list] = {
        "t": [], "com": [], "vel": [], "acc": [], "zmp": [], "ref": [], "jerk": []
    }  # fmt: skip
    while tracker.time < t_end:
        t, state = tracker.time, tracker.state
        ref = tracker.window(tracker.k)[0]
        out = tracker.step()
        rows["t"].append(t)
        rows["com"].append(state.com.copy())
        rows["vel"].append(state.com_velocity.copy())
        rows["acc"].append(state.com_acceleration.copy())
        rows["zmp"].append(out.zmp)
        rows["ref"].append(ref)
        rows["jerk"].append(out.jerk)
    return {k: np.array(v) for k, v in rows.items()}


def test_walk_zmp_stays_in_the_feet_and_the_com_stops_centred() -> None:
    pc = PreviewController(0.001, ICUB_COM_HEIGHT, horizon=1.6)
    plan = _plan(n_steps=4)
    run = _walk(pc, plan, 0.0, plan.end_time + 0.5)
    np.testing.assert_allclose(run["ref"], plan.zmp_reference(run["t"]), atol=1e-12)
    error = np.abs(run["zmp"] - run["ref"]).max()
    assert error < 2e-3
    margins = [
        signed_distance(z, plan.support_polygon(t, ICUB_SOLE))
        for t, z in zip(run["t"][::5], run["zmp"][::5], strict=True)
    ]
    # The sole is 72 mm wide: its centre has 36 mm of margin, the model ZMP nearly all of it.
    assert min(margins) > 0.030
    # The CoM sways between the feet (soles at y = +-0.07 m standing), never beyond them.
    assert np.abs(run["com"][:, 1]).max() < 0.07
    np.testing.assert_allclose(run["com"][-1], plan.final_centre, atol=1e-3)
    assert np.abs(run["vel"][-1]).max() < 2e-3
    assert plan.final_centre[0] == pytest.approx(0.3)


def test_narrower_steps_make_the_com_sway_less() -> None:
    """The paper's remark: feet closer together during the walk, less CoM sway."""
    pc = PreviewController(0.005, ICUB_COM_HEIGHT)

    def sway(step_width: float) -> float:
        plan = _plan(n_steps=6, step_width=step_width)
        run = _walk(pc, plan, 0.0, plan.end_time)
        switches = plan.contact_switches()
        middle = (run["t"] > switches[1].time) & (run["t"] < switches[-2].time)
        return float(np.ptp(run["com"][middle, 1]))

    wide, narrow = sway(0.14), sway(0.09)
    assert narrow < 0.8 * wide
    assert narrow > 0.0


def test_cart_table_identity_holds_on_the_trajectory() -> None:
    """ZMP = c - (z/g) c'' along the path, c'' recovered from the CoM positions alone.

    With a jerk held constant over each period the path is a cubic spline, so the
    central differences are exact up to the jerk terms:
    (c_{k+1} - c_{k-1}) / 2T = c'_k + (u_k + u_{k-1}) T^2 / 12 and
    (c_{k+1} - 2 c_k + c_{k-1}) / T^2 = c''_k + (u_k - u_{k-1}) T / 6.
    """
    pc = PreviewController(0.001, ICUB_COM_HEIGHT)
    plan = _plan(n_steps=3)
    run = _walk(pc, plan, 0.0, plan.end_time)
    c, u, dt = run["com"], run["jerk"], pc.dt
    vel = (c[2:] - c[:-2]) / (2.0 * dt) - (u[1:-1] + u[:-2]) * dt**2 / 12.0
    acc = (c[2:] - 2.0 * c[1:-1] + c[:-2]) / dt**2 - (u[1:-1] - u[:-2]) * dt / 6.0
    np.testing.assert_allclose(run["vel"][1:-1], vel, atol=1e-10)
    np.testing.assert_allclose(run["acc"][1:-1], acc, atol=1e-7)
    zmp = c[1:-1] - ICUB_COM_HEIGHT / 9.81 * acc
    np.testing.assert_allclose(run["zmp"][1:-1], zmp, atol=1e-8)
    # Plain finite differences agree to the size of the jerk terms.
    acc_fd = (c[2:] - 2.0 * c[1:-1] + c[:-2]) / dt**2
    assert np.abs(acc_fd - run["acc"][1:-1]).max() < np.abs(u).max() * dt / 3.0 + 1e-7


def test_mean_acceleration_reproduces_the_model_velocity() -> None:
    pc = PreviewController(0.001, ICUB_COM_HEIGHT)
    plan = _plan(n_steps=2)
    tracker = PreviewTracker(pc, plan, 0.0)
    for _ in range(700):
        before = tracker.state
        out = tracker.step()
        np.testing.assert_allclose(
            out.state.com_velocity, before.com_velocity + out.com_acceleration * pc.dt, atol=1e-12
        )
        np.testing.assert_array_equal(out.com, before.com)
        np.testing.assert_array_equal(out.com_velocity, before.com_velocity)


def test_measured_feedback_walks_against_a_push_with_a_wrong_com_height() -> None:
    """Closing the loop on a plant whose CoM is 10% higher and pushed by a constant force.

    The plant's CoM acceleration is the commanded one plus ``f/m``; its contact
    ZMP is ``c - (z_p/g) (c'' - f/m)``. The tracker is re-initialised from the
    measured CoM and velocity every step. The ZMP stays in the feet, and at rest
    the CoM leans into the push by ``(z_c/g) f/m`` while the contact ZMP ends at
    the centre of the feet (off only by the height error's share).
    """
    pc = PreviewController(0.001, ICUB_COM_HEIGHT)
    plan = _plan(n_steps=4)
    tracker = PreviewTracker(pc, plan, 0.0)
    c = plan.initial_centre.copy()
    v = np.zeros(2)
    push = np.array([0.02, 0.05])  # f/m, m/s^2
    plant_height = 1.1 * ICUB_COM_HEIGHT
    margins = []
    while tracker.time < plan.end_time + 1.5:
        t = tracker.time
        out = tracker.step(measured_com=c, measured_velocity=v)
        a = out.com_acceleration + push
        zmp = c - plant_height / 9.81 * (a - push)
        if tracker.k % 10 == 0:
            margins.append(signed_distance(zmp, plan.support_polygon(t, ICUB_SOLE)))
        c = c + v * pc.dt + 0.5 * a * pc.dt**2
        v = v + a * pc.dt
    lean = ICUB_COM_HEIGHT / 9.81 * push
    np.testing.assert_allclose(c, plan.final_centre - lean, atol=5e-4)
    np.testing.assert_allclose(zmp, plan.final_centre, atol=1e-3)
    assert np.abs(v).max() < 2e-3
    assert min(margins) > 0.02


def test_bad_window_and_parameters_are_rejected() -> None:
    pc = PreviewController(0.01, ICUB_COM_HEIGHT, horizon=0.5)
    with pytest.raises(CompileError, match=r"\(51, 2\)"):
        pc.step(CartTableState.at_rest([0, 0]), np.zeros((10, 2)))
    with pytest.raises(CompileError, match="com_height"):
        PreviewController(0.01, -0.5)
    with pytest.raises(CompileError, match="horizon"):
        PreviewController(0.01, 0.5, horizon=0.001)
    with pytest.raises(CompileError, match="measured CoM"):
        PreviewTracker(pc, _plan(), 0.0).step(measured_com=[0, 0])
