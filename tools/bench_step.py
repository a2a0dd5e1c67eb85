"""Benchmark of one control step of the LQP controller (the speed notes of
:mod:`lqpscen.qp.controller`).

iCub stands on its two soles (8 contact points, 4-facet cones) with a CoM task
(swaying 2 cm sideways), a posture task, a chest orientation task and a left-hand
position task (a 6 cm circle). The motion is real: every step the solved v̇ is
integrated (semi-implicit Euler on the manifold), so consecutive QPs are the
consecutive states of a closed loop, not one frozen state. Run in weighted mode
(one QP) and as a 3-level cascade (CoM | chest + hand | posture).

Per step it times the model update, the task evaluation, the assembly and the
solve; a sample of the very QPs solved is then re-solved with cvxopt (the
paper's solver) and with PIQP alone (screening off) for the baseline ratios.
``screened_fraction`` is the share of QPs the solver's active-set screening
answered without PIQP iterations; ``cvxopt_speedup`` compares cvxopt with the
solver as used, ``cvxopt_speedup_piqp_only`` with PIQP's interior point alone.
Times are wall clock; ``p10`` is given beside ``median``/``p95`` because on a
shared machine the low percentile is the figure without preemption.

    uv run python tools/bench_step.py [--steps 500] [--cvxopt-sample 40] [--backend dense]
    uv run python tools/bench_step.py --contact-model wrench
    uv run python tools/bench_step.py --kinds momentum,relative_frame,gaze,cop,force,com_support,collision

``--kinds``: the weighted case alone, once as it is and once with each listed kind
added (a task at a small weight, or a constraint term), and the extra cost of each per
step (ms, medians); ``collision`` is 10 body pairs of the URDF's geometry (meshes as
convex hulls), ``com_support`` the support polygon of the two feet.

``--contact-model wrench``: each sole one 6-D wrench in its surface cone
(:mod:`lqpscen.constraints.wrench_contact`, 50 QP variables) instead of 4 points with
a pyramid each (62 variables).

Prints one JSON document on stdout. Not a test: figures depend on the machine.
"""

from __future__ import annotations

import os

# one BLAS / OpenMP thread: the QPs are small and thread hand-offs only add jitter
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402
import piqp  # noqa: E402

from lqpscen.constraints import ContactSpec  # noqa: E402
from lqpscen.model import Robot, State  # noqa: E402
from lqpscen.qp import Controller, ControllerSettings  # noqa: E402
from lqpscen.solve import QP, Solver, SolverSettings  # noqa: E402
from lqpscen.tasks import (  # noqa: E402
    Attached,
    ComTask,
    Fixed,
    FixedRotation,
    FrameOrientationTask,
    FramePositionTask,
    PostureTask,
    RefSample,
)

POSTURE = {
    "l_hip_pitch": 0.25,
    "r_hip_pitch": 0.25,
    "l_knee": -0.5,
    "r_knee": -0.5,
    "l_ankle_pitch": -0.25,
    "r_ankle_pitch": -0.25,
    "l_shoulder_pitch": -0.3,
    "r_shoulder_pitch": -0.3,
    "l_shoulder_roll": 0.3,
    "r_shoulder_roll": 0.3,
    "l_elbow": 0.6,
    "r_elbow": 0.6,
}


def stats(values: list[float]) -> dict[str, float]:
    """Median and 95th percentile, plus the 10th percentile: on a shared machine
    the low percentile shows the cost without preemption by other processes."""
    a = np.asarray(values, dtype=float)
    return {
        "median": round(float(np.median(a)), 4),
        "p95": round(float(np.percentile(a, 95)), 4),
        "p10": round(float(np.percentile(a, 10)), 4),
    }


TORQUE_REG, FORCE_REG, ACC_REG = 1e-4, 1e-5, 1e-6


