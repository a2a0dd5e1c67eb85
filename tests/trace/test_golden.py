"""Golden traces: the update/check workflow, and the stability of the default tolerances
across PIQP builds, last-bit perturbations and chaotic amplification."""

from __future__ import annotations

import importlib
import math
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from lqpscen.errors import TraceError
from lqpscen.trace import DEFAULT_TOLERANCES, Trace, check_golden, run_golden, update_golden
from lqpscen.trace.diff import load_tolerances
from lqpscen.trace.golden import TOLERANCE_FILE
from lqpscen.trace.synthetic import synthetic_trace


def _edited(trace: Trace, edits: dict[str, np.ndarray]) -> Trace:
    data = {c: trace.array(c).copy() for c in trace.columns}
    data.update(edits)
    return Trace(data, trace.metadata, trace.events)


@pytest.fixture(scope="module")
def trace() -> Trace:
    return synthetic_trace(steps=1500)


def test_update_then_check_passes(tmp_path: Path, trace: Trace) -> None:
    missing = check_golden(trace, tmp_path, "stand")
    assert missing.status == "missing" and missing.exit_code == 1
    assert "--update" in missing.explain()

    text = update_golden(trace, tmp_path, "stand")
    assert f"stand: created golden trace {tmp_path / 'stand.parquet'} (1500 steps" in text
    assert f"wrote default tolerances to {tmp_path / TOLERANCE_FILE}" in text
    assert load_tolerances(tmp_path / TOLERANCE_FILE) == DEFAULT_TOLERANCES

    stored = Trace.load(tmp_path / "stand.parquet")
    assert "step_ms" not in stored.columns and "solver/solve_ms" not in stored.columns
    assert stored.metadata == trace.metadata and stored.events == trace.events

    result = check_golden(trace, tmp_path, "stand")
    assert result.passed and result.exit_code == 0
    assert result.report is not None
    groups = {g.group for g in result.report.groups}
    assert groups == {
        "tau",
        "q",
        "v",
        "base",
        "com",
        "zmp",
        "forces",
        "task",
        "frame",
        "object",
        "contact",
    }
    assert result.line() == f"stand: ok ({len(result.report.channels)} channels within tolerance)"

    # Timing columns differ on every run and are not compared.
    slower = _edited(trace, {"step_ms": trace.array("step_ms") * 3})
    assert check_golden(slower, tmp_path, "stand").passed
    assert update_golden(trace, tmp_path, "stand") == (
        f"stand: unchanged, bit-identical to {tmp_path / 'stand.parquet'}"
    )


def test_a_change_fails_and_the_update_says_what_changed(tmp_path: Path, trace: Trace) -> None:
    update_golden(trace, tmp_path, "reach")
    t = trace.time
    moved = _edited(trace, {"q/l_knee": trace.array("q/l_knee") + 1e-3 * (t >= 0.5)})
    result = check_golden(moved, tmp_path, "reach")
    assert result.status == "beyond" and result.exit_code == 1
    assert result.report is not None
    n = len(result.report.channels)
    assert result.line() == (
        f"reach: FAILED, 1 of {n} channels beyond tolerance from t = 0.5000 s "
        "(worst q/l_knee, max abs 0.001)"
    )
    explain = result.explain()
    assert "q/l_knee" in explain and "first at t = 0.5000 s" in explain
    text = update_golden(moved, tmp_path, "reach")
    assert "reach: updated" in text and f"1 of {n} channels changed, 1 beyond tolerance" in text
    assert "q/l_knee: max abs 0.001, first beyond at 0.5000 s" in text
    assert check_golden(moved, tmp_path, "reach").passed


def test_incompatible_and_unreadable_goldens(tmp_path: Path, trace: Trace) -> None:
    update_golden(trace, tmp_path, "walk")
    fewer = synthetic_trace(steps=1500, joints=("l_knee", "r_knee"))
    result = check_golden(fewer, tmp_path, "walk")
    assert result.status == "incompatible" and result.exit_code == 2
    assert "only in B: l_hip_pitch, l_ankle_pitch, r_hip_pitch, torso_pitch" in result.message
    assert "replaced incompatible golden trace" in update_golden(fewer, tmp_path, "walk")
    path = tmp_path / "walk.parquet"
    path.write_bytes(path.read_bytes()[:100])
    with pytest.raises(TraceError, match=f"{path}: not a readable Parquet file"):
        check_golden(trace, tmp_path, "walk")
    assert "replaced unreadable golden trace" in update_golden(trace, tmp_path, "walk")
    with pytest.raises(TraceError, match="invalid golden name"):
        check_golden(trace, tmp_path, "../walk")


