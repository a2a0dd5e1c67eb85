"""Torque continuity (``lqpscen.trace.continuity``): each figure against its definition on
synthetic traces with planted torque steps and velocity spikes, at and away from the
instants (grasp, release, contact switch), the edge cases, ``summary.json`` of a real
run and ``lqpscen diff``'s reading of the figures.

The synthetic traces come from :func:`lqpscen.trace.synthetic.synthetic_trace` (rows
built by the run's recorder); the torque and velocity columns are then replaced by flat
signals so that a planted value is the figure, exactly.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from lqpscen.cli import main
from lqpscen.trace import Trace, continuity_of
from lqpscen.trace.continuity import (
    EVENT_WINDOW_STEPS,
    HELD_CONTACT_FORCE,
    NOISE_FLOOR,
    TORQUE_STEP_GOAL,
    VELOCITY_REVERSAL_GOAL,
    Continuity,
    held_rows,
    instants,
    near_instants,
    side_by_side,
    torque_steps,
    velocity_reversals,
)
from lqpscen.trace.synthetic import DEFAULT_JOINTS, synthetic_trace

ROOT = Path(__file__).resolve().parents[2]
STEPS = 1000
DT = 1e-3
GRASP = "grasp box.left_handle with l_hand (weld, 1.2 mm apart)"


@pytest.fixture(scope="module")
def smooth() -> Trace:
    return synthetic_trace(steps=STEPS, dt=DT)


def _edited(
    trace: Trace,
    edits: dict[str, np.ndarray] | None = None,
    events: list[dict[str, Any]] | None = None,
) -> Trace:
    data = {c: trace.array(c).copy() for c in trace.columns}
    data.update(edits or {})
    return Trace(data, trace.metadata, trace.events if events is None else events)


def _flat(trace: Trace) -> dict[str, np.ndarray]:
    """Constant torques (5 N·m) and velocities (0.1 rad/s): every figure is 0."""
    n = len(trace)
    out = {f"tau/{j}": np.full(n, 5.0) for j in DEFAULT_JOINTS}
    out.update({f"v/{j}": np.full(n, 0.1) for j in DEFAULT_JOINTS})
    return out


def _event(row: int, *actions: str, name: str = "e") -> dict[str, Any]:
    return {"time": float(np.arange(STEPS)[row] * DT), "event": name, "actions": list(actions)}


def _planted(
    smooth: Trace,
    edits: dict[str, tuple[int, float]] | None = None,
    spikes: dict[str, tuple[int, float]] | None = None,
    events: list[dict[str, Any]] | None = None,
    extra: dict[str, np.ndarray] | None = None,
) -> Trace:
    """Flat signals with torque steps ``{joint: (from row, δ)}`` and one-row velocity
    spikes ``{joint: (row, δ)}``."""
    data = _flat(smooth)
    for joint, (row, delta) in (edits or {}).items():
        data[f"tau/{joint}"][row:] += delta
    for joint, (row, delta) in (spikes or {}).items():
        data[f"v/{joint}"][row] += delta
    data.update(extra or {})
    return _edited(smooth, data, events=[] if events is None else events)


# --- the definitions on a smooth trace -----------------------------------------------


def test_a_smooth_trace_meets_the_goals_and_its_figures_are_the_brute_force_ones(
    smooth: Trace,
) -> None:
    c = continuity_of(smooth)
    assert c.meets_goal and c.rows == STEPS
    # the synthetic trace's one event only changes a weight: no instant
    assert smooth.events and c.instants == ()
    tau = np.stack([smooth.array(f"tau/{j}") for j in DEFAULT_JOINTS], axis=1)
    steps = np.abs(tau[1:] - tau[:-1])
    k, j = np.unravel_index(int(np.argmax(steps)), steps.shape)
    ts = c.torque_step
    assert ts.elsewhere.value == steps.max() < TORQUE_STEP_GOAL
    assert ts.elsewhere.time == smooth.time[k + 1] and ts.elsewhere.joint == DEFAULT_JOINTS[j]
    assert ts.at_events.value is None and ts.elsewhere.over_goal == 0
    # a smooth velocity has reversals only at its extrema, of size ~|v̈| dt²
    v = np.stack([smooth.array(f"v/{j}") for j in DEFAULT_JOINTS], axis=1)
    d1, d2 = v[1:-1] - v[:-2], v[2:] - v[1:-1]
    brute = np.where(d1 * d2 < 0, np.minimum(abs(d1), abs(d2)), 0.0)
    assert c.velocity_reversal.elsewhere.value == brute.max() < 1e-3
    assert c.velocity_reversal.elsewhere.time == smooth.time[int(np.argmax(brute.max(1))) + 1]


def test_the_elementwise_figures() -> None:
    tau = np.array([[0.0, 1.0], [0.5, 1.0], [0.5, 4.0]])
    np.testing.assert_array_equal(torque_steps(tau), [[0.5, 0.0], [0.0, 3.0]])
    # spike out and back (size: the smaller magnitude), a step, a monotone ramp
    v = np.array([[0.0, 0.0, 0.0], [0.3, 0.3, 0.1], [0.1, 0.3, 0.2], [0.1, 0.3, 0.3]])
    np.testing.assert_allclose(velocity_reversals(v), [[0.2, 0.0, 0.0], [0.0, 0.0, 0.0]])


# --- planted steps and spikes --------------------------------------------------------


def test_a_torque_step_away_from_events_is_the_figure_elsewhere(smooth: Trace) -> None:
    c = continuity_of(_planted(smooth, {"l_knee": (400, -3.0), "torso_pitch": (700, 0.5)}))
    ts = c.torque_step
    assert ts.elsewhere.value == pytest.approx(3.0)
    assert ts.elsewhere.time == pytest.approx(0.400) and ts.elsewhere.joint == "l_knee"
    assert ts.elsewhere.over_goal == 1  # the 0.5 N·m step is within the goal
    assert not ts.meets_goal and not c.meets_goal
    assert c.velocity_reversal.meets_goal and c.velocity_reversal.elsewhere.value == 0.0


def test_steps_within_two_rows_of_a_grasp_are_at_events_and_three_rows_away_elsewhere(
    smooth: Trace,
) -> None:
    ev = 600
    edits = {
        "l_knee": (ev - EVENT_WINDOW_STEPS, 8.0),  # inside the window
        "r_knee": (ev + EVENT_WINDOW_STEPS, 6.0),  # inside the window
        "torso_pitch": (ev + EVENT_WINDOW_STEPS + 1, 2.0),  # just outside
    }
    c = continuity_of(_planted(smooth, edits, events=[_event(ev, GRASP, name="lift")]))
    assert [(i.row, i.what) for i in c.instants] == [(ev, "grasp box.left_handle with l_hand")]
    ts = c.torque_step
    assert (ts.at_events.value, ts.at_events.joint) == (pytest.approx(8.0), "l_knee")
    assert ts.at_events.time == pytest.approx((ev - 2) * DT) and ts.at_events.over_goal == 2
    assert (ts.elsewhere.value, ts.elsewhere.joint) == (pytest.approx(2.0), "torso_pitch")
    assert ts.elsewhere.time == pytest.approx((ev + 3) * DT) and ts.elsewhere.over_goal == 1


def test_a_release_is_an_instant_but_not_one_that_holds_nothing(smooth: Trace) -> None:
    events = [
        _event(200, "release box (l_hand, r_hand)"),
        _event(500, "release box (not held)"),
        _event(800, "weight back_upright → 2 over 0.8 s (smoothstep)", "activate task grab"),
    ]
    edits = {"l_knee": (201, 5.0), "r_knee": (501, 4.0), "torso_pitch": (801, 3.0)}
    c = continuity_of(_planted(smooth, edits, events=events))
    assert [(i.row, i.what) for i in c.instants] == [(200, "release box")]
    ts = c.torque_step
    assert (ts.at_events.value, ts.at_events.joint) == (pytest.approx(5.0), "l_knee")
    assert (ts.elsewhere.value, ts.elsewhere.joint) == (pytest.approx(4.0), "r_knee")
    assert ts.elsewhere.over_goal == 2


def test_a_contact_switch_is_an_instant(smooth: Trace) -> None:
    active = np.ones(STEPS)
    active[300:700] = 0.0  # lift-off at row 300, touch-down at row 700
    extra = {"contact/right_foot/active": active}
    edits = {"l_knee": (298, 3.0), "r_knee": (702, 2.0), "torso_pitch": (703, 1.5)}
    c = continuity_of(_planted(smooth, edits, extra=extra))
    assert [(i.row, i.time, i.what) for i in c.instants] == [
        (300, pytest.approx(0.3), "contact right_foot off"),
        (700, pytest.approx(0.7), "contact right_foot on"),
    ]
    ts = c.torque_step
    assert (ts.at_events.value, ts.at_events.joint) == (pytest.approx(3.0), "l_knee")
    assert ts.at_events.over_goal == 2
    assert (ts.elsewhere.value, ts.elsewhere.joint) == (pytest.approx(1.5), "torso_pitch")


def test_a_velocity_spike_is_a_reversal_a_velocity_step_is_not(smooth: Trace) -> None:
    data = _flat(smooth)
    data["v/l_knee"][450] += 0.2  # out and back: a spike of 0.2 rad/s
    data["v/r_knee"][600:] += 0.5  # a jump that stays: no reversal
    data["v/torso_pitch"][100] -= 0.03  # within the goal
    c = continuity_of(_edited(smooth, data, events=[]))
    vr = c.velocity_reversal
    assert (vr.elsewhere.value, vr.elsewhere.joint) == (pytest.approx(0.2), "l_knee")
    assert vr.elsewhere.time == pytest.approx(0.450) and vr.elsewhere.over_goal == 1
    assert not vr.meets_goal and c.torque_step.meets_goal


def test_a_velocity_spike_next_to_a_grasp_is_at_events(smooth: Trace) -> None:
    spikes = {"l_knee": (602, 0.4), "r_knee": (300, 0.06)}
    c = continuity_of(_planted(smooth, spikes=spikes, events=[_event(600, GRASP)]))
    vr = c.velocity_reversal
    assert (vr.at_events.value, vr.at_events.joint) == (pytest.approx(0.4), "l_knee")
    assert vr.at_events.time == pytest.approx(0.602)
    assert (vr.elsewhere.value, vr.elsewhere.joint) == (pytest.approx(0.06), "r_knee")
    assert vr.elsewhere.over_goal == 1 and not c.meets_goal


def test_the_first_of_equal_peaks_is_reported(smooth: Trace) -> None:
    c = continuity_of(_planted(smooth, {"r_knee": (100, 2.0), "l_knee": (100, -2.0)}))
    # same row: the joint first in column order; l_knee comes before r_knee
    assert c.torque_step.elsewhere.joint == "l_knee"
    c = continuity_of(_planted(smooth, {"r_knee": (100, 2.0), "l_knee": (900, 2.0)}))
    assert c.torque_step.elsewhere.time == pytest.approx(0.100)


# --- edge cases ----------------------------------------------------------------------


@pytest.mark.parametrize("rows", [0, 1, 2, 3])
def test_short_traces(rows: int) -> None:
    trace = synthetic_trace(steps=rows, dt=DT)
    c = continuity_of(trace)
    assert c.rows == rows and c.meets_goal
    ts, vr = c.torque_step, c.velocity_reversal
    assert (ts.elsewhere.value is None) == (rows < 2)
    assert (vr.elsewhere.value is None) == (rows < 3)
    assert ts.at_events.value is None and vr.at_events.value is None
    if rows == 2:  # the one step is the second row's
        assert ts.elsewhere.time == trace.time[1]
    json.dumps(c.to_dict(), allow_nan=False)


def test_an_instant_at_the_ends_of_a_short_trace(smooth: Trace) -> None:
    two = synthetic_trace(steps=2, dt=DT)
    c = continuity_of(_edited(two, events=[{"time": 0.0, "event": "g", "actions": [GRASP]}]))
    assert [i.row for i in c.instants] == [0]
    assert c.torque_step.at_events.value is not None and c.torque_step.elsewhere.value is None
    # an event stamped after the last row is at the last row
    late = [{"time": 5.0, "event": "g", "actions": [GRASP]}]
    assert [i.row for i in continuity_of(_edited(smooth, events=late)).instants] == [STEPS - 1]
    np.testing.assert_array_equal(near_instants(5, [0], 2), [True, True, True, False, False])
    np.testing.assert_array_equal(near_instants(5, [4], 1), [False, False, False, True, True])
    assert not near_instants(5, [], 2).any() and near_instants(0, [0], 2).shape == (0,)


def test_nan_torques_are_left_out_and_counted(smooth: Trace) -> None:
    data = _flat(smooth)
    data["tau/l_knee"][200:203] = np.nan  # e.g. steps whose torque the trace does not have
    data["tau/l_knee"][203:] += 9.0  # a jump across the gap is not a step of one row
    data["tau/r_knee"][500:] += 2.0
    c = continuity_of(_edited(smooth, data, events=[]))
    ts = c.torque_step
    assert ts.undefined == 4  # rows 200 … 203 of l_knee
    assert (ts.elsewhere.value, ts.elsewhere.joint) == (pytest.approx(2.0), "r_knee")
    assert ts.elsewhere.over_goal == 1
    all_nan = {f"tau/{j}": np.full(STEPS, np.nan) for j in DEFAULT_JOINTS}
    c = continuity_of(_edited(smooth, {**data, **all_nan}, events=[]))
    assert c.torque_step.elsewhere == c.torque_step.at_events
    assert c.torque_step.elsewhere.value is None and c.torque_step.meets_goal
    assert c.torque_step.undefined == (STEPS - 1) * len(DEFAULT_JOINTS)


def test_a_trace_without_joint_columns(smooth: Trace) -> None:
    keep = {c: smooth.array(c) for c in smooth.columns if not c.startswith(("tau/", "v/"))}
    c = continuity_of(Trace(keep, {}, []))
    assert c.torque_step.elsewhere.value is None and c.meets_goal


# --- formats -------------------------------------------------------------------------


def test_the_dict_is_strict_json_and_round_trips(smooth: Trace) -> None:
    trace = _planted(
        smooth, {"l_knee": (400, 3.0)}, {"r_knee": (601, 0.3)}, events=[_event(600, GRASP)]
    )
    c = continuity_of(trace)
    d = c.to_dict()
    text = json.dumps(d, allow_nan=False)
    assert Continuity.from_dict(json.loads(text)) == c
    assert d["meets_goal"] is False
    assert d["torque_step"]["goal"] == TORQUE_STEP_GOAL
    assert d["velocity_reversal"]["goal"] == VELOCITY_REVERSAL_GOAL
    assert d["torque_step"]["elsewhere"] == {
        "max": pytest.approx(3.0),
        "time": pytest.approx(0.4),
        "joint": "l_knee",
        "over_goal": 1,
    }
    assert d["instants"] == [
        {"time": pytest.approx(0.6), "row": 600, "what": "grasp box.left_handle with l_hand"}
    ]
    table = side_by_side([("A", c), ("B", continuity_of(smooth))])
    assert "3 N·m at 0.4000 s (l_knee)" in table and "meets goal" in table
    assert table.splitlines()[-1].split()[-2:] == ["NO", "yes"]


def test_instants_of_mapping_actions(smooth: Trace) -> None:
    events = [_event(100, {"grasp": {"hand": "l_hand"}}), _event(200, {"set_weight": {}})]  # type: ignore[arg-type]
    assert [(i.row, i.what) for i in instants(_edited(smooth, events=events))] == [(100, "grasp")]


# --- a held object's contacts with the environment ------------------------------------


def _env(rows: slice, fz: float) -> dict[str, np.ndarray]:
    """The box's force from the environment: ``fz`` (N, up) on ``rows``, 0 elsewhere."""
    z = np.zeros(STEPS)
    z[rows] = fz
    return {"env_force/box/x": np.zeros(STEPS), "env_force/box/y": 0.5 * z, "env_force/box/z": z}


