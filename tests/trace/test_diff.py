"""``compare`` and ``lqpscen diff``: statistics against their definitions, alignment,
incompatibilities, tolerances and the command's exit codes and outputs."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from lqpscen.cli import main
from lqpscen.errors import IncompatibleTracesError, TraceError
from lqpscen.trace import DEFAULT_TOLERANCES, Tolerance, Tolerances, Trace, compare
from lqpscen.trace.diff import channel_diff, load_tolerances, parse_tolerances
from lqpscen.trace.synthetic import synthetic_trace


def _edited(
    trace: Trace, edits: dict[str, np.ndarray], meta: dict[str, str] | None = None
) -> Trace:
    data = {c: trace.array(c).copy() for c in trace.columns}
    data.update(edits)
    return Trace(data, {**trace.metadata, **(meta or {})}, trace.events)


def _without(trace: Trace, prefix: str) -> Trace:
    data = {c: trace.array(c) for c in trace.columns if not c.startswith(prefix)}
    meta = dict(trace.metadata)
    meta.pop("joints", None)
    return Trace(data, meta, trace.events)


@pytest.fixture(scope="module")
def base() -> Trace:
    return synthetic_trace(steps=2000, dt=1e-3)


def test_identical_traces_diff_to_zero(base: Trace) -> None:
    r = compare(base, base, "all")
    assert r.within and not r.provenance
    assert len(r.channels) == len(
        [c for c in base.columns if c not in ("time", "solver/solve_ms", "step_ms")]
    )
    for c in r.channels:
        assert (c.max_abs, c.rms, c.max_rel, c.score, c.first_beyond) == (0.0, 0.0, 0.0, 0.0, None)


def test_step_perturbation_statistics_match_their_definitions(base: Trace) -> None:
    """A step of δ on tau/l_knee from t = 1.2345 s: first beyond is exactly that
    time, max abs δ, RMS δ·sqrt(fraction of samples), max rel δ/min over the step of max(|a|,|b|)."""
    t = base.time
    delta = 0.05
    mask = t >= 1.2345 - 1e-12
    tau = base.array("tau/l_knee")
    b = _edited(base, {"tau/l_knee": tau + delta * mask})
    r = compare(b, base, "tau")
    assert not r.within
    c = r.channels[0]
    assert c.name == "tau/l_knee" and [x.name for x in r.beyond] == ["tau/l_knee"]
    assert c.first_beyond == pytest.approx(t[mask][0], abs=0) and c.first_beyond == pytest.approx(
        1.235
    )
    assert c.max_abs == pytest.approx(delta, rel=1e-12)
    assert c.rms == pytest.approx(delta * math.sqrt(mask.mean()), rel=1e-12)
    s = np.maximum(np.abs(tau[mask]), np.abs(tau[mask] + delta))
    assert c.max_rel == pytest.approx(np.max(delta / s), rel=1e-9)
    atol, rtol = DEFAULT_TOLERANCES.for_channel("tau/l_knee")
    assert c.score == pytest.approx(np.max(delta / (atol + rtol * s)), rel=1e-9)
    assert c.n_beyond == mask.sum()
    assert r.first_beyond == c.first_beyond
    tau_group = next(g for g in r.groups if g.group == "tau")
    assert (tau_group.channels, tau_group.beyond, tau_group.worst) == (6, 1, "tau/l_knee")
    # Symmetric: B against A gives the same figures.
    r2 = compare(base, b, "tau")
    assert r2.channels[0].max_abs == c.max_abs and r2.channels[0].first_beyond == c.first_beyond


def test_tolerance_boundary_is_atol_plus_rtol_times_magnitude() -> None:
    """Moving b away from zero by δ makes s = |a| + δ, so the critical δ solves
    δ = atol + rtol·(|a| + δ)."""
    t = np.arange(4.0)
    a = np.array([0.0, 10.0, 100.0, -100.0])
    atol, rtol = 1e-3, 1e-4
    away = np.where(a < 0, -1.0, 1.0)
    critical = (atol + rtol * np.abs(a)) / (1 - rtol)
    assert channel_diff("x", t, a + away * critical * (1 - 1e-9), a, atol, rtol).within
    out = channel_diff("x", t, a + away * critical * (1 + 1e-6), a, atol, rtol)
    assert out.n_beyond == 4 and out.first_beyond == 0.0 and out.score > 1


def test_nan_equals_nan_but_not_a_number() -> None:
    t = np.arange(3.0)
    a = np.array([np.nan, 1.0, 2.0])
    assert channel_diff("x", t, a, a.copy(), 0.0, 0.0).within
    b = np.array([0.0, 1.0, 2.0])
    d = channel_diff("x", t, a, b, 1.0, 1.0)
    assert d.max_abs == math.inf and d.first_beyond == 0.0


def test_different_joint_sets_are_named(base: Trace) -> None:
    other = synthetic_trace(
        steps=2000,
        joints=("l_hip_pitch", "l_knee", "l_ankle_pitch", "r_hip_pitch", "r_knee", "neck_yaw"),
    )
    with pytest.raises(IncompatibleTracesError) as exc:
        compare(base, other)
    msg = str(exc.value)
    assert "different joint sets (only in A: torso_pitch; only in B: neck_yaw)" in msg
    assert "channels missing from B: tau/torso_pitch" in msg
    assert "channels missing from A: tau/neck_yaw" in msg


def test_different_robots_time_bases_and_missing_groups(base: Trace) -> None:
    other = synthetic_trace(steps=1500, dt=1e-3, robot="talos")
    with pytest.raises(IncompatibleTracesError) as exc:
        compare(base, other, "tau,zmp")
    msg = str(exc.value)
    assert "different robots: A is 'icub', B is 'talos'" in msg
    assert (
        "different time bases: A has 2000 steps over [0, 1.999] s, dt 0.001 s, B has 1500 steps over [0, 1.499] s"
        in msg
    )
    no_zmp = _without(base, "zmp/")
    with pytest.raises(IncompatibleTracesError, match="channels missing from B: zmp/x, zmp/y"):
        compare(base, no_zmp, "zmp")
    with pytest.raises(
        IncompatibleTracesError, match="pattern 'wrench/\\*' selects no channel in either trace"
    ):
        compare(base, base, "wrench/*")


def test_resample_compares_over_the_common_interval() -> None:
    """B at half A's period over a shorter span; a linear signal interpolates exactly."""
    ta = np.arange(0, 1.0, 0.01)
    tb = np.arange(0.2, 1.5, 0.005)
    a = Trace({"time": ta, "tau/j": 3.0 * ta + 1.0, "q/j": ta})
    b = Trace({"time": tb, "tau/j": 3.0 * tb + 1.0, "q/j": tb})
    with pytest.raises(IncompatibleTracesError, match="different time bases"):
        compare(a, b)
    r = compare(a, b, resample=True)
    assert r.resampled and r.within
    assert r.time[0] == pytest.approx(0.2) and r.time[1] == pytest.approx(0.99)
    assert r.channels[0].max_abs < 1e-12
    b2 = Trace({"time": tb, "tau/j": 3.0 * tb + 1.0 + 0.1 * (tb > 0.5), "q/j": tb})
    r2 = compare(a, b2, resample=True)
    assert r2.channels[0].first_beyond == pytest.approx(0.5, abs=0.011)


