"""Synthetic traces with every kind of column: for tests, demos and benchmarks of the
trace tools before (or without) running a simulation.

The signals are smooth, deterministic functions of time and a seed (sums of
sines with random amplitudes and phases), shaped like a standing robot's: a base
at 0.6 m, contacts with four points each, tasks whose errors decay and whose
weights ramp. They are not physically consistent with each other. Rows are
built by the run's own :class:`~lqpscen.trace.recorder.TraceRecorder`, so the
columns are a run's.
"""

from __future__ import annotations

import json
from collections.abc import Sequence

import numpy as np

from lqpscen.trace.provenance import collect_provenance
from lqpscen.trace.reader import Trace
from lqpscen.trace.recorder import FloatArray, TraceRecorder, TraceSchema
from lqpscen.trace.writer import TraceWriter

DEFAULT_JOINTS = ("l_hip_pitch", "l_knee", "l_ankle_pitch", "r_hip_pitch", "r_knee", "torso_pitch")

#: a sole's four corners (m) about its centre, which is at y = ±0.07 on the ground
_FOOT_POINTS = ((0.08, 0.035), (0.08, -0.035), (-0.08, -0.035), (-0.08, 0.035))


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
    robot_mass: float | None = None,
) -> TraceWriter:
    """A :class:`TraceWriter` filled with ``steps`` rows and one event at half time;
    ``robot_mass`` (kg), when given, is recorded in the metadata as a run records it."""
    rng = np.random.default_rng(seed)
    schema = TraceSchema(
        joints=tuple(joints),
        tasks=tuple(tasks),
        frames=tuple(frames),
        objects=tuple(objects),
        contacts=dict.fromkeys(contacts, len(_FOOT_POINTS)),
    )
    meta = collect_provenance(
        f'[scenario]\nname = "synthetic-{seed}"\n',
        "synthetic.toml",
        {
            "robot": robot,
            "urdf": "",
            "joints": json.dumps(list(joints)),
            "dt": repr(dt),
            "objects": json.dumps({o: {"shape": "box", "size": [0.2, 0.2, 0.2]} for o in objects}),
            **({} if robot_mass is None else {"robot_mass": repr(robot_mass)}),
        },
    )
    writer = TraceWriter(schema.columns, meta)
    recorder = TraceRecorder(schema, writer)
    # Every signal for all steps at once (steps × n), then one recorded row per step.
    # The random draws keep their order: the same seed gives the same trace.
    time = np.arange(steps) * dt
    nj = len(joints)
    amp = rng.uniform(0.2, 1.0, size=nj) * q_amplitude
    freq = rng.uniform(0.3, 2.0, size=nj)
    phase = rng.uniform(0, 2 * np.pi, size=nj)
    tau_amp = rng.uniform(1.0, 20.0, size=nj)
    w = 2 * np.pi * freq
    arg = np.outer(time, w) + phase
    q = amp * np.sin(arg)
    v = amp * w * np.cos(arg)
    tau = tau_amp * np.sin(arg + 0.5)
    sway = 0.01 * np.sin(2 * np.pi * 0.5 * time)
    zeros = np.zeros(steps)
    base_p = np.stack([sway, 0.5 * sway, 0.6 + 0.002 * np.cos(time)], axis=1)
    base_q = np.stack([zeros, zeros, np.sin(0.05 * sway), np.cos(0.05 * sway)], axis=1)
    com = np.stack([0.02 + sway, 0.5 * sway, 0.5 + 0.001 * np.sin(time)], axis=1)
    zmp = np.stack([0.02 + 1.2 * sway, 0.6 * sway], axis=1)
    iterations = 8 + (np.arange(steps) % 3)
    solve_ms = rng.uniform(0.3, 0.6, size=steps)
    step_ms = rng.uniform(0.6, 1.0, size=steps)
    nt = len(tasks)
    task_error = np.empty((steps, nt))
    task_weight = np.empty((steps, nt))
    task_level = np.empty((steps, nt))
    for k in range(nt):
        task_error[:, k] = 0.05 * np.exp(-time / (0.3 + k)) + 1e-4
        task_weight[:, k] = 1.0 + k * np.clip(time / max(steps * dt, dt), 0, 1)
        task_level[:, k] = float(k)
    frame_p = np.empty((steps, len(frames), 3))
    for i in range(len(frames)):
        for a, base in enumerate((0.3, 0.1, 0.8)):
            frame_p[:, i, a] = base + 0.05 * np.sin(time + rng.uniform(0, 6))
    object_p = np.empty((steps, 3))
    object_p[:, :2] = (0.35, 0.0)
    object_p[:, 2] = 0.55 + 0.1 * np.clip(time - steps * dt / 2, 0, None)
    upright = np.array([0.0, 0.0, 0.0, 1.0])
    nc = len(contacts)
    fz = np.empty((steps, nc))
    points: list[FloatArray] = []
    qp_force = np.empty((steps, nc, 3))
    sim_force = np.empty((steps, nc, 3))
    for i in range(nc):
        y = 0.07 if i % 2 == 0 else -0.07
        fz[:, i] = 160.0 + 5 * np.sin(3 * time + i)
        points.append(np.array([(dx, y + dy, 0.0) for dx, dy in _FOOT_POINTS]))
        for out, scale in ((qp_force, 0.99), (sim_force, 1.0)):
            out[:, i, 0] = 2 * np.sin(time + i)
            out[:, i, 1] = 1 * np.cos(time + i)
            out[:, i, 2] = fz[:, i] * scale
    active = np.ones(nc)
    for n in range(steps):
        recorder.record(
            time[n],
            q=q[n],
            v=v[n],
            tau=tau[n],
            base=(base_p[n], base_q[n]),
            com=com[n],
            zmp=zmp[n],
            task_error=task_error[n],
            task_weight=task_weight[n],
            task_level=task_level[n],
            frames=frame_p[n],
            objects=[(object_p[n], upright)] * len(objects),
            env_force=np.zeros((len(objects), 3)),  # touching nothing
            contact_active=active,
            contact_fz=fz[n],
            contact_points=points,
            qp_force=qp_force[n],
            sim_force=sim_force[n],
            status=0,
            iterations=float(iterations[n]),
            solve_ms=solve_ms[n],
        )
        recorder.commit(step_ms[n])
    if steps:
        half = float(time[steps // 2])
        writer.add_event(half, "lift", [{"set_weight": {"posture": {"to": 2.0, "over": 0.5}}}])
    return writer


def synthetic_trace(**kwargs: object) -> Trace:
    """The :class:`Trace` of :func:`synthetic_writer` (same keyword arguments)."""
    writer = synthetic_writer(**kwargs)  # type: ignore[arg-type]
    table = writer.to_table()
    return Trace.from_table(table)