def test_a_held_object_touching_the_table_is_an_instant(smooth: Trace) -> None:
    """Grasped at row 300, the box meets the table at row 600 (a share of its weight,
    29 N): an instant there, and the torque step it causes is at events."""
    assert "env_force/box/z" in smooth.columns  # the recorder writes the columns
    events = [_event(300, GRASP)]
    edits = {"torso_pitch": (600 + EVENT_WINDOW_STEPS, 2.2), "l_knee": (800, 1.5)}
    c = continuity_of(_planted(smooth, edits, events=events, extra=_env(slice(600, None), 29.0)))
    assert [(i.row, i.what) for i in c.instants] == [
        (300, "grasp box.left_handle with l_hand"),
        (600, "held box contact on"),
    ]
    ts = c.torque_step
    assert (ts.at_events.value, ts.at_events.joint) == (pytest.approx(2.2), "torso_pitch")
    assert (ts.elsewhere.value, ts.elsewhere.joint) == (pytest.approx(1.5), "l_knee")


def test_an_object_not_held_gives_no_instant(smooth: Trace) -> None:
    """The same touch with no grasp (a ball landing), or after the release: no instant,
    the torque step stays elsewhere."""
    edits = {"torso_pitch": (600, 2.2)}
    touch = _env(slice(600, None), 29.0)
    released = [_event(300, GRASP), _event(500, "release box (l_hand)")]
    for events in ([], released):
        c = continuity_of(_planted(smooth, edits, events=events, extra=touch))
        assert "held box contact on" not in [i.what for i in c.instants], events
        assert c.torque_step.elsewhere.value == pytest.approx(2.2)
        assert c.torque_step.elsewhere.time == pytest.approx(0.6)


