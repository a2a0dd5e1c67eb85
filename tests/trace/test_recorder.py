"""The trace recorder: the schema's columns are a run's, rows round-trip through the
file, quaternions keep their sign continuous, and missing values are NaN as the
columns' docstring says."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from lqpscen import spec
from lqpscen.errors import TraceError
from lqpscen.trace import Trace, TraceWriter
from lqpscen.trace import columns as C
from lqpscen.trace.recorder import (
    FIXED_BASE_POSE,
    TraceRecorder,
    TraceSchema,
)
from lqpscen.trace.synthetic import synthetic_writer

ROOT = Path(__file__).resolve().parents[2]

SCHEMA = TraceSchema(
    joints=("a", "b"),
    tasks=("balance", "reach"),
    frames=("hand",),
    objects=("box",),
    contacts={"left": 4, "point": 1},
    closures=("grip",),
)


def _recorder(schema: TraceSchema = SCHEMA) -> TraceRecorder:
    return TraceRecorder(schema, TraceWriter(schema.columns, {"robot": "test"}))


def _values(rng: np.random.Generator) -> dict[str, Any]:
    """One step's values for :data:`SCHEMA`, all given."""
    quat = rng.normal(size=4)
    return {
        "q": rng.normal(size=2),
        "v": rng.normal(size=2),
        "tau": rng.normal(size=2),
        "base": (rng.normal(size=3), quat / np.linalg.norm(quat)),
        "com": rng.normal(size=3),
        "zmp": rng.normal(size=2),
        "task_error": rng.uniform(size=2),
        "task_weight": [1.0, 0.5],
        "task_level": [0, 1],
        "frames": rng.normal(size=(1, 3)),
        "objects": [(rng.normal(size=3), pin.rpy.rpyToMatrix(*rng.normal(size=3)))],
        "env_force": rng.normal(size=(1, 3)),
        "contact_active": [1.0, 0.0],
        "contact_fz": [150.0, 0.0],
        "contact_points": [rng.normal(size=(4, 3)), rng.normal(size=(1, 3))],
        "qp_force": rng.normal(size=(2, 3)),
        "sim_force": rng.normal(size=(2, 3)),
        "closure_force": rng.normal(size=(1, 3)),
        "status": 0,
        "iterations": 9.0,
        "solve_ms": 0.4,
    }


def _expected_columns(
    joints: list[str],
    tasks: list[str],
    frames: list[str],
    objects: list[str],
    contacts: dict[str, int],
    closures: list[str],
) -> list[str]:
    """The documented column order, spelled out group by group."""
    cols = [C.TIME]
    cols += C.joint_columns("q", joints) + C.joint_columns("v", joints)
    cols += C.joint_columns("tau", joints)
    cols += C.base_columns() + C.com_columns() + C.zmp_columns()
    cols += [c for t in tasks for c in C.task_columns(t)]
    cols += [c for f in frames for c in C.frame_columns(f)]
    cols += [c for o in objects for c in C.object_columns(o)]
    cols += [c for o in objects for c in C.env_force_columns(o)]
    cols += [c for n, k in contacts.items() for c in C.contact_columns(n, k)]
    cols += [c for n in closures for c in C.closure_columns(n)]
    return cols + C.solver_columns()


# ---------------------------------------------------------------------- the schema
def test_schema_columns_follow_the_documented_order() -> None:
    assert list(SCHEMA.columns) == _expected_columns(
        ["a", "b"], ["balance", "reach"], ["hand"], ["box"], {"left": 4, "point": 1}, ["grip"]
    )
    assert len(set(SCHEMA.columns)) == len(SCHEMA.columns)


@pytest.fixture(scope="module")
def box_loop() -> Any:
    """The control loop of the box scenario (objects, closures, grasp frames), not run:
    it needs no simulator to lay out its trace."""
    from lqpscen.control.loop import ControlLoop
    from lqpscen.control.run import compile_scenario

    program = compile_scenario(spec.load(ROOT / "scenarios" / "box.toml"))
    return ControlLoop(program, None, lambda cols: TraceWriter(cols, {}))  # type: ignore[arg-type]


