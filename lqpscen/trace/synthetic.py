"""Synthetic traces with every kind of column: for tests, demos and benchmarks of the
trace tools before (or without) running a simulation.

The signals are smooth, deterministic functions of time and a seed (sums of
sines with random amplitudes and phases), shaped like a standing robot's: a base
at 0.6 m, contacts with four points each, tasks whose errors decay and whose
weights ramp. They are not physically consistent with each other.
"""

from __future__ import annotations

import json
from collections.abc import Sequence

import numpy as np

from lqpscen.trace import columns as C
from lqpscen.trace.provenance import collect_provenance
from lqpscen.trace.reader import Trace
from lqpscen.trace.writer import TraceWriter

DEFAULT_JOINTS = ("l_hip_pitch", "l_knee", "l_ankle_pitch", "r_hip_pitch", "r_knee", "torso_pitch")


def synthetic_writer(
    joints: Sequence[str] = DEFAULT_JOINTS,
    steps: int = 1000,
    dt: float = 1e-3,
    seed: int = 0,
    tasks: Sequence[str] = ("balance", "posture"),
    contacts: Sequence[str] = ("left_foot", "right_foot"),
    objects: Sequence[str] = ("box",),
    frames: Sequence[str] = ("l_hand",),
    robot: str = "icub",
    q_amplitude: float = 0.2,
) -> TraceWriter:
    """A :class:`TraceWriter` filled with ``steps`` rows and one event at half time."""
    rng = np.random.default_rng(seed)
    cols = [C.TIME]
    cols += C.joint_columns("q", list(joints))
    cols += C.joint_columns("v", list(joints))
    cols += C.joint_columns("tau", list(joints))
    cols += C.base_columns() + C.com_columns() + C.zmp_columns()
    for t in tasks:
        cols += C.task_columns(t)
    for f in frames:
        cols += C.frame_columns(f)
    for o in objects:
        cols += C.object_columns(o)
    for c in contacts:
        cols += C.contact_columns(c, 4)
    cols += C.solver_columns()
    meta = collect_provenance(
        f'[scenario]\nname = "synthetic-{seed}"\n',
        "synthetic.toml",
        {
            "robot": robot,
            "urdf": "",
            "joints": json.dumps(list(joints)),
            "dt": repr(dt),
            "objects": json.dumps({o: {"shape": "box", "size": [0.2, 0.2, 0.2]} for o in objects}),
        },
    )
    writer = TraceWriter(cols, meta)
    time = np.arange(steps) * dt
    nj = len(joints)
    amp = rng.uniform(0.2, 1.0, size=nj) * q_amplitude
    freq = rng.uniform(0.3, 2.0, size=nj)
    phase = rng.uniform(0, 2 * np.pi, size=nj)
    tau_amp = rng.uniform(1.0, 20.0, size=nj)
    out = np.empty((steps, len(cols)))
    out[:, 0] = time
    w = 2 * np.pi * freq
    arg = np.outer(time, w) + phase
    out[:, 1 : 1 + nj] = amp * np.sin(arg)
    out[:, 1 + nj : 1 + 2 * nj] = amp * w * np.cos(arg)
    out[:, 1 + 2 * nj : 1 + 3 * nj] = tau_amp * np.sin(arg + 0.5)
    idx = writer.index
    sway = 0.01 * np.sin(2 * np.pi * 0.5 * time)
    values: dict[str, np.ndarray] = {
        "base/x": sway,
        "base/y": 0.5 * sway,
        "base/z": 0.6 + 0.002 * np.cos(time),
        "base/qx": np.zeros(steps),
        "base/qy": np.zeros(steps),
        "base/qz": np.sin(0.05 * sway),
        "base/qw": np.cos(0.05 * sway),
        "com/x": 0.02 + sway,
        "com/y": 0.5 * sway,
        "com/z": 0.5 + 0.001 * np.sin(time),
        "zmp/x": 0.02 + 1.2 * sway,
        "zmp/y": 0.6 * sway,
        "solver/status": np.zeros(steps),
        "solver/iterations": 8 + (np.arange(steps) % 3),
        "solver/solve_ms": rng.uniform(0.3, 0.6, size=steps),
        "step_ms": rng.uniform(0.6, 1.0, size=steps),
    }
    for k, t in enumerate(tasks):
        values[f"task/{t}/error"] = 0.05 * np.exp(-time / (0.3 + k)) + 1e-4
        values[f"task/{t}/weight"] = 1.0 + k * np.clip(time / max(steps * dt, dt), 0, 1)
        values[f"task/{t}/level"] = np.full(steps, float(k))
    for f in frames:
        for a, base in zip("xyz", (0.3, 0.1, 0.8), strict=True):
            values[f"frame/{f}/{a}"] = base + 0.05 * np.sin(time + rng.uniform(0, 6))
    for o in objects:
        for a, base in zip(
            ("x", "y", "z", "qx", "qy", "qz", "qw"), (0.35, 0, 0.55, 0, 0, 0, 1), strict=True
        ):
            values[f"object/{o}/{a}"] = np.full(steps, float(base))
        values[f"object/{o}/z"] = 0.55 + 0.1 * np.clip(time - steps * dt / 2, 0, None)
    for i, c in enumerate(contacts):
        y = 0.07 if i % 2 == 0 else -0.07
        values[f"contact/{c}/active"] = np.ones(steps)
        values[f"contact/{c}/fz"] = 160.0 + 5 * np.sin(3 * time + i)
        for p, (dx, dy) in enumerate(
            ((0.08, 0.035), (0.08, -0.035), (-0.08, -0.035), (-0.08, 0.035))
        ):
            values[f"contact/{c}/p{p}/x"] = np.full(steps, dx)
            values[f"contact/{c}/p{p}/y"] = np.full(steps, y + dy)
            values[f"contact/{c}/p{p}/z"] = np.zeros(steps)
        for kind in ("qp_force", "sim_force"):
            values[f"{kind}/{c}/x"] = 2 * np.sin(time + i)
            values[f"{kind}/{c}/y"] = 1 * np.cos(time + i)
            values[f"{kind}/{c}/z"] = values[f"contact/{c}/fz"] * (
                1.0 if kind == "sim_force" else 0.99
            )
    for name, v in values.items():
        out[:, idx[name]] = v
    for row in out:
        writer.append(row)
    if steps:
        half = float(time[steps // 2])
        writer.add_event(half, "lift", [{"set_weight": {"posture": {"to": 2.0, "over": 0.5}}}])
    return writer


def synthetic_trace(**kwargs: object) -> Trace:
    """The :class:`Trace` of :func:`synthetic_writer` (same keyword arguments)."""
    writer = synthetic_writer(**kwargs)  # type: ignore[arg-type]
    table = writer.to_table()
    return Trace.from_table(table)
