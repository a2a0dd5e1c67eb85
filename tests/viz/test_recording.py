"""The rerun recording: the file verifies, its link poses are the robot's forward
kinematics, its entity tree is the documented one, meshes resolve. The quaternions and
the convex hull it uses are tested in tests/maths."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lqpscen.errors import ModelError, TraceError
from lqpscen.trace import Trace, compare
from lqpscen.trace.synthetic import synthetic_trace
from lqpscen.viz.recording import (
    FORCE_SCALE,
    WEIGHT_ARROW,
    force_scale,
    write_diff_recording,
    write_recording,
)
from lqpscen.viz.recording.urdf import parse_visuals, resolve_uri

pin = pytest.importorskip("pinocchio")
icub_models = pytest.importorskip("icub_models")


@pytest.fixture(scope="module")
def urdf() -> Path:
    return Path(icub_models.get_model_file("iCubGazeboV2_5"))


@pytest.fixture(scope="module")
def model(urdf: Path) -> object:
    return pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())


@pytest.fixture(scope="module")
def trace(model: object) -> Trace:
    joints = list(model.names[2:])  # type: ignore[attr-defined]
    return synthetic_trace(joints=joints, steps=60, q_amplitude=0.6, seed=4)


@pytest.fixture(scope="module")
def rrd(tmp_path_factory: pytest.TempPathFactory, trace: Trace, urdf: Path) -> Path:
    return write_recording(trace, tmp_path_factory.mktemp("rec") / "recording.rrd", urdf)


def _chunks(path: Path) -> dict[str, list[object]]:
    from rerun.chunk import RrdReader

    out: dict[str, list[object]] = {}
    for chunk in RrdReader(path).stream().to_chunks():
        out.setdefault(str(chunk.entity_path), []).append(chunk)
    return out


def _column(chunks: list[object], suffix: str) -> tuple[np.ndarray, np.ndarray]:
    """(sim_time in s, values) of the component column ending in ``suffix``."""
    for chunk in chunks:
        if chunk.is_static:  # type: ignore[attr-defined]
            continue
        rb = chunk.to_record_batch()  # type: ignore[attr-defined]
        names = rb.schema.names
        hits = [n for n in names if n.endswith(suffix)]
        if hits and "sim_time" in names:
            times = rb.column("sim_time").cast("int64").to_numpy() * 1e-9
            values = np.array(rb.column(hits[0]).to_pylist(), dtype=float)
            if values.ndim == 3 and values.shape[1] == 1:  # one instance per row
                values = values[:, 0]
            return times, values
    raise AssertionError(f"no column {suffix}")


def test_rrd_verifies(rrd: Path) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "rerun", "rrd", "verify", str(rrd)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert "verified without error" in done.stdout + done.stderr
    assert not list(rrd.parent.glob(".*.tmp"))


def test_link_poses_are_forward_kinematics(rrd: Path, trace: Trace, model: object) -> None:
    data = model.createData()  # type: ignore[attr-defined]
    chunks = _chunks(rrd)
    for link in ("l_hand", "r_foot", "head", "chest"):
        times, xyz = _column(chunks[f"/world/robot/{link}"], "translation")
        _, quat = _column(chunks[f"/world/robot/{link}"], "quaternion")
        assert len(times) == len(trace)
        fid = model.getFrameId(link, pin.BODY)  # type: ignore[attr-defined]
        for k in (0, 17, 59):
            q = pin.neutral(model)
            q[:7] = [trace.array(f"base/{a}")[k] for a in ("x", "y", "z", "qx", "qy", "qz", "qw")]
            for j, values in trace.group("q").items():
                q[model.joints[model.getJointId(j)].idx_q] = values[k]  # type: ignore[attr-defined]
            pin.framesForwardKinematics(model, data, q)
            m = data.oMf[fid]
            assert times[k] == pytest.approx(trace.time[k], abs=1e-9)
            np.testing.assert_allclose(xyz[k], m.translation, atol=2e-6)  # float32 in rerun
            expected = pin.Quaternion(m.rotation).coeffs()  # x, y, z, w
            assert min(np.abs(quat[k] - expected).max(), np.abs(quat[k] + expected).max()) < 2e-6


def test_entity_tree(rrd: Path, trace: Trace) -> None:
    paths = set(_chunks(rrd))
    expected = {
        "/world/robot/root_link/visual_0",
        "/world/objects/box",
        "/world/objects/box/shape",
        "/world/frames/l_hand",
        "/world/com",
        "/world/zmp",
        "/world/support_polygon",
        "/world/contacts/left_foot/points",
        "/world/contacts/left_foot/sim_force",
        "/world/contacts/right_foot/qp_force",
        "/plots/tau/l_knee",
        "/plots/task/balance/error",
        "/plots/task/posture/weight",
        "/plots/com/x",
        "/plots/zmp/y",
        "/plots/contact/left_foot/fz",
        "/plots/solver/solve_ms",
        "/events",
    }
    assert expected <= paths, expected - paths
    chunks = _chunks(rrd)
    _, tau = _column(chunks["/plots/tau/l_knee"], "scalars")
    np.testing.assert_array_equal(tau.ravel(), trace.array("tau/l_knee"))
    _, vec = _column(chunks["/world/contacts/left_foot/sim_force"], "vectors")
    f = np.stack([trace.array(f"sim_force/left_foot/{a}") for a in "xyz"], axis=1)
    np.testing.assert_allclose(vec.reshape(-1, 3), FORCE_SCALE * f, rtol=1e-6)


def test_diff_recording_holds_both_runs(tmp_path: Path, trace: Trace, urdf: Path) -> None:
    data = {c: trace.array(c).copy() for c in trace.columns}
    data["tau/l_knee"] += 1.0
    other = Trace(data, trace.metadata, trace.events)
    report = compare(other, trace)
    path = write_diff_recording(other, trace, report, tmp_path / "d.rrd", urdf_path=urdf)
    chunks = _chunks(path)
    assert {"/a/world/robot/l_hand", "/b/world/robot/l_hand", "/b/world"} <= set(chunks)
    _, diff = _column(chunks["/diff/tau/l_knee"], "scalars")
    np.testing.assert_allclose(diff.ravel(), 1.0, atol=1e-12)


def test_recording_without_a_urdf(tmp_path: Path) -> None:
    path = write_recording(synthetic_trace(steps=20), tmp_path / "r.rrd", None)
    paths = set(_chunks(path))
    assert "/plots/tau/l_knee" in paths and not any(p.startswith("/world/robot") for p in paths)


def test_trace_of_another_robot_is_refused(tmp_path: Path, urdf: Path) -> None:
    with pytest.raises(TraceError, match=r"joints \['l_knee_typo'\] are not in"):
        write_recording(synthetic_trace(steps=5, joints=("l_knee_typo",)), tmp_path / "x.rrd", urdf)
    assert not list(tmp_path.iterdir())  # nothing half-written left behind


def test_package_uris_resolve_like_icub_models(urdf: Path, tmp_path: Path) -> None:
    visuals = parse_visuals(urdf)
    assert len(visuals) == 39 and all(v.mesh is not None and v.mesh.is_file() for v in visuals)
    assert {v.scale for v in visuals} == {(0.001, 0.001, 0.001)}
    share = Path(icub_models.get_models_path()).parent.parent
    uri = "package://iCub/meshes/simmechanics/sim_sea_2-5_root_link_prt-binary.stl"
    assert (
        resolve_uri(uri, tmp_path / "x.urdf", [share]) == share / "iCub" / uri.split("iCub/", 1)[1]
    )
    with pytest.raises(ModelError, match="mesh 'package://nope/a.stl' not found"):
        resolve_uri("package://nope/a.stl", tmp_path / "x.urdf", [share])


def test_diff_command_writes_a_recording(tmp_path: Path, trace: Trace) -> None:
    from lqpscen.cli import main

    a = trace.write(tmp_path / "a" / "trace.parquet")
    data = {c: trace.array(c).copy() for c in trace.columns}
    data["tau/r_knee"][30:] += 0.2
    b = Trace(data, trace.metadata, trace.events).write(tmp_path / "b" / "trace.parquet")
    out = tmp_path / "both.rrd"
    assert main(["diff", str(a.parent), str(b.parent), "--recording", str(out)]) == 1
    chunks = _chunks(out)
    assert "/a/plots/tau/r_knee" in chunks and "/b/plots/tau/r_knee" in chunks
    _, diff = _column(chunks["/diff/tau/r_knee"], "scalars")
    np.testing.assert_allclose(
        diff.ravel(), np.where(np.arange(len(trace)) >= 30, -0.2, 0.0), atol=1e-12
    )


def test_closure_forces_are_arrows_at_their_frame(tmp_path: Path) -> None:
    base = synthetic_trace(steps=10)
    n = len(base)
    force = np.column_stack([np.linspace(0, 9, n), np.zeros(n), -30.0 * np.ones(n)])
    data = {c: base.array(c) for c in base.columns}
    data.update({f"closure/grasp/{a}": force[:, k] for k, a in enumerate("xyz")})
    meta = {**base.metadata, "closures": '{"grasp": "l_hand"}'}
    path = write_recording(Trace(data, meta, base.events), tmp_path / "c.rrd", None)
    chunks = _chunks(path)
    _, origins = _column(chunks["/world/closures/grasp"], "origins")
    _, vectors = _column(chunks["/world/closures/grasp"], "vectors")
    hand = np.stack([base.array(f"frame/l_hand/{a}") for a in "xyz"], axis=1)
    np.testing.assert_allclose(origins.reshape(-1, 3), hand, rtol=1e-6)
    np.testing.assert_allclose(vectors.reshape(-1, 3), FORCE_SCALE * force, rtol=1e-6, atol=1e-9)
    assert "/plots/closure/grasp/z" in chunks


def test_force_scale_follows_the_recorded_robot_mass() -> None:
    heavy = synthetic_trace(steps=5, robot_mass=90.3)
    assert force_scale(heavy) == pytest.approx(WEIGHT_ARROW / (90.3 * 9.81))
    # without it (or with a value that is no mass) the iCub's scale stays
    assert force_scale(synthetic_trace(steps=5)) == FORCE_SCALE
    for bad in ("heavy", "nan", "-3", "0"):
        meta = {**heavy.metadata, "robot_mass": bad}
        assert force_scale(Trace({c: heavy.array(c) for c in heavy.columns}, meta)) == FORCE_SCALE


def test_contact_arrows_draw_the_robot_weight_at_a_fixed_length(tmp_path: Path) -> None:
    """A 90 kg robot's foot force is drawn at the scale of its own weight: a force equal
    to the weight would be WEIGHT_ARROW long, as the iCub's is."""
    trace = synthetic_trace(steps=20, robot_mass=90.3)
    path = write_recording(trace, tmp_path / "heavy.rrd", None)
    _, vec = _column(_chunks(path)["/world/contacts/left_foot/qp_force"], "vectors")
    f = np.stack([trace.array(f"qp_force/left_foot/{a}") for a in "xyz"], axis=1)
    np.testing.assert_allclose(vec.reshape(-1, 3), WEIGHT_ARROW / (90.3 * 9.81) * f, rtol=1e-6)


