"""The QP value object and the PIQP back-end: analytic optima, save/load replay,
in-place updates, screening, and every failure path raising SolverError."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lqpscen.errors import CompileError, SolverError
from lqpscen.solve import QP, Solver, SolverSettings

INF = np.inf


def simplex_qp(a: np.ndarray) -> QP:
    """min ½‖x − a‖² s.t. Σx = 1, x ≥ 0 (the Euclidean projection onto the simplex)."""
    n = a.size
    return QP(
        P=np.eye(n),
        c=-a,
        A=np.ones((1, n)),
        b=np.ones(1),
        G=np.zeros((0, n)),
        h_l=np.zeros(0),
        h_u=np.zeros(0),
        x_l=np.zeros(n),
        x_u=np.full(n, INF),
        blocks={"x": slice(0, n)},
        meta={"level": "simplex"},
    )


def simplex_projection(a: np.ndarray) -> np.ndarray:
    """Closed form (Held et al.): x = max(a − θ, 0) with θ from the sorted values."""
    u = np.sort(a)[::-1]
    css = np.cumsum(u)
    k = np.nonzero(u * np.arange(1, a.size + 1) > css - 1)[0][-1]
    theta = (css[k] - 1) / (k + 1.0)
    return np.maximum(a - theta, 0.0)


@pytest.mark.parametrize("backend", ["dense", "sparse"])
@pytest.mark.parametrize("screening", [True, False])
def test_simplex_projection_matches_closed_form(backend: str, screening: bool) -> None:
    rng = np.random.default_rng(3)
    solver = Solver(SolverSettings(backend=backend, screening=screening), "simplex")  # type: ignore[arg-type]
    for _ in range(5):
        a = rng.normal(size=7)
        res = solver.solve(simplex_qp(a))
        assert res.status == "solved"
        np.testing.assert_allclose(res.x, simplex_projection(a), atol=1e-7)
    # same dimensions/pattern: set up once and updated in place (never, if the
    # screening answered every problem)
    assert solver.setups <= 1 and (screening or solver.setups == 1)


def test_screening_takes_the_kkt_path_when_nothing_is_active() -> None:
    # interior optimum: a already on the simplex with positive entries
    a = np.array([0.2, 0.3, 0.5])
    solver = Solver(SolverSettings(), "screen")
    res = solver.solve(simplex_qp(a))
    assert res.method == "kkt" and res.iterations == 0
    np.testing.assert_allclose(res.x, a, atol=1e-12)


def test_screening_adds_violated_bounds_and_releases_pulling_ones() -> None:
    """The equality-only optimum of b's projection has a negative entry: the screening
    holds that bound next and finds the exact optimum without PIQP; when the target
    then moves so that the bound no longer pushes, its multiplier has the wrong sign
    and the screening releases it."""
    solver = Solver(SolverSettings(), "steps")
    b = np.array([1.5, 0.2, -0.9])
    res = solver.solve(simplex_qp(b))
    assert res.method == "kkt" and res.iterations == 0
    np.testing.assert_allclose(res.x, simplex_projection(b), atol=1e-12)
    assert res.x[2] == 0.0  # held at its bound exactly
    c = np.array([0.1, 0.2, 0.6])  # interior optimum: the bound held before must go
    res = solver.solve(simplex_qp(c))
    assert res.method == "kkt" and res.iterations == 0
    np.testing.assert_allclose(res.x, c + (1.0 - c.sum()) / 3.0, atol=1e-12)
    assert solver.setups == 0


def test_screening_leaves_to_piqp_what_its_few_steps_do_not_find() -> None:
    """Many bounds active at once, found one refinement at a time, exhaust the
    screening's attempts: PIQP decides, and its answer is still the optimum."""
    rng = np.random.default_rng(11)
    hard = 0
    for _ in range(20):
        a = rng.normal(size=40) * np.linspace(0.1, 3.0, 40)
        solver = Solver(SolverSettings(), "many")
        res = solver.solve(simplex_qp(a))
        # PIQP within its tolerance, the screening's KKT solve exactly
        atol = 1e-6 if res.method == "piqp" else 1e-12
        np.testing.assert_allclose(res.x, simplex_projection(a), atol=atol)
        hard += res.method == "piqp"
    assert hard > 0