def test_globs_and_groups_select_channels(base: Trace) -> None:
    r = compare(base, base, "tau/l_*,forces")
    names = {c.name for c in r.channels}
    assert {"tau/l_hip_pitch", "tau/l_knee", "tau/l_ankle_pitch"} <= names
    assert "tau/r_knee" not in names
    assert {"qp_force/left_foot/x", "sim_force/right_foot/z", "contact/left_foot/fz"} <= names
    assert "contact/left_foot/p0/x" not in names  # points are the contact group, not forces


def test_provenance_differences_are_reported(base: Trace) -> None:
    """The same trace as if run on an AVX2 and on an AVX-512 host, with another PIQP
    and scenario: those keys are reported, A's value first; this host's build plays no part."""
    a = _edited(
        base,
        {},
        {
            "piqp_instruction_set": "avx2",
            "cpu_flags": "avx2",
            "version/piqp": "0.8.0",
            "scenario_sha256": "0" * 64,
        },
    )
    b = _edited(base, {}, {"piqp_instruction_set": "avx512", "cpu_flags": "avx2,avx512f"})
    r = compare(a, b)
    assert r.within  # provenance is reported, it does not decide
    keys = {p.key: (p.a, p.b) for p in r.provenance}
    assert keys == {
        "scenario_sha256": ("0" * 64, base.metadata["scenario_sha256"]),
        "version/piqp": ("0.8.0", base.metadata["version/piqp"]),
        "piqp_instruction_set": ("avx2", "avx512"),
        "cpu_flags": ("avx2", "avx2,avx512f"),
    }
    # in the documented order (COMPARED_KEYS), and symmetric
    assert [p.key for p in r.provenance] == [
        "scenario_sha256",
        "version/piqp",
        "piqp_instruction_set",
        "cpu_flags",
    ]
    assert {p.key: (p.b, p.a) for p in compare(b, a).provenance} == keys
    # the same build on both sides is no difference; a key only one trace has is
    assert not compare(b, _edited(b, {})).provenance
    meta = {k: v for k, v in b.metadata.items() if k != "piqp_instruction_set"}
    absent = compare(b, Trace({c: b.array(c) for c in b.columns}, meta, b.events))
    assert [(p.key, p.a, p.b) for p in absent.provenance] == [
        ("piqp_instruction_set", "avx512", "(absent)")
    ]