def test_directory_tolerances_are_used_and_run_golden(tmp_path: Path, trace: Trace) -> None:
    result, text = run_golden(trace, tmp_path, "box", update=True)
    assert result is None and "created golden trace" in text
    moved = _edited(trace, {"tau/l_knee": trace.array("tau/l_knee") + 0.01})
    result, text = run_golden(moved, tmp_path, "box")
    assert result is not None and result.status == "beyond" and "tau/l_knee" in text
    (tmp_path / TOLERANCE_FILE).write_text("[groups.tau]\natol = 0.02\n")
    result, text = run_golden(moved, tmp_path, "box")
    assert result is not None and result.passed and text == result.line()


# --- stability of the default tolerances --------------------------------------------------


def test_last_bit_perturbations_pass(tmp_path: Path, trace: Trace) -> None:
    """Every channel perturbed by 1e-12 relative (and 1e-15 absolute) stays within tolerance."""
    update_golden(trace, tmp_path, "stand")
    rng = np.random.default_rng(7)
    noisy = _edited(
        trace,
        {
            c: trace.array(c) * (1 + 1e-12 * rng.standard_normal(len(trace))) + 1e-15
            for c in trace.columns
            if c != "time"
        },
    )
    result = check_golden(noisy, tmp_path, "stand")
    assert result.passed
    assert result.report is not None and result.report.channels[0].max_abs > 0