def test_a_held_object_leaving_the_table_and_the_threshold(smooth: Trace) -> None:
    """Resting on the table (29 N) when grasped at row 300, lifted off at row 400: an
    instant ``off`` there; a force within :data:`HELD_CONTACT_FORCE` is no contact."""
    events = [_event(300, GRASP)]
    lift = _env(slice(None, 400), 29.0)
    assert [(i.row, i.what) for i in instants(_planted(smooth, events=events, extra=lift))] == [
        (300, "grasp box.left_handle with l_hand"),
        (400, "held box contact off"),
    ]
    on_off = [(700, "held box contact on"), (720, "held box contact off")]
    for scale, expected in ((0.9, []), (1.1, on_off)):
        # |f| = scale × the threshold over rows 700..719 (y = z / 2: the norm counts)
        graze = _env(slice(700, 720), scale * HELD_CONTACT_FORCE / math.sqrt(1.25))
        found = instants(_planted(smooth, events=events, extra=graze))
        assert [(i.row, i.what) for i in found if i.what.startswith("held")] == expected


def test_held_rows_follow_grasps_and_releases(smooth: Trace) -> None:
    events = [
        _event(100, {"grasp": {"hand": "l_hand", "object": "box"}}),  # type: ignore[arg-type]
        _event(200, GRASP.replace("left", "right").replace("l_hand", "r_hand")),
        _event(400, "release box (l_hand, r_hand)"),
        _event(500, "release box (not held)"),
        _event(600, {"grasp": "ball.top"}),  # type: ignore[arg-type]
    ]
    held = held_rows(_edited(smooth, events=events))
    assert sorted(held) == ["ball", "box"]
    np.testing.assert_array_equal(np.flatnonzero(held["box"]), np.arange(100, 400))
    np.testing.assert_array_equal(np.flatnonzero(held["ball"]), np.arange(600, STEPS))


