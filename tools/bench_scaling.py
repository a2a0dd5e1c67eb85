"""How the controller step scales: its time against the robot's degrees of freedom,
the number of contact points, of tasks and of levels (docs/performance.md).

Every configuration is a robot standing on its two feet (the profile's foot
bodies), a CoM task swaying 1 cm sideways and a posture task, run in closed loop
(the solved v̇ integrated every step, as in ``bench_step.py``); the step timed is
``robot.update`` + the tasks + ``Controller.solve``. The series:

- ``dof``: the built-in robots (G1, iCub, TALOS), weighted;
- ``contact_points``: iCub with k × k grids of points over each sole's rectangle
  (4 to 36 points per foot), weighted;
- ``tasks``: iCub with 2 to 16 tasks (CoM, posture, then frame position tasks on
  the upper body's links held where they are), weighted;
- ``levels``: iCub's 6 tasks (CoM, both hands, chest, head, posture) spread over
  1 to 6 levels of a cascade (the CoM alone first, the posture alone last).

``piqp_fraction`` is the share of level solves the active-set screening left to
PIQP's interior point (each costs several times a screened solve). For each
series, ``growth`` compares the largest configuration with the smallest: a ratio
``time(n_max)/time(n_min)`` (10th percentiles) no larger than ``n_max/n_min`` is
growth no faster than linear (``linear_or_better``).

    uv run python tools/bench_scaling.py [--steps 200] [--plot docs/performance-scaling.png]

Prints one JSON document on stdout. Not a test: figures depend on the machine.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from lqpscen.constraints import ContactSpec  # noqa: E402
from lqpscen.model import Robot  # noqa: E402
from lqpscen.qp import Controller, ControllerSettings  # noqa: E402
from lqpscen.tasks import (  # noqa: E402
    Attached,
    ComTask,
    Fixed,
    FramePositionTask,
    PostureTask,
    RefSample,
)

#: upper-body links of iCub for the extra frame tasks, in the order they are added
ICUB_FRAMES = (
    "l_hand",
    "r_hand",
    "chest",
    "head",
    "l_forearm",
    "r_forearm",
    "l_upper_arm",
    "r_upper_arm",
    "neck_2",
    "torso_1",
    "l_shoulder_1",
    "r_shoulder_1",
    "l_shoulder_2",
    "r_shoulder_2",
)


def grid(points: np.ndarray, k: int) -> np.ndarray:
    """k × k points spread over the bounding rectangle of a sole's (planar) ``points``."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    span = hi - lo
    flat = int(np.argmin(span))  # the sole's normal axis (its points share it)
    axes = [a for a in range(3) if a != flat]
    u = np.linspace(lo[axes[0]], hi[axes[0]], k)
    w = np.linspace(lo[axes[1]], hi[axes[1]], k)
    out = np.empty((k * k, 3))
    out[:, flat] = points[0, flat]
    out[:, axes[0]] = np.repeat(u, k)
    out[:, axes[1]] = np.tile(w, k)
    return out


