"""``lqpscen diff`` on real runs: identical runs, a 1 % gain change, an event moved by 0.1 s,
different joint sets, and the golden round trip (README, "Comparing runs and golden traces").

Every run is a short stand of the iCub in DART (0.5 s simulated; CoM and posture held, so
the robot stands still and its contacts are steady); the elbow's target
stepped by an event at ``T_EVENT`` is what makes gains and event times matter.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lqpscen.cli import main
from lqpscen.trace.reader import Trace

T_EVENT = 0.2  # s
DURATION = 0.5  # s

SCENARIO = """
[scenario]
name = "diffcase"
duration = {duration}

[robot]
model = "icub"
initial_base = {{ rpy = [0.0, 0.0, 3.14159265] }}
initial_posture = {{ l_hip_pitch = 0.3, r_hip_pitch = 0.3, l_knee = -0.55, r_knee = -0.55, l_ankle_pitch = -0.25, r_ankle_pitch = -0.25, l_shoulder_roll = 0.4, r_shoulder_roll = 0.4, l_elbow = 0.7, r_elbow = 0.7 }}
{robot_extra}

[controller]
dt = 0.002

[contacts.left_foot]
body = "l_foot"

[contacts.right_foot]
body = "r_foot"

[tasks.balance]
kind = "com"
stiffness = 50.0

[tasks.posture]
kind = "posture"
level = 1
weight = 0.1
stiffness = 10.0

[tasks.arm]
kind = "joint"
joint = "l_elbow"
level = 1
stiffness = {stiffness}

[[events]]
at = {event_time}
set_target.arm.position = {{ target = 1.2 }}
"""


def _scenario(
    tmp: Path,
    name: str,
    *,
    stiffness: float = 100.0,
    event_time: float = T_EVENT,
    robot_extra: str = "",
) -> Path:
    path = tmp / f"{name}.toml"
    path.write_text(
        SCENARIO.format(
            duration=DURATION, stiffness=stiffness, event_time=event_time, robot_extra=robot_extra
        )
    )
    return path


def _run(path: Path, out: Path) -> Path:
    assert (
        main(["run", str(path), "--out", str(out), "--quiet", "--no-recording", "--no-plots"]) == 0
    )
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    tmp = tmp_path_factory.mktemp("diffruns")
    cases = {
        "a": _scenario(tmp, "a"),
        "b": _scenario(tmp, "b"),
        "gain": _scenario(tmp, "gain", stiffness=100.0 * 1.01),
        "late": _scenario(tmp, "late", event_time=T_EVENT + 0.1),
    }
    return {k: _run(p, tmp / f"run_{k}") for k, p in cases.items()}


def _diff(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, dict]:
    code = main(["diff", *args, "--json"])
    return code, json.loads(capsys.readouterr().out)


def test_identical_runs_diff_to_zero(runs: dict[str, Path], capsys) -> None:
    code, report = _diff(capsys, str(runs["a"]), str(runs["b"]), "--channels", "tau,q,v,com,forces")
    assert code == 0
    assert report["channels"]
    assert all(c["max_abs"] == 0.0 for c in report["channels"])


def test_a_one_percent_gain_change_is_found_where_it_acts(runs: dict[str, Path], capsys) -> None:
    code, report = _diff(capsys, str(runs["gain"]), str(runs["a"]))
    assert code == 1
    beyond = [c for c in report["channels"] if c["first_beyond"] is not None]
    assert beyond
    # the torques that move most are the elbow's and those carrying the arm's reaction,
    # and nothing moves before the new target acts
    top = [c["name"] for c in report["channels"][:5]]
    assert "tau/l_elbow" in top and all(n.startswith("tau/") for n in top), top
    first = min(c["first_beyond"] for c in beyond)
    assert T_EVENT <= first < T_EVENT + 0.05


def test_an_event_moved_by_a_tenth_of_a_second_is_found_at_that_time(
    runs: dict[str, Path], capsys
) -> None:
    code, report = _diff(capsys, str(runs["late"]), str(runs["a"]))
    assert code == 1
    first = min(c["first_beyond"] for c in report["channels"] if c["first_beyond"] is not None)
    assert first == pytest.approx(T_EVENT, abs=0.005)
    # and the event itself is reported as moved: A (late) fires it 0.1 s after B
    [moved] = report["events"]
    assert moved["a"]["time"] == pytest.approx(T_EVENT + 0.1, abs=1e-9)
    assert moved["b"]["time"] == pytest.approx(T_EVENT, abs=1e-9)


def test_traces_of_different_joint_sets_are_incompatible(
    runs: dict[str, Path], tmp_path: Path, capsys
) -> None:
    trace = Trace.load(runs["a"])
    cut = trace.subset([c for c in trace.columns if not c.endswith("/l_elbow")])
    path = tmp_path / "cut.parquet"
    cut.write(path)
    code = main(["diff", str(path), str(runs["a"])])
    err = capsys.readouterr().err
    assert code == 2
    assert "l_elbow" in err


def test_golden_update_then_check_passes_and_a_change_fails(
    runs: dict[str, Path], tmp_path: Path, capsys
) -> None:
    golden = tmp_path / "golden"
    scenario = runs["a"].parent / "a.toml"
    assert main(["golden", str(scenario), "--dir", str(golden), "--update"]) == 0
    assert "created" in capsys.readouterr().out
    assert main(["golden", str(scenario), "--dir", str(golden)]) == 0
    assert "ok" in capsys.readouterr().out
    # the same golden name with the 1 % gain change fails, naming the moved torque
    changed = tmp_path / "a.toml"
    changed.write_text(scenario.read_text().replace("stiffness = 100.0", "stiffness = 101.0"))
    assert main(["golden", str(changed), "--dir", str(golden)]) == 1
    out = capsys.readouterr().out
    assert "FAILED" in out and "tau/l_elbow" in out


def test_a_truncated_trace_is_a_clear_error(runs: dict[str, Path], tmp_path: Path, capsys) -> None:
    data = (runs["a"] / "trace.parquet").read_bytes()
    bad = tmp_path / "trace.parquet"
    bad.write_bytes(data[: len(data) // 2])
    assert main(["diff", str(bad), str(runs["a"])]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err


def test_an_unreadable_golden_trace_exits_2_and_update_replaces_it(
    runs: dict[str, Path], tmp_path: Path, capsys
) -> None:
    golden = tmp_path / "golden"
    golden.mkdir()
    (golden / "a.parquet").write_bytes(b"not a parquet file")
    scenario = runs["a"].parent / "a.toml"
    assert main(["golden", str(scenario), "--dir", str(golden), "--duration", "0.1"]) == 2
    assert "UNREADABLE" in capsys.readouterr().out
    args = ["golden", str(scenario), "--dir", str(golden), "--duration", "0.1", "--update"]
    assert main(args) == 0
    assert main(["golden", str(scenario), "--dir", str(golden)]) == 0