def test_the_loop_records_the_schema_of_its_program(box_loop: Any) -> None:
    program = box_loop.program
    schema = box_loop.recorder.schema
    assert box_loop.writer.columns == schema.columns
    assert schema.objects == ("box",) and schema.closures and schema.contacts
    hands = [c.hand for c in program.closures.values()]
    assert set(hands) <= set(schema.frames)  # the recording draws closure forces there
    assert list(schema.columns) == _expected_columns(
        list(program.robot.joint_names),
        list(program.tasks),
        list(schema.frames),
        ["box"],
        {n: c.spec.n_points for n, c in program.contacts.items()},
        list(program.closures),
    )


def test_the_loop_columns_are_the_committed_golden_traces(box_loop: Any) -> None:
    """The golden traces were recorded before the recorder existed: same columns, in
    the same order (timing columns are not stored in golden traces)."""
    golden = Trace.load(ROOT / "tests" / "golden" / "box.parquet")
    cols = box_loop.recorder.schema.columns
    assert golden.columns == tuple(c for c in cols if c not in C.TIMING_COLUMNS)


def test_the_loop_contact_points_are_the_model_s(box_loop: Any) -> None:
    """The loop records contact points and frames without their Jacobians: the same
    numbers as the model's accessors."""
    robot = box_loop.robot
    rng = np.random.default_rng(3)
    lim = robot.limits
    joints = dict(zip(robot.joint_names, rng.uniform(lim.q_min, lim.q_max), strict=True))
    quat = rng.normal(size=4)
    robot.update(robot.state_from_posture(joints, rng.normal(size=3), quat / np.linalg.norm(quat)))
    row = box_loop.row
    row.place()
    start = 0
    for c in box_loop.program.contacts.values():
        want = robot.points_kinematics(c.spec.frame, c.spec.points).positions
        got = row.points[start : start + len(want)]
        assert got.tobytes() == want.tobytes(), c.name
        start += len(want)
    assert start == len(row.points)
    frames = box_loop.recorder.schema.frames
    assert frames and len(row.frames) == len(frames)
    for f, got in zip(frames, row.frames, strict=True):
        assert got.tobytes() == robot.frame_pose(f).translation.tobytes(), f