def test_held_rows_of_the_scenarios_mapping_forms(smooth: Trace) -> None:
    """Mappings as the scenario writes its events: ``grasp = [{ hand, point }]`` (the
    point names the object) and ``release = ["box"]``."""
    events = [
        _event(100, {"grasp": [{"hand": "l_hand", "point": "box.left_handle"}]}),  # type: ignore[arg-type]
        _event(150, {"grasp": {"hand": "r_hand", "point": "ball.top"}}),  # type: ignore[arg-type]
        _event(400, {"release": ["box", "ball"]}),  # type: ignore[arg-type]
    ]
    held = held_rows(_edited(smooth, events=events))
    assert sorted(held) == ["ball", "box"]
    np.testing.assert_array_equal(np.flatnonzero(held["box"]), np.arange(100, 400))
    np.testing.assert_array_equal(np.flatnonzero(held["ball"]), np.arange(150, 400))


def test_a_trace_without_environment_forces_has_no_held_contact(smooth: Trace) -> None:
    """A trace recorded before the ``env_force`` columns: the grasp only."""
    touched = _planted(smooth, events=[_event(300, GRASP)], extra=_env(slice(600, None), 29.0))
    assert len(instants(touched)) == 2
    old = touched.subset([c for c in touched.columns if not c.startswith("env_force/")])
    assert [(i.row, i.what) for i in instants(old)] == [(300, "grasp box.left_handle with l_hand")]