def test_save_load_round_trip_resolves_to_the_same_x(tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    n = 12
    L = rng.normal(size=(n, n))
    qp = QP(
        P=L @ L.T + np.eye(n),
        c=rng.normal(size=n),
        A=rng.normal(size=(3, n)),
        b=rng.normal(size=3),
        G=rng.normal(size=(5, n)),
        h_l=np.full(5, -INF),
        h_u=rng.uniform(0.1, 1.0, size=5),
        x_l=np.full(n, -2.0),
        x_u=np.full(n, 2.0),
        blocks={"vdot": slice(0, 8), "f/foot": slice(8, 12)},
        meta={"level": "level 0", "time": np.float64(1.5), "tasks": ["com", "hand"]},
    )
    x1 = Solver(SolverSettings(screening=False)).solve(qp).x
    path = qp.save(tmp_path / "step")
    assert path.name == "step.npz" and path.exists()
    loaded = QP.load(path)
    assert loaded.blocks == qp.blocks
    assert loaded.meta == {"level": "level 0", "time": 1.5, "tasks": ["com", "hand"]}
    for key in ("P", "c", "A", "b", "G", "h_l", "h_u", "x_l", "x_u"):
        np.testing.assert_array_equal(getattr(loaded, key), getattr(qp, key))
    x2 = Solver(SolverSettings(screening=False)).solve(loaded).x
    np.testing.assert_array_equal(x1, x2)


def test_unreadable_qp_file_raises_solver_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip file")
    with pytest.raises(SolverError, match="cannot read QP file"):
        QP.load(bad)


@pytest.mark.parametrize("key", ["P", "c", "A", "G", "b"])
def test_non_finite_input_is_refused_before_solving(key: str) -> None:
    qp = simplex_qp(np.array([0.1, 0.2, 0.7]))
    if key == "G":
        qp.G, qp.h_l, qp.h_u = np.ones((1, 3)), np.array([-INF]), np.array([1.0])
    getattr(qp, key).flat[0] = np.nan
    solver = Solver(SolverSettings(screening=False))
    with pytest.raises(SolverError) as info:
        solver.solve(qp)
    assert info.value.status == "non_finite_input"
    assert info.value.problem is qp
    assert key in str(info.value)
    assert solver.setups == 0  # PIQP never saw it


def test_nan_bound_is_refused() -> None:
    qp = simplex_qp(np.array([0.1, 0.2, 0.7]))
    qp.x_u[1] = np.nan
    with pytest.raises(SolverError, match="x_u has NaN"):
        Solver().solve(qp)


def test_infeasible_qp_raises_with_status_and_problem() -> None:
    # x ≥ 0 (bounds), Σx = 1 and Σx ≤ 0.5: empty
    qp = simplex_qp(np.array([0.1, 0.2, 0.7]))
    qp.G, qp.h_l, qp.h_u = np.ones((1, 3)), np.array([-INF]), np.array([0.5])
    qp.meta["level"] = "level 2"
    with pytest.raises(SolverError) as info:
        Solver(SolverSettings(), "level 2").solve(qp)
    assert info.value.status == "primal_infeasible"
    assert info.value.problem is qp
    assert "level 2" in str(info.value) and "primal_infeasible" in str(info.value)


def test_rows_with_two_infinite_bounds_are_left_out(capfd: pytest.CaptureFixture[str]) -> None:
    qp = simplex_qp(np.array([2.0, -1.0, 0.3]))
    qp.G = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 1.0]])
    qp.h_l = np.array([-INF, -INF])
    qp.h_u = np.array([INF, 0.5])
    res = Solver(SolverSettings(screening=False)).solve(qp)
    out = capfd.readouterr()
    assert "zero" not in (out.out + out.err).lower()  # PIQP's warning about such rows
    # with x2 + x3 ≤ 0.5 inactive at the simplex projection of a
    np.testing.assert_allclose(res.x, simplex_projection(qp.c * -1), atol=1e-7)


def test_shape_mismatch_is_reported() -> None:
    qp = simplex_qp(np.array([0.1, 0.2, 0.7]))
    qp.A = np.ones((1, 4))
    with pytest.raises(SolverError, match="A has shape"):
        Solver().solve(qp)


def test_unknown_setting_is_rejected_with_the_valid_names() -> None:
    with pytest.raises(CompileError) as info:
        SolverSettings.from_mapping({"eps_ab": 1e-6})
    msg = str(info.value)
    assert "unknown solver setting 'eps_ab'" in msg
    assert "did you mean 'eps_abs'" in msg
    for name in SolverSettings.names():
        assert name in msg