def test_synthetic_traces_have_a_schema_s_columns() -> None:
    w = synthetic_writer(steps=3, tasks=("t",), contacts=("c",), objects=(), frames=("f",))
    schema = TraceSchema(
        joints=[c[2:] for c in w.columns if c.startswith("q/")],
        tasks=["t"],
        frames=["f"],
        contacts={"c": 4},
    )
    assert w.columns == schema.columns
    assert len(w) == 3


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"joints": ("a", "a")}, "joints repeat: a"),
        ({"joints": ("a",), "tasks": ("t", "u", "t")}, "tasks repeat: t"),
        ({"joints": ("a",), "contacts": {"c": 0}}, "positive whole number of points"),
    ],
)
def test_schema_rejects_what_cannot_be_a_trace(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(TraceError, match=message):
        TraceSchema(**kwargs)


def test_recorder_needs_the_schema_s_writer() -> None:
    with pytest.raises(TraceError, match="not the trace schema's"):
        TraceRecorder(SCHEMA, TraceWriter(["time", "q/a"], {}))


# ---------------------------------------------------------------------- rows
def test_rows_round_trip_through_the_trace_file(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    rec = _recorder()
    steps = [_values(rng) for _ in range(5)]
    for k, values in enumerate(steps):
        rec.record(k * 1e-3, **values)
        rec.commit(0.8 + k)
    trace = Trace.load(rec.writer.write(tmp_path / "trace.parquet"))
    assert trace.columns == SCHEMA.columns

    def col(name: str) -> np.ndarray:
        return trace.array(name)

    np.testing.assert_array_equal(col("time"), np.arange(5) * 1e-3)
    for k, s in enumerate(steps):
        assert [col(f"q/{j}")[k] for j in "ab"] == list(s["q"])
        assert [col(f"tau/{j}")[k] for j in "ab"] == list(s["tau"])
        assert [col(f"base/{a}")[k] for a in "xyz"] == list(s["base"][0])
        quat = np.array([col(f"base/{a}")[k] for a in ("qx", "qy", "qz", "qw")])
        assert abs(quat @ s["base"][1]) == pytest.approx(1.0)  # the same rotation
        assert [col(f"task/reach/{f}")[k] for f in ("error", "weight", "level")] == [
            s["task_error"][1],
            0.5,
            1.0,
        ]
        assert [col(f"frame/hand/{a}")[k] for a in "xyz"] == list(s["frames"][0])
        p, R = s["objects"][0]
        assert [col(f"object/box/{a}")[k] for a in "xyz"] == list(p)
        q = pin.Quaternion(R)
        got = [col(f"object/box/{a}")[k] for a in ("qx", "qy", "qz", "qw")]
        assert got in ([q.x, q.y, q.z, q.w], [-q.x, -q.y, -q.z, -q.w])
        assert [col(f"env_force/box/{a}")[k] for a in "xyz"] == list(s["env_force"][0])
        assert col("contact/left/active")[k] == 1.0 and col("contact/point/active")[k] == 0.0
        assert col("contact/left/fz")[k] == 150.0
        assert [col(f"contact/left/p3/{a}")[k] for a in "xyz"] == list(s["contact_points"][0][3])
        assert [col(f"contact/point/p0/{a}")[k] for a in "xyz"] == list(s["contact_points"][1][0])
        assert [col(f"qp_force/point/{a}")[k] for a in "xyz"] == list(s["qp_force"][1])
        assert [col(f"sim_force/left/{a}")[k] for a in "xyz"] == list(s["sim_force"][0])
        assert [col(f"closure/grip/{a}")[k] for a in "xyz"] == list(s["closure_force"][0])
        assert (col("solver/status")[k], col("solver/iterations")[k]) == (0.0, 9.0)
        assert (col("solver/solve_ms")[k], col("step_ms")[k]) == (0.4, 0.8 + k)


def test_a_fixed_base_records_the_identity_pose() -> None:
    rec = _recorder()
    values = _values(np.random.default_rng(1))
    values["base"] = None
    rec.record(0.0, **values)
    i = SCHEMA.columns.index("base/x")
    assert tuple(rec.row[i : i + 7]) == FIXED_BASE_POSE == (0, 0, 0, 0, 0, 0, 1)


def test_missing_values_are_nan_as_documented() -> None:
    """No ZMP (no load on the ground), a task not evaluated, no QP solution; and a
    value recorded at one step does not leak into the next where it is missing."""
    rec = _recorder()
    rng = np.random.default_rng(2)
    rec.record(0.0, **_values(rng))
    rec.commit(1.0)
    values = _values(rng)
    values.update(
        zmp=None,
        task_error=[0.1, np.nan],
        qp_force=None,
        iterations=None,
        solve_ms=None,
        status=-2,
    )
    rec.record(1e-3, **values)
    row = dict(zip(SCHEMA.columns, rec.row, strict=True))
    assert np.isnan(row["zmp/x"]) and np.isnan(row["zmp/y"])
    assert row["task/balance/error"] == 0.1 and np.isnan(row["task/reach/error"])
    assert row["task/reach/weight"] == 0.5  # its weight and level are still known
    assert all(np.isnan(row[f"qp_force/{n}/{a}"]) for n in ("left", "point") for a in "xyz")
    assert np.isnan(row["solver/iterations"]) and np.isnan(row["solver/solve_ms"])
    assert row["solver/status"] == -2
    assert np.isnan(row["step_ms"])  # until commit
    rec.commit(2.0)
    rec.record(2e-3, q=[0, 0], v=[0, 0], tau=[0, 0], com=[0, 0, 0], status=-1)
    row = dict(zip(SCHEMA.columns, rec.row, strict=True))
    given = {C.TIME, "solver/status", *C.base_columns()}
    given |= {c for c in SCHEMA.columns if c.split("/")[0] in ("q", "v", "tau", "com")}
    assert all(np.isnan(v) for c, v in row.items() if c not in given), [
        c for c, v in row.items() if c not in given and not np.isnan(v)
    ]


def test_an_empty_schema_records_joints_and_solver_only(tmp_path: Path) -> None:
    schema = TraceSchema(joints=("a",))
    rec = _recorder(schema)
    rec.record(
        0.0, q=[1.0], v=[2.0], tau=[3.0], com=[0, 0, 0], frames=[], contact_points=[], status=0
    )
    rec.commit(0.5)
    trace = Trace.load(rec.writer.write(tmp_path / "trace.parquet"))
    assert trace.array("tau/a")[0] == 3.0 and trace.array("step_ms")[0] == 0.5


def test_commit_needs_a_recorded_row() -> None:
    rec = _recorder()
    with pytest.raises(TraceError, match="call record first"):
        rec.commit(1.0)
    rec.record(0.0, **_values(np.random.default_rng(3)))
    rec.commit(1.0)
    with pytest.raises(TraceError, match="call record first"):
        rec.commit(1.0)  # each row is appended once
    assert len(rec.writer) == 1


def test_object_poses_must_match_the_schema() -> None:
    values = _values(np.random.default_rng(4))
    values["objects"] = []
    with pytest.raises(TraceError, match="0 object poses for 1 objects"):
        _recorder().record(0.0, **values)


# ---------------------------------------------------------------------- quaternions
def _yaw(angle: float) -> np.ndarray:
    return np.array([0.0, 0.0, np.sin(angle / 2), np.cos(angle / 2)])


def _record_base(quats: list[np.ndarray]) -> np.ndarray:
    rec = _recorder(TraceSchema(joints=()))
    out = []
    for quat in quats:
        rec.record(0.0, q=[], v=[], tau=[], com=[0, 0, 0], base=([0, 0, 0], quat), status=0)
        out.append(rec.row[4:8].copy())
    return np.array(out)


def test_quaternions_stay_continuous_through_w_zero_and_sign_flips() -> None:
    """A yaw turning through π (w crosses 0: the plain half-angle formula flips the
    sign there) and inputs given with random signs record one continuous curve."""
    angles = np.linspace(2.5, 4.0, 61)  # through π
    rng = np.random.default_rng(5)
    given = [_yaw(a) * rng.choice([-1.0, 1.0]) for a in angles]
    out = _record_base(given)
    for g, o in zip(given, out, strict=True):
        assert np.array_equal(o, g) or np.array_equal(o, -g)  # the same rotation, exactly
    assert np.all(np.sum(out[1:] * out[:-1], axis=1) > 0)  # continuous
    assert out[0][np.argmax(np.abs(out[0]))] > 0  # the first: largest component positive
    # the recorded w changes sign once, smoothly, rather than jumping back
    assert np.all(np.diff(out[:, 3]) < 0)


def test_the_first_quaternion_sign_does_not_depend_on_the_input_sign() -> None:
    """Two runs that differ in the last bits near a yaw of π (w ≈ ±0), whose inputs
    come with opposite signs, record the same quaternions up to those bits."""
    a = _record_base([_yaw(np.pi - 1e-12), _yaw(np.pi + 1e-3)])
    b = _record_base([-_yaw(np.pi + 1e-12), -_yaw(np.pi + 1e-3)])
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-11)
    assert a[0][2] > 0  # z, the largest component, positive
    np.testing.assert_array_equal(
        _record_base([_yaw(0.3), _yaw(0.4)]), _record_base([-_yaw(0.3), -_yaw(0.4)])
    )


def test_object_quaternions_are_continuous_per_object() -> None:
    schema = TraceSchema(joints=(), objects=("a", "b"))
    rec = _recorder(schema)
    angles = np.linspace(3.0, 3.3, 7)
    rows = []
    for k, angle in enumerate(angles):
        objects = [
            ([0, 0, 0], pin.rpy.rpyToMatrix(0.0, 0.0, angle)),
            ([0, 0, 0], -_yaw(-angle) if k % 2 else _yaw(-angle)),
        ]
        rec.record(0.0, q=[], v=[], tau=[], com=[0, 0, 0], objects=objects, status=0)
        rows.append(rec.row.copy())
    for name in ("a", "b"):
        i = schema.columns.index(f"object/{name}/qx")
        quats = np.array(rows)[:, i : i + 4]
        assert np.all(np.sum(quats[1:] * quats[:-1], axis=1) > 0), name