def test_push_arrows_end_at_the_point_while_the_push_acts(tmp_path: Path) -> None:
    base = synthetic_trace(steps=10)
    n = len(base)
    on = (np.arange(n) >= 3) & (np.arange(n) < 6)
    force = np.column_stack([np.zeros(n), np.where(on, 40.0, 0.0), np.zeros(n)])
    point = np.column_stack([np.linspace(0, 0.01, n), np.zeros(n), 0.6 * np.ones(n)])
    data = {c: base.array(c) for c in base.columns}
    for k, a in enumerate("xyz"):
        data[f"push/shove/force_{a}"] = force[:, k]
        data[f"push/shove/torque_{a}"] = np.zeros(n)
        data[f"push/shove/point_{a}"] = point[:, k]
    path = write_recording(Trace(data, base.metadata, base.events), tmp_path / "p.rrd", None)
    chunks = _chunks(path)

    def drawn(suffix: str) -> np.ndarray:  # the arrows of the steps that have one
        for chunk in chunks["/world/pushes/shove"]:
            rb = chunk.to_record_batch()  # type: ignore[attr-defined]
            hits = [c for c in rb.schema.names if c.endswith(suffix)]
            if hits and not chunk.is_static:  # type: ignore[attr-defined]
                rows = rb.column(hits[0]).to_pylist()
                return np.array([r[0] for r in rows if r], dtype=float)
        raise AssertionError(suffix)

    origins, vectors = drawn("origins"), drawn("vectors")
    np.testing.assert_allclose(vectors, FORCE_SCALE * force[on], rtol=1e-6)
    np.testing.assert_allclose(origins + vectors, point[on], rtol=1e-6, atol=1e-9)
    assert "/plots/push/shove/force_y" in chunks