def settings(mode: str, dt: float, backend: str) -> ControllerSettings:
    """Every setting the figures depend on, explicit: they must not move with the defaults."""
    return ControllerSettings(
        mode=mode,  # type: ignore[arg-type]
        dt=dt,
        horizon=0.15,
        joint_limits=True,
        velocity_limits=True,
        torque_limits=True,
        torque_regularisation=TORQUE_REG,
        force_regularisation=FORCE_REG,
        acceleration_regularisation=ACC_REG,
        solver=SolverSettings(backend=backend),  # type: ignore[arg-type]
    )


class Scene:
    """The standing robot, its contacts and its four tasks."""

    def __init__(self, robot: Robot, contact_model: str = "points") -> None:
        self.robot = robot
        self.state = robot.standing_state(POSTURE)
        robot.update(self.state)
        com0 = robot.com()
        hand0 = robot.frame_pose("l_hand").translation.copy()
        self.contacts = []
        for body in ("l_foot", "r_foot"):
            cps = robot.contact_points(body)
            self.contacts.append(
                ContactSpec(
                    body, cps.frame, cps.points, friction=0.8, facets=4, model=contact_model
                )
            )
        w_com, w_hand, r = 2 * np.pi * 0.5, 2 * np.pi * 0.4, 0.06

        def com_ref(t: float) -> RefSample:
            s, c = np.sin(w_com * t), np.cos(w_com * t)
            return RefSample(
                com0 + [0.0, 0.02 * s, 0.0],
                np.array([0.0, 0.02 * w_com * c, 0.0]),
                np.array([0.0, -0.02 * w_com**2 * s, 0.0]),
            )

        def hand_ref(t: float) -> RefSample:
            s, c = np.sin(w_hand * t), np.cos(w_hand * t)
            return RefSample(
                hand0 + [0.03, r * s, r * (c - 1.0)],
                np.array([0.0, r * w_hand * c, -r * w_hand * s]),
                np.array([0.0, -r * w_hand**2 * s, -r * w_hand**2 * c]),
            )

        self.com = ComTask("com", robot, Attached(com_ref, (3,)), kp=50.0)
        self.posture = PostureTask(
            "posture", robot, Fixed(robot.joint_positions(self.state).copy()), kp=10.0
        )
        self.chest = FrameOrientationTask(
            "chest",
            robot,
            FixedRotation(robot.frame_pose("chest").rotation.copy()),
            frame="chest",
            kp=30.0,
        )
        self.hand = FramePositionTask(
            "hand", robot, Attached(hand_ref, (3,)), frame="l_hand", kp=60.0
        )


def sample_indices(total: int, sample: int) -> set[int]:
    """The QPs (global index over the run) re-solved by the baselines: evenly spread."""
    return set(np.linspace(0, total - 1, min(sample, total)).round().astype(int).tolist())


#: the 10 body pairs of ``--kinds collision``
COLLISION_PAIRS = (
    ("l_hand", "r_hand"), ("l_hand", "chest"), ("r_hand", "chest"), ("l_hand", "head"),
    ("r_hand", "head"), ("l_forearm", "l_upper_leg"), ("r_forearm", "r_upper_leg"),
    ("l_hand", "l_upper_leg"), ("r_hand", "r_upper_leg"), ("l_forearm", "r_forearm"),
)  # fmt: skip