def test_bad_setting_values_are_rejected() -> None:
    with pytest.raises(CompileError, match="backend"):
        SolverSettings.from_mapping({"backend": "qpoases"})
    with pytest.raises(CompileError, match="eps_abs"):
        SolverSettings.from_mapping({"eps_abs": -1.0})
    with pytest.raises(CompileError, match="max_iter"):
        SolverSettings.from_mapping({"max_iter": 2.5})
    with pytest.raises(CompileError, match="screening"):
        SolverSettings.from_mapping({"screening": "yes"})
    with pytest.raises(CompileError, match="valid backends: dense, sparse"):
        SolverSettings(backend="osqp")  # type: ignore[arg-type]
    assert SolverSettings.from_mapping({"backend": "sparse", "max_iter": 50}).max_iter == 50


def test_max_iter_reached_raises() -> None:
    rng = np.random.default_rng(1)
    qp = simplex_qp(rng.normal(size=20))
    with pytest.raises(SolverError) as info:
        Solver(SolverSettings(max_iter=1, screening=False)).solve(qp)
    assert info.value.status == "max_iter_reached"


def test_active_set_screening_reuses_the_previous_active_set() -> None:
    """Slowly moving projections keep their active bounds: once the first problem's
    set is found (by the screening's active-set steps), the later ones start from it,
    hold those bounds as equalities and find the exact optimum at once."""
    solver = Solver(SolverSettings(), "moving")
    a = np.array([1.2, 0.5, -0.8, 0.1, -0.3])
    methods = []
    for k in range(6):
        ak = a + 0.001 * k
        res = solver.solve(simplex_qp(ak))
        methods.append(res.method)
        # PIQP within its tolerance; the screening's KKT solve exactly
        np.testing.assert_allclose(res.x, simplex_projection(ak), atol=1e-12)
    assert methods == ["kkt"] * 6
    # the first problem needed active-set steps; the later ones start from its set
    assert solver.screened == 6


def random_qp(rng: np.random.Generator, n: int = 10) -> QP:
    L = rng.normal(size=(n, n))
    G = rng.normal(size=(6, n))
    return QP(
        P=L @ L.T + 0.1 * np.eye(n),
        c=rng.normal(size=n) * 3,
        A=rng.normal(size=(2, n)),
        b=rng.normal(size=2),
        G=G,
        h_l=np.where(rng.random(6) < 0.5, -INF, -rng.uniform(0, 1, 6)),
        h_u=rng.uniform(0, 1, 6),
        x_l=np.where(rng.random(n) < 0.5, -INF, -rng.uniform(0, 1, n)),
        x_u=np.where(rng.random(n) < 0.5, INF, rng.uniform(0, 1, n)),
    )


@pytest.mark.parametrize("seed", range(25))
def test_screening_never_accepts_a_wrong_point(seed: int) -> None:
    """Random QPs, each solved right after a perturbed neighbour (so that a stale
    active set is tried first): the screened answer is PIQP's answer."""
    rng = np.random.default_rng(seed)
    qp = random_qp(rng)
    neighbour = QP(
        **{k: getattr(qp, k).copy() for k in ("P", "A", "b", "G", "h_l", "h_u", "x_l", "x_u")},
        c=qp.c + rng.normal(size=qp.n),
    )
    screened = Solver(SolverSettings())
    try:
        screened.solve(neighbour)
        res = screened.solve(qp)
    except SolverError as exc:  # an infeasible draw: PIQP must say so too
        with pytest.raises(SolverError):
            Solver(SolverSettings(screening=False)).solve(qp)
        assert exc.status.endswith("infeasible")
        return
    ref = Solver(SolverSettings(screening=False)).solve(qp)
    np.testing.assert_allclose(res.x, ref.x, atol=2e-5 * max(1.0, np.abs(ref.x).max()))
    assert res.objective == pytest.approx(ref.objective, rel=1e-6, abs=1e-6)