def _lorenz_run(steps: int, dt: float, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """RK4 of Lorenz (σ 10, ρ 28, β 8/3, largest Lyapunov exponent ≈ 0.9/s) for the
    reference and for an initial state perturbed by ``eps`` relative."""
    x = np.array([[1.0, 1.0, 20.0], [1.0 * (1 + eps), 1.0, 20.0]])

    def f(s: np.ndarray) -> np.ndarray:
        return np.stack(
            [
                10 * (s[:, 1] - s[:, 0]),
                s[:, 0] * (28 - s[:, 2]) - s[:, 1],
                s[:, 0] * s[:, 1] - 8 / 3 * s[:, 2],
            ],
            axis=1,
        )

    out = np.empty((steps, 2, 3))
    for k in range(steps):
        out[k] = x
        k1 = f(x)
        k2 = f(x + dt / 2 * k1)
        k3 = f(x + dt / 2 * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return out[:, 0], out[:, 1]


def _as_torques(time: np.ndarray, x: np.ndarray) -> Trace:
    return Trace({"time": time, **{f"tau/j{i}": x[:, i] for i in range(3)}}, {"robot": "toy"})


def test_chaotic_amplification_bounds_golden_durations(tmp_path: Path) -> None:
    """A 1e-12 perturbation of a chaotic system (torque-sized, ~20 N·m) passes the
    default tolerances over a short horizon and fails over a long one, where
    1e-12·20·e^{0.9 t} reaches 1e-3 N·m: t ≈ 20 s. That is why golden runs stay short."""
    dt = 5e-3
    ref, pert = _lorenz_run(8000, dt, 1e-12)  # 40 s
    time = np.arange(8000) * dt
    short = slice(0, 1000)  # 5 s
    update_golden(_as_torques(time[short], ref[short]), tmp_path, "short")
    assert check_golden(_as_torques(time[short], pert[short]), tmp_path, "short").passed
    update_golden(_as_torques(time, ref), tmp_path, "long")
    long = check_golden(_as_torques(time, pert), tmp_path, "long")
    assert long.status == "beyond" and long.report is not None
    first = long.report.first_beyond
    assert first is not None and 10.0 < first < 35.0


# --- PIQP builds: the instruction set forced -------------------------------------------------


def _piqp_builds() -> tuple[ModuleType, ModuleType]:
    piqp = importlib.import_module("piqp")
    try:
        generic = importlib.import_module("piqp.piqp_python")
    except ImportError:  # pragma: no cover - every piqp 0.7 wheel ships the generic build
        pytest.skip("this piqp has no generic build to compare with")
    if piqp.DenseSolver is generic.DenseSolver:
        # a CPU without AVX2 runs the generic build: there is no second build to compare
        pytest.skip("PIQP runs its generic build on this CPU")
    return piqp, generic


def _qp_loop(piqp: ModuleType, kp: float, steps: int = 800) -> Trace:
    """A 6-joint coupled double integrator M q̈ = τ driven to a moving target by a QP per
    step over (q̈, τ): min ‖q̈ − q̈des‖² + 1e-4 ‖τ‖², M q̈ − τ = 0, |τ| ≤ 8 (active at
    times), with q̈des = kp (qref − q) − 2 √kp v. Written as a trace (q, v, tau)."""
    n, dt = 6, 1e-3
    rng = np.random.default_rng(3)
    A = rng.normal(size=(n, n))
    M = A @ A.T + n * np.eye(n)
    P = np.zeros((2 * n, 2 * n))
    P[:n, :n] = np.eye(n)
    P[n:, n:] = 1e-4 * np.eye(n)
    Aeq = np.hstack([M, -np.eye(n)])
    lo = np.r_[np.full(n, -np.inf), np.full(n, -8.0)]
    hi = np.r_[np.full(n, np.inf), np.full(n, 8.0)]
    solver = piqp.DenseSolver()
    solver.settings.verbose = False
    q, v = np.zeros(n), np.zeros(n)
    amp, freq = rng.uniform(0.2, 0.6, n), rng.uniform(0.5, 2.0, n)
    rows = []
    for k in range(steps):
        t = k * dt
        qref = amp * np.sin(2 * np.pi * freq * t) + 0.5
        acc = kp * (qref - q) - 2 * math.sqrt(kp) * v
        c = np.r_[-acc, np.zeros(n)]
        if k == 0:
            solver.setup(P=P, c=c, A=Aeq, b=np.zeros(n), x_l=lo, x_u=hi)
        else:
            solver.update(c=c)
        status = solver.solve()
        if status != piqp.PIQP_SOLVED:
            raise AssertionError(f"toy QP not solved at step {k}: {status}")
        x = solver.result.x
        rows.append(np.r_[t, q, v, x[n:]])
        v = v + dt * x[:n]
        q = q + dt * v
    data = np.array(rows)
    cols = {"time": data[:, 0]}
    for i in range(n):
        cols[f"q/j{i}"] = data[:, 1 + i]
        cols[f"v/j{i}"] = data[:, 1 + n + i]
        cols[f"tau/j{i}"] = data[:, 1 + 2 * n + i]
    return Trace(cols, {"robot": "toy"})


def test_piqp_instruction_sets_agree_within_default_tolerances(tmp_path: Path) -> None:
    """The closed loop solved by the build PIQP picked (AVX2 or AVX-512) and by its
    generic build stays within the default tolerances, while a 1 % change of the gain
    is far beyond them: the defaults separate machine noise from real changes."""
    native, generic = _piqp_builds()
    assert native.DenseSolver is not generic.DenseSolver
    a = _qp_loop(native, kp=400.0)
    update_golden(a, tmp_path, "toy")
    b = _qp_loop(generic, kp=400.0)
    result = check_golden(b, tmp_path, "toy")
    assert result.passed, result.explain()
    assert result.report is not None
    # Measured here: 1.1e-8 N·m at worst (PIQP stops each build's iterations at
    # slightly different points within its own tolerance), 1e-5 of the tolerance.
    assert result.report.channels[0].score < 1e-3
    gain = check_golden(_qp_loop(native, kp=404.0), tmp_path, "toy")
    assert gain.status == "beyond" and gain.report is not None
    assert {c.group for c in gain.report.beyond} >= {"tau", "q"}
    # While τ saturates (the first 0.3 s) the gain does not act; measured: 0.309 s.
    assert gain.report.first_beyond is not None and gain.report.first_beyond < 0.5