def extra_kind(kind: str, robot: Robot, scene: Scene) -> tuple[Any, float, list[Any]]:
    """The task (with its weight) or the constraint terms ``--kinds`` adds for ``kind``."""
    from lqpscen.constraints.collision import Collision, robot_body
    from lqpscen.constraints.com_support import ComSupport
    from lqpscen.tasks.cop import CopTask
    from lqpscen.tasks.force import ForceTask
    from lqpscen.tasks.frame_pose import PoseReference
    from lqpscen.tasks.gaze import GazeTask
    from lqpscen.tasks.momentum import MomentumTask, StackedReference
    from lqpscen.tasks.relative_frame import RelativeFrameTask

    lf = scene.contacts[0]
    if kind == "none":
        return None, 0.0, []
    if kind == "momentum":
        return (
            MomentumTask("m", robot, Fixed(np.zeros(6)), kp=10.0, mask=[0, 0, 0, 1, 1, 1]),
            0.1,
            [],
        )
    if kind == "relative_frame":
        rel = robot.frame_pose("l_hand").actInv(robot.frame_pose("r_hand"))
        ref = PoseReference(Fixed(rel.translation.copy()), FixedRotation(rel.rotation.copy()))
        task = RelativeFrameTask("rel", robot, ref, frame="r_hand", relative_to="l_hand", kp=30.0)
        return task, 0.5, []
    if kind == "gaze":
        target = robot.frame_pose("head").translation + [1.0, 0.2, -0.3]
        return GazeTask("g", robot, Fixed(target), frame="head", axis=[0, 0, 1], kp=30.0), 0.5, []
    if kind == "cop":
        cop = CopTask("cop", robot, Fixed(np.zeros(3)), contact=lf.name, body_frame=lf.frame,
                      points=lf.points, frame="l_sole")  # fmt: skip
        return cop, 1e-3, []
    if kind == "force":
        weight = robot.total_mass * 9.81 / 2
        ref = StackedReference(Fixed([0.0, 0.0, weight]), Fixed(np.zeros(3)))
        force = ForceTask("f", robot, ref, block=f"f/{lf.name}", frame=lf.frame, points=lf.points,
                          mask=[0, 0, 1, 0, 0, 0])  # fmt: skip
        return force, 1e-3, []
    if kind == "com_support":
        return None, 0.0, [ComSupport("support", scene.contacts, margin=0.02, horizon=0.15)]
    if kind == "collision":
        bodies = {n: robot_body(robot, n, None) for pair in COLLISION_PAIRS for n in pair}
        pairs = [(bodies[a], bodies[b]) for a, b in COLLISION_PAIRS]
        term = Collision("avoid", pairs, d_safe=0.01, d_influence=0.1, speed=0.3, reaction=0.02)
        return None, 0.0, [term]
    raise SystemExit(f"unknown kind {kind!r}")


def run(
    mode: str,
    steps: int,
    dt: float,
    backend: str,
    sample: int,
    extra: str = "none",
    contact_model: str = "points",
) -> dict[str, Any]:
    robot = Robot.icub()
    scene = Scene(robot, contact_model)
    extra_task, extra_weight, extra_terms = extra_kind(extra, robot, scene)
    ctrl = Controller(
        robot, scene.contacts, settings=settings(mode, dt, backend), terms=extra_terms
    )
    state: State = scene.state
    parts: dict[str, list[float]] = {
        k: [] for k in ("step", "update", "tasks", "assemble", "solve")
    }
    iterations: list[int] = []
    screened = 0
    # Only the QPs the baselines re-solve are kept: holding every step's arrays would
    # grow the heap by ~70 kB a step, and the page faults would be timed as assembly
    # (the control loop keeps none).
    kept: list[tuple[QP, float]] = []
    keep: set[int] | None = None
    n_qps = 0
    first: QP | None = None
    n_eq: list[int] = []
    warm = 20  # first steps: imports, allocations, PIQP set-up
    for k in range(steps + warm):
        t = k * dt
        t0 = time.perf_counter()
        robot.update(state)
        t1 = time.perf_counter()
        com = scene.com.evaluate(robot, t)
        chest = scene.chest.evaluate(robot, t)
        hand = scene.hand.evaluate(robot, t)
        posture = scene.posture.evaluate(robot, t)
        if mode == "weighted":
            levels = [[(com, 10.0), (chest, 1.0), (hand, 1.0), (posture, 0.01)]]
            if extra_task is not None:
                levels[0].append((extra_task.evaluate(robot, t), extra_weight))
        else:
            levels = [[(com, 1.0)], [(chest, 1.0), (hand, 1.0)], [(posture, 1.0)]]
        t2 = time.perf_counter()
        sol = ctrl.solve(state, levels)
        t3 = time.perf_counter()
        state = robot.integrate(state, sol.vdot, dt)
        if k < warm:
            continue
        parts["step"].append((t3 - t0) * 1e3)
        parts["update"].append((t1 - t0) * 1e3)
        parts["tasks"].append((t2 - t1) * 1e3)
        parts["assemble"].append(sol.assemble_ms)
        parts["solve"].append(sol.solve_ms)
        iterations.append(sol.iterations)
        screened += sum(1 for r in sol.levels if r.iterations == 0)
        if keep is None:
            keep = sample_indices(steps * len(sol.qps), sample)
            first, n_eq = sol.qps[0], [q.n_eq for q in sol.qps]
        for qp, rep in zip(sol.qps, sol.levels, strict=True):
            if n_qps in keep:
                kept.append((qp, rep.solve_ms))
            n_qps += 1
    if first is None:
        raise SystemExit("--steps must be at least 1")
    n_levels = n_qps // steps
    foot_drift = [float(np.abs(robot.frame_velocity(c.frame)).max()) for c in scene.contacts]
    robot.update(state)
    return {
        "levels": n_levels,
        "qp_size": {"n": first.n, "n_eq": n_eq, "n_in": first.n_in},
        "step_ms": stats(parts["step"]),
        "solve_ms": stats(parts["solve"]),
        "update_ms": stats(parts["update"]),
        "tasks_ms": stats(parts["tasks"]),
        "assemble_ms": stats(parts["assemble"]),
        "iterations": stats([float(i) for i in iterations]),
        "screened_fraction": round(screened / n_qps, 3),
        "hand_error_mm": round(
            1e3 * float(np.linalg.norm(scene.hand.evaluate(robot, steps * dt).error)), 2
        ),
        "foot_speed_max": max(foot_drift),
        "_kept": kept,
        "_extra": (robot, state, extra_terms),
    }