def test_screening_factors_p_once_for_all_the_sets_it_tries(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A problem whose optimum needs active-set steps (the equality-only optimum breaks
    a bound): several sets are tried, and P is factored once for all of them."""
    import lqpscen.solve.piqp_solver as backend

    calls = {"potrf": 0, "screen": 0}
    potrf, screen = backend._potrf, Solver._screen

    def counting_potrf(*args: object, **kwargs: object) -> object:
        calls["potrf"] += 1
        return potrf(*args, **kwargs)

    def counting_screen(self: Solver, *args: object) -> object:
        calls["screen"] += 1
        return screen(self, *args)  # type: ignore[arg-type]

    monkeypatch.setattr(backend, "_potrf", counting_potrf)
    monkeypatch.setattr(Solver, "_screen", counting_screen)
    b = np.array([1.5, 0.2, -0.9, -0.4])
    res = Solver(SolverSettings(), "steps").solve(simplex_qp(b))
    assert res.method == "kkt"
    np.testing.assert_allclose(res.x, simplex_projection(b), atol=1e-12)
    assert calls["screen"] >= 2 and calls["potrf"] == 1


@pytest.mark.parametrize("screening", [True, False])
@pytest.mark.parametrize("least", [2e-6, 2e-4])
def test_the_solution_moves_continuously_as_a_bound_is_released(
    screening: bool, least: float
) -> None:
    """Along a path of the linear term ``c(s)`` a bound ``x₀ ≤ u`` held at the start is
    released at the end, with the screening's warm start as in the controller. Every
    sample is the closed-form optimum — the unconstrained ``x* = −P⁻¹c`` while
    ``x*₀ ≤ u``, else ``x* − P⁻¹e₀ (x*₀ − u) / (P⁻¹)₀₀`` — which is continuous in ``s``
    (both branches agree where ``x*₀ = u``): no step where the bound releases is larger
    than the path's steps on either side. The steps obey the Lipschitz bound of a strictly
    convex QP, ``‖Δx‖ ≤ ‖Δc‖ / λ_min(P)`` (from the optimality conditions of two
    neighbouring problems, ``λ_min ‖Δx‖² ≤ Δxᵀ P Δx ≤ ‖Δc‖ ‖Δx‖``): with a small
    ``least`` (λ_min, 2 α_v in a level whose tasks leave joints free) a continuous
    solution may still be a steep one (docs/simulation.md, "balance_momentum")."""
    rng = np.random.default_rng(11)
    n = 6
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    P = (Q * np.array([least, 0.5, 1.0, 2.0, 4.0, 8.0])) @ Q.T
    P = 0.5 * (P + P.T)
    Pinv = np.linalg.inv(P)
    lam_min = float(np.linalg.eigvalsh(P)[0])
    u = 1.0
    x_start, x_end = rng.normal(size=n), rng.normal(size=n)
    x_start[0], x_end[0] = u + 1.0, u - 1.0  # x*₀ from u + 1 to u − 1
    c0, c1 = -P @ x_start, -P @ x_end
    x_u = np.full(n, INF)
    x_u[0] = u
    G = rng.normal(size=(1, n))  # one general row, never binding
    solver = Solver(SolverSettings(screening=screening, eps_abs=1e-10, eps_rel=1e-11), "path")
    xs, exact, cs = [], [], []
    # 200 samples step over the release itself (s = 1/2), a degenerate point (zero
    # multiplier on a held bound) where PIQP's interior point stops up to 2e-3 away
    for s in np.linspace(0.0, 1.0, 200):
        c = (1 - s) * c0 + s * c1
        qp = QP(
            P=P, c=c, A=np.zeros((0, n)), b=np.zeros(0), G=G, h_l=np.full(1, -1e6),
            h_u=np.full(1, 1e6), x_l=np.full(n, -INF), x_u=x_u,
        )  # fmt: skip
        xs.append(solver.solve(qp).x)
        free = -Pinv @ c
        over = max(free[0] - u, 0.0)
        exact.append(free - Pinv[:, 0] * over / Pinv[0, 0])
        cs.append(c)
    x, x_ref = np.array(xs), np.array(exact)
    # a point whose optimality residual is r is within r / λ_min of the optimum; PIQP's
    # residuals are eps_abs relative to the data (‖c‖ ~ 10² here)
    tol = 1e-8 / lam_min
    assert x[0, 0] == pytest.approx(u, abs=tol) and x[-1, 0] < u - 0.5  # held, released
    np.testing.assert_allclose(x, x_ref, atol=tol)
    dx = np.linalg.norm(np.diff(x, axis=0), axis=1)
    held = x_ref[1:, 0] >= u - 1e-12
    assert held[:50].all() and not held[-50:].any()
    assert dx.max() <= max(dx[held].max(), dx[~held].max()) + 2 * tol
    assert np.all(dx <= np.linalg.norm(np.diff(cs, axis=0), axis=1) / lam_min + 2 * tol)