def test_tolerance_files_and_precedence(tmp_path: Path) -> None:
    path = tmp_path / "tol.toml"
    path.write_text(
        'atol = 1e-3\nrtol = 0.0\n[groups.tau]\natol = 0.5\n[channels."tau/l_*"]\nrtol = 0.1\n'
        '[channels."tau/l_knee"]\natol = 2.0\n'
    )
    tol = load_tolerances(path)
    assert tol.for_channel("q/l_knee") == (1e-3, 0.0)
    assert tol.for_channel("tau/r_knee") == (0.5, 0.0)
    assert tol.for_channel("tau/l_hip_pitch") == (0.5, 0.1)
    assert tol.for_channel("tau/l_knee") == (2.0, 0.1)
    cli = tol.overridden(atol=1e-9)  # --atol replaces every atol, keeps rtol overrides
    assert cli.for_channel("tau/l_knee") == (1e-9, 0.1)
    grp = cli.overridden(groups={"tau": Tolerance(atol=7.0)})
    assert grp.for_channel("tau/r_knee") == (7.0, 0.0)
    assert parse_tolerances(DEFAULT_TOLERANCES.to_toml("header")) == DEFAULT_TOLERANCES


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("atol = [", "not valid TOML"),
        ("tolerance = 1", "unknown key 'tolerance' (valid: atol, rtol, groups, channels)"),
        ("[groups.torque]\natol = 1", "unknown channel group 'torque'"),
        ("[groups.tau]\natl = 1", "groups.tau: unknown key 'atl' (valid: atol, rtol)"),
        ("atol = -1.0", "atol must be finite and >= 0"),
        ('atol = "big"', "atol must be a number"),
    ],
)
def test_bad_tolerance_files(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "tol.toml"
    path.write_text(text)
    with pytest.raises(TraceError) as exc:
        load_tolerances(path)
    assert str(path) in str(exc.value) and message in str(exc.value)


# --- the command --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory, base: Trace) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("runs")
    out = {}
    for name, trace in {
        "a": base,
        "same": base,
        "moved": _edited(
            base, {"tau/r_knee": base.array("tau/r_knee") + 0.02 * (base.time >= 0.75)}
        ),
        "joints": _without(base, "tau/torso"),
        "avx2": _edited(base, {}, {"piqp_instruction_set": "avx2"}),
        "avx512": _edited(base, {}, {"piqp_instruction_set": "avx512"}),
    }.items():
        (root / name).mkdir()
        out[name] = trace.write(root / name / "trace.parquet").parent
    return out


def test_cli_identical_runs_exit_0(
    runs: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["diff", str(runs["a"]), str(runs["same"])]) == 0
    out = capsys.readouterr().out
    assert "0 of 6 channels beyond tolerance" in out and "within tolerance" in out


def test_cli_beyond_exit_1_json(runs: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["diff", str(runs["moved"]), str(runs["a"]), "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["within_tolerance"] is False
    worst = report["channels"][0]
    assert worst["name"] == "tau/r_knee" and worst["first_beyond"] == pytest.approx(0.75)
    assert worst["max_abs"] == pytest.approx(0.02)
    # With a loose enough tolerance the same runs agree.
    assert (
        main(["diff", str(runs["moved"]), str(runs["a"]), "--group-tol", "tau=0.03", "--json"]) == 0
    )
    capsys.readouterr()


def test_cli_reports_another_piqp_build_and_still_exits_0(
    runs: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["diff", str(runs["avx2"]), str(runs["avx512"])]) == 0
    out = capsys.readouterr().out
    assert "provenance differs:\n  piqp_instruction_set: A 'avx2'  B 'avx512'\n" in out
    assert main(["diff", str(runs["avx512"]), str(runs["avx2"]), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["provenance"] == [{"key": "piqp_instruction_set", "a": "avx512", "b": "avx2"}]


def test_cli_incompatible_exit_2_names_the_difference(
    runs: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["diff", str(runs["a"]), str(runs["joints"])]) == 2
    err = capsys.readouterr().err
    assert "channels missing from B: tau/torso_pitch" in err


def test_cli_plot_and_table_text(
    runs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    png = tmp_path / "diff.png"
    assert main(["diff", str(runs["moved"]), str(runs["a"]), "--plot", str(png), "--top", "2"]) == 1
    out = capsys.readouterr().out
    assert "tau/r_knee" in out and "first at t = 0.7500 s" in out and "(worst 2 shown)" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_bad_group_tolerance(runs: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["diff", str(runs["a"]), str(runs["a"]), "--group-tol", "torque=1"]) == 2
    assert "unknown channel group 'torque'" in capsys.readouterr().err


def test_cli_unreadable_inputs_exit_2(
    runs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "trace.parquet"
    bad.write_bytes((runs["a"] / "trace.parquet").read_bytes()[:300])
    assert main(["diff", str(bad), str(runs["a"])]) == 2
    assert f"{bad}: not a readable Parquet file (corrupt or truncated?)" in capsys.readouterr().err
    assert main(["diff", str(tmp_path / "none"), str(runs["a"])]) == 2
    assert "no such trace file or run directory" in capsys.readouterr().err


def test_default_tolerances_are_a_tolerances() -> None:
    assert isinstance(DEFAULT_TOLERANCES, Tolerances)
    # Every group of the defaults is a real group, so a typo cannot silently drop one.
    from lqpscen.trace.columns import GROUPS

    assert set(DEFAULT_TOLERANCES.groups) == set(GROUPS)


def test_moved_event_is_reported_and_found_in_the_weights(base: Trace) -> None:
    """An event moved by 0.1 s: the event list says so, and the weight it ramps
    departs from the reference at the earlier of the two times."""
    t = base.time
    w = base.array("task/posture/weight")
    t_event = float(base.events[0]["time"])
    ramp = lambda start: np.where(t >= start, np.minimum((t - start) / 0.5, 1.0), 0.0)  # noqa: E731
    ref = _edited(base, {"task/posture/weight": w + ramp(t_event)})
    moved_events = [{**base.events[0], "time": t_event + 0.1}]
    moved = Trace(
        {**{c: ref.array(c) for c in ref.columns}, "task/posture/weight": w + ramp(t_event + 0.1)},
        base.metadata,
        moved_events,
    )
    r = compare(moved, ref, "task")
    assert [e.describe() for e in r.events] == [
        f"event #0: A 'lift' at {t_event + 0.1:.4f} s, B 'lift' at {t_event:.4f} s"
    ]
    c = r.channel("task/posture/weight")
    assert c.first_beyond == pytest.approx(t_event, abs=2e-3)
    assert [x.name for x in r.beyond] == ["task/posture/weight"]