def cvxopt_solve(qp: QP) -> tuple[np.ndarray, float]:
    """Solve ``qp`` with cvxopt.solvers.qp (Gx ≤ h form); returns x and wall time (ms)."""
    from cvxopt import matrix, solvers

    solvers.options["show_progress"] = False
    n = qp.n
    rows, rhs = [], []
    fu, fl = np.isfinite(qp.h_u), np.isfinite(qp.h_l)
    rows += [qp.G[fu], -qp.G[fl]]
    rhs += [qp.h_u[fu], -qp.h_l[fl]]
    bu, bl = np.isfinite(qp.x_u), np.isfinite(qp.x_l)
    eye = np.eye(n)
    rows += [eye[bu], -eye[bl]]
    rhs += [qp.x_u[bu], -qp.x_l[bl]]
    G, h = np.vstack(rows), np.concatenate(rhs)
    args = [matrix(qp.P), matrix(qp.c), matrix(G), matrix(h)]
    if qp.n_eq:
        args += [matrix(qp.A), matrix(qp.b)]
    start = time.perf_counter()
    res = solvers.qp(*args)
    elapsed = (time.perf_counter() - start) * 1e3
    if res["status"] != "optimal":
        raise RuntimeError(f"cvxopt: {res['status']} on {qp.name}")
    return np.array(res["x"]).ravel(), elapsed