# --- the command line and the run directory ------------------------------------------


@pytest.fixture(scope="module")
def trace_files(smooth: Trace, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("continuity")
    stepped = _edited(
        smooth, {"tau/l_knee": smooth.array("tau/l_knee") + 3.0 * (smooth.time >= 0.4)}
    )
    out = {"a": d / "a.parquet", "b": d / "b.parquet", "stepped": d / "stepped.parquet"}
    smooth.write(out["a"])
    smooth.write(out["b"])
    stepped.write(out["stepped"])
    return out


def test_diff_prints_both_runs_continuity_and_keeps_its_exit_code(
    trace_files: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["diff", str(trace_files["a"]), str(trace_files["b"])]) == 0
    out = capsys.readouterr().out
    assert "torque step, elsewhere" in out and "meets goal" in out
    assert out.rstrip().splitlines()[-1].startswith("within tolerance")
    # the stepped run is beyond tolerance (exit 1), whatever its continuity says
    assert main(["diff", str(trace_files["stepped"]), str(trace_files["a"]), "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    a, b = report["continuity"]["a"], report["continuity"]["b"]
    assert a["meets_goal"] is False and b["meets_goal"] is True
    assert a["torque_step"]["elsewhere"]["joint"] == "l_knee"
    assert a == continuity_of(Trace.load(trace_files["stepped"])).to_dict()
    assert report["within_tolerance"] is False


def test_a_run_writes_continuity_into_summary_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "stand"
    args = ["run", str(ROOT / "scenarios" / "stand.toml"), "--out", str(out)]
    args += ["--duration", "0.1", "--no-recording", "--no-plots", "--json"]
    assert main(args) == 0
    printed = json.loads(capsys.readouterr().out)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["continuity"] == continuity_of(Trace.load(out)).to_dict()
    assert printed["continuity"] == summary["continuity"]
    c = summary["continuity"]
    assert c["rows"] == summary["steps"] and c["instants"] == []
    assert math.isfinite(c["torque_step"]["elsewhere"]["max"])
    assert set(c["torque_step"]) == {
        "goal",
        "unit",
        "meets_goal",
        "elsewhere",
        "at_events",
        "undefined",
    }


# --- pushes and noisy sensing --------------------------------------------------------


def _push(n: int, start: int, stop: int, fy: float = 50.0) -> dict[str, np.ndarray]:
    """Columns of a push of ``fy`` N acting on rows start … stop − 1."""
    cols = {f"push/lateral/{q}_{a}": np.zeros(n) for q in ("force", "torque") for a in "xyz"}
    cols["push/lateral/force_y"][start:stop] = fy
    return cols


def test_a_push_s_duration_and_two_rows_on_are_at_events_its_recovery_elsewhere(
    smooth: Trace,
) -> None:
    """A 0.1 s push on rows 400–499: a step in its middle (the largest, a foot lifting
    under it) is at events, as is one two rows after it ends; three rows after, the
    recovery, is elsewhere."""
    edits = {
        "l_knee": (450, 9.0),  # mid-push
        "r_knee": (500 + EVENT_WINDOW_STEPS, 4.0),  # the push's end + 2 rows
        "torso_pitch": (500 + EVENT_WINDOW_STEPS + 1, 2.0),  # recovery
    }
    c = continuity_of(_planted(smooth, edits, extra=_push(STEPS, 400, 500)))
    assert [(i.row, i.what) for i in c.instants] == [
        (400, "push lateral on"),
        (500, "push lateral off"),
    ]
    ts = c.torque_step
    assert (ts.at_events.value, ts.at_events.joint) == (pytest.approx(9.0), "l_knee")
    assert ts.at_events.over_goal == 2
    assert (ts.elsewhere.value, ts.elsewhere.joint) == (pytest.approx(2.0), "torso_pitch")
    assert ts.elsewhere.time == pytest.approx(503 * DT)


def test_noisy_sensing_is_estimated_and_the_goal_does_not_apply(smooth: Trace) -> None:
    """sensed/v = v + white noise of σ = 0.02 rad/s: the estimate is σ within 10 % and
    the goal does not apply; a delay of 2 rows of a smooth velocity is not noise; a run
    without a measured state has no estimate."""
    n = len(smooth)
    t = np.arange(n) * DT
    data = _flat(smooth)
    rng = np.random.default_rng(3)
    for j in DEFAULT_JOINTS:
        data[f"v/{j}"] = 0.5 * np.sin(2 * np.pi * 1.5 * t)
    noisy = {f"sensed/v/{j}": data[f"v/{j}"] + rng.normal(0.0, 0.02, n) for j in DEFAULT_JOINTS}
    delayed = {
        f"sensed/v/{j}": np.r_[data[f"v/{j}"][:2], data[f"v/{j}"][:-2]] for j in DEFAULT_JOINTS
    }
    c = continuity_of(_edited(smooth, {**data, **noisy}, events=[]))
    assert c.sensing_noise == pytest.approx(0.02, rel=0.1)
    assert not c.goal_applies and c.to_dict()["goal_applies"] is False
    assert Continuity.from_dict(c.to_dict()).sensing_noise == pytest.approx(c.sensing_noise)
    d = continuity_of(_edited(smooth, {**data, **delayed}, events=[]))
    assert d.sensing_noise is not None and d.sensing_noise < NOISE_FLOOR and d.goal_applies
    e = continuity_of(_edited(smooth, data, events=[]))
    assert e.sensing_noise is None and e.goal_applies