def measure(
    robot_name: str,
    steps: int,
    *,
    mode: str = "weighted",
    n_tasks: int = 2,
    n_levels: int = 1,
    points_grid: int | None = None,
) -> dict[str, Any]:
    robot = Robot.builtin(robot_name)
    feet = [robot.profile.feet[s].body for s in ("left", "right")]
    posture = robot.posture("half_sitting") if robot_name == "talos" else {}
    if robot_name == "icub":
        posture = {"l_knee": -0.5, "r_knee": -0.5, "l_hip_pitch": 0.25, "r_hip_pitch": 0.25}
        posture |= {"l_ankle_pitch": -0.25, "r_ankle_pitch": -0.25}
    state = robot.standing_state(posture, feet)
    robot.update(state)
    contacts = []
    for body in feet:
        cps = robot.contact_points(body)
        pts = cps.points if points_grid is None else grid(cps.points, points_grid)
        contacts.append(ContactSpec(body, cps.frame, pts, friction=0.8, facets=4))
    com0 = robot.com().copy()
    w = 2 * np.pi * 0.5

    def com_ref(t: float) -> RefSample:
        s, c = np.sin(w * t), np.cos(w * t)
        return RefSample(
            com0 + [0.0, 0.01 * s, 0.0],
            np.array([0.0, 0.01 * w * c, 0.0]),
            np.array([0.0, -0.01 * w * w * s, 0.0]),
        )

    tasks: list[Any] = [ComTask("com", robot, Attached(com_ref, (3,)), kp=50.0)]
    for frame in ICUB_FRAMES[: max(n_tasks - 2, 0)]:
        p0 = robot.frame_pose(frame).translation.copy()
        tasks.append(FramePositionTask(frame, robot, Fixed(p0), frame=frame, kp=30.0))
    tasks.append(PostureTask("posture", robot, Fixed(robot.joint_positions(state).copy()), kp=10.0))
    if mode == "weighted":
        weights = [10.0] + [1.0] * (len(tasks) - 2) + [0.01]
        groups = [list(range(len(tasks)))]
    else:
        middle = list(range(1, len(tasks) - 1))
        inner = max(n_levels - 2, 0)
        groups = [[0]]
        groups += [middle[i::inner] for i in range(inner)] if inner else []
        if n_levels >= 2:
            groups.append([len(tasks) - 1])
        else:
            groups = [list(range(len(tasks)))]
        weights = [1.0] * len(tasks)
    settings = ControllerSettings(mode=mode, dt=0.001)  # type: ignore[arg-type]
    ctrl = Controller(robot, contacts, settings=settings)
    times, warm = [], 20
    solves = piqp = 0
    dt = settings.dt
    for k in range(steps + warm):
        t = k * dt
        t0 = time.perf_counter()
        robot.update(state)
        terms = [task.evaluate(robot, t) for task in tasks]
        levels = [[(terms[i], weights[i]) for i in g] for g in groups if g]
        sol = ctrl.solve(state, levels)
        t1 = time.perf_counter()
        state = robot.integrate(state, sol.vdot, dt)
        if k >= warm:
            times.append((t1 - t0) * 1e3)
            solves += len(sol.levels)
            piqp += sum(1 for r in sol.levels if r.iterations > 0)
    a = np.asarray(times)
    return {
        "robot": robot_name,
        "nv": robot.nv,
        "points": sum(c.n_points for c in contacts),
        "tasks": len(tasks),
        "levels": len([g for g in groups if g]),
        "n": sol.qps[0].n,
        "median_ms": round(float(np.median(a)), 4),
        "p95_ms": round(float(np.percentile(a, 95)), 4),
        "p10_ms": round(float(np.percentile(a, 10)), 4),
        "piqp_fraction": round(piqp / max(solves, 1), 3),
    }


def growth(rows: list[dict[str, Any]], key: str) -> dict[str, Any]:
    """Size and time ratios of the largest and smallest configuration; the time from
    the 10th percentile (the cost without preemption, on a shared machine) and, beside
    it, the median's."""
    first, last = rows[0], rows[-1]
    size = last[key] / first[key]
    cost = last["p10_ms"] / first["p10_ms"]
    return {
        "size_ratio": round(size, 3),
        "time_ratio_p10": round(cost, 3),
        "time_ratio_median": round(last["median_ms"] / first["median_ms"], 3),
        "linear_or_better": bool(cost <= size),
    }


def plot(out: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(14, 3.2))
    for ax, (series, key, label) in zip(
        axes,
        (
            ("dof", "nv", "degrees of freedom nv"),
            ("contact_points", "points", "contact points"),
            ("tasks", "tasks", "tasks"),
            ("levels", "levels", "levels (cascade)"),
        ),
        strict=True,
    ):
        rows = out[series]["rows"]
        x = [r[key] for r in rows]
        ax.plot(x, [r["median_ms"] for r in rows], "o-", label="median")
        ax.plot(x, [r["p10_ms"] for r in rows], ".--", label="p10")
        ax.set_xlabel(label)
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("controller step (ms)")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--plot", type=Path, default=None, help="write the figure (PNG) here")
    args = parser.parse_args(argv)
    n = args.steps
    out: dict[str, Any] = {
        "machine": {
            "python": sys.version.split()[0],
            "platform": platform.platform(),
            "load_average": list(os.getloadavg()),
        },
        "steps": n,
    }
    series = {
        "dof": ([measure(r, n) for r in ("g1", "icub", "talos")], "nv"),
        "contact_points": ([measure("icub", n, points_grid=k) for k in (2, 3, 4, 6)], "points"),
        "tasks": ([measure("icub", n, n_tasks=m) for m in (2, 4, 8, 12, 16)], "tasks"),
        "levels": (
            [measure("icub", n, mode="hierarchical", n_tasks=6, n_levels=k) for k in range(1, 7)],
            "levels",
        ),
    }
    for name, (rows, key) in series.items():
        rows.sort(key=lambda r, key=key: r[key])
        out[name] = {"rows": rows, "growth": growth(rows, key)}
    out["machine"]["load_average_end"] = list(os.getloadavg())
    if args.plot is not None:
        plot(out, args.plot)
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