def baselines(result: dict[str, Any], backend: str) -> dict[str, Any]:
    kept: list[tuple[QP, float]] = result.pop("_kept")
    result.pop("_extra")  # per_kind's; the robot is no JSON
    cvx_ms, our_ms, piqp_ms, dx = [], [], [], []
    piqp_only: dict[str, Solver] = {}
    for qp, ours in kept:
        x_cvx, t_cvx = cvxopt_solve(qp)
        solver = piqp_only.setdefault(
            qp.name,
            Solver(SolverSettings(backend=backend, screening=False), qp.name),  # type: ignore[arg-type]
        )
        res = solver.solve(qp)
        cvx_ms.append(t_cvx)
        our_ms.append(ours)
        piqp_ms.append(res.solve_time * 1e3)
        dx.append(float(np.abs(res.x - x_cvx).max() / max(1.0, np.abs(x_cvx).max())))
    result["cvxopt_ms"] = stats(cvx_ms)
    result["piqp_only_solve_ms"] = stats(piqp_ms)
    result["cvxopt_speedup"] = round(float(np.median(cvx_ms) / np.median(our_ms)), 1)
    result["cvxopt_speedup_piqp_only"] = round(float(np.median(cvx_ms) / np.median(piqp_ms)), 1)
    result["cvxopt_max_rel_dx"] = float(max(dx))
    result["cvxopt_sample"] = len(kept)
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=500)
    parser.add_argument("--dt", type=float, default=0.001)
    parser.add_argument("--cvxopt-sample", type=int, default=40)
    parser.add_argument("--backend", choices=("dense", "sparse"), default="dense")
    parser.add_argument("--kinds", default="", help="comma list: see the module docstring")
    parser.add_argument(
        "--contact-model",
        choices=("points", "wrench"),
        default="points",
        help="the soles' contact model (lqpscen.constraints.wrench_contact)",
    )
    args = parser.parse_args(argv)
    if args.kinds:
        return per_kind(args.kinds.split(","), args.steps, args.dt, args.backend)
    out: dict[str, Any] = {
        "machine": {
            "python": sys.version.split()[0],
            "platform": platform.platform(),
            "piqp_instruction_set": getattr(piqp.DenseSolver, "__module__", ""),
            "load_average": list(os.getloadavg()),
        },
        "steps": args.steps,
        "dt": args.dt,
        "backend": args.backend,
        "contact_model": args.contact_model,
    }
    for mode, key in (("weighted", "weighted"), ("hierarchical", "cascade")):
        res = run(
            mode, args.steps, args.dt, args.backend, args.cvxopt_sample,
            contact_model=args.contact_model,
        )  # fmt: skip
        out[key] = baselines(res, args.backend)
    out["cvxopt_speedup"] = {k: out[k]["cvxopt_speedup"] for k in ("weighted", "cascade")}
    print(json.dumps(out, indent=2))
    return 0


def per_kind(kinds: list[str], steps: int, dt: float, backend: str) -> int:
    """The weighted case with each kind added: step cost and the extra over none (ms)."""
    out: dict[str, Any] = {"machine": {"load_average": list(os.getloadavg())}, "steps": steps}
    base: float | None = None
    for kind in ["none", *kinds]:
        res = run("weighted", steps, dt, backend, 0, extra=kind)
        res.pop("_kept")
        robot, state, terms = res.pop("_extra")
        step = res["step_ms"]
        if base is None:
            base = step["median"]
        out[kind] = {
            "step_ms": step,
            "extra_ms_median": round(step["median"] - base, 4),
            "tasks_ms": res["tasks_ms"],
            "assemble_ms": res["assemble_ms"],
            "solve_ms": res["solve_ms"],
            "screened_fraction": res["screened_fraction"],
            "qp_size": res["qp_size"],
        }
        if terms:  # a constraint: its own rows' cost per step, apart from the QP's growth
            out[kind]["term_fill_ms"] = fill_cost(robot, state, terms)
    print(json.dumps(out, indent=2))
    return 0


def fill_cost(robot: Robot, state: State, terms: list[Any]) -> dict[str, float]:
    """The time of the terms' ``fill`` alone at ``state`` (ms; 300 repetitions)."""
    from types import SimpleNamespace

    from lqpscen.constraints.base import TermRows

    robot.update(state)
    nv = robot.nv
    blocks = {
        "vdot": slice(0, nv),
        "f/l_foot": slice(nv, nv + 12),
        "f/r_foot": slice(nv + 12, nv + 24),
    }
    step = SimpleNamespace(
        robot=robot, state=state, workspace=SimpleNamespace(nv=nv, blocks=blocks)
    )
    times = []
    for term in terms:
        m = term.declare(None).inequalities
        rows = TermRows(np.zeros((0, nv)), np.zeros(0), np.zeros((m, nv)), np.zeros(m),
                        np.zeros(m), np.zeros((nv, 0)), slice(0, 0))  # fmt: skip
        for i in range(320):
            t0 = time.perf_counter()
            term.fill(step, rows, None)
            if i >= 20:
                times.append((time.perf_counter() - t0) * 1e3)
    return stats(times)


if __name__ == "__main__":
    raise SystemExit(main())
