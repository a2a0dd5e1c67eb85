"""lqpscen's controller step against a C++ peer: placo's ``DynamicsSolver``
(Rhoban, eiquadprog) on the same robot, tasks, contacts, limits and states.

The scene is ``tools/bench_step.py``'s: iCub on its two soles, a CoM task
(weight 10, kp 50, swaying 2 cm sideways), a chest orientation task (1, kp 30), a
left-hand position task (1, kp 60, a 6 cm circle) and a posture task over every
actuated joint (0.01, kp 10), damping 2√kp everywhere; torque, joint-position and
joint-velocity limits (the iCub profile's values, given to both); friction 0.8.

The two formulations, term by term:

- contacts: lqpscen holds 4 points per sole, each with a 4-facet pyramid
  ``|f_t| ≤ μ cos(π/4) f_n``; placo holds one planar contact per sole (a 6-D
  wrench at the centre of the same 0.16 × 0.072 m rectangle, CoP in the
  rectangle, ``|f_x|, |f_y| ≤ μ' f_z``), given ``μ' = 0.8 cos(π/4)`` so the
  force pyramids are the same; the contact rows are ``J v̇ + J̇ v = 0`` in both
  (placo's foot task hard, with kp = kd = 0);
- regularisation: lqpscen ``1e-4 ‖τ‖² + 1e-5 Σ‖fᵢ‖² + 1e-6 ‖v̇‖²``; placo
  ``torque_cost = 1e-4`` on the same torques, ``weight_forces = 1e-5 / 4`` on the
  wrench's force (the four points' share at an even split) and its internal
  1e-8 on every variable;
- joint position limits: lqpscen's anticipation (eq. 3, horizon 0.15 s) and
  placo's braking distance (``qdd_safe`` 1 rad/s²) differ, but neither is active
  on these states (the posture stays far from the limits);
- the chest error: lqpscen the quaternion's imaginary part ×2, placo log₃: equal
  to second order in the (sub-milliradian) error.

So on states where no inequality binds, both optimise the same cost under the
same equalities, and the two v̇ differ only by the regularisation terms;
``agreement`` reports the differences of v̇, τ and each sole's net wrench.

The states: one closed-loop run of lqpscen's weighted controller (v̇ integrated
each step, as in bench_step) records ``steps`` states; each of them is then
solved by the three controllers in one process, in an order that rotates at
every state, so that load from other processes spreads over all three alike.
Timed per state: setting the state, the model's update, the tasks and the
solve (placo: ``update_kinematics`` + targets + ``solve(False)``).

placo's wheels require an older Pinocchio than lqpscen's runtime: the ``bench``
dependency group is resolved apart (``[tool.uv] conflicts``) into its own
environment, where both controllers run on placo's Pinocchio (``bench_step.py``
times lqpscen on its own)::

    UV_PROJECT_ENVIRONMENT=.venv-bench uv run --no-dev --group bench \
        python tools/bench_peer.py [--steps 500] [--backend dense] [--contact-model both]

``--contact-model``: lqpscen's soles as 4 points each (62 QP variables), as one
6-D wrench each in the surface cone (``lqpscen.constraints.wrench_contact``, 50
variables, placo's own formulation), or both (the default; keys ``*_wrench``).

Prints one JSON document on stdout. Not a test: figures depend on the machine.
"""

from __future__ import annotations

import os

# one BLAS / OpenMP thread: the QPs are small and thread hand-offs only add jitter
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import importlib.metadata  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_step import FORCE_REG, TORQUE_REG, Scene, settings, stats  # noqa: E402

from lqpscen.model import Robot, State  # noqa: E402
from lqpscen.qp import Controller  # noqa: E402

FRICTION = 0.8
FACETS = 4
WEIGHTS = {"com": 10.0, "chest": 1.0, "hand": 1.0, "posture": 0.01}
GAINS = {"com": 50.0, "chest": 30.0, "hand": 60.0, "posture": 10.0}


class Ours:
    """One lqpscen controller (weighted or cascade) with its own robot and tasks."""

    def __init__(self, mode: str, dt: float, backend: str, contact_model: str = "points") -> None:
        self.robot = Robot.icub()
        self.scene = Scene(self.robot, contact_model)
        for c in self.scene.contacts:
            if c.friction != FRICTION or c.facets != FACETS:
                raise SystemExit("bench_step's contacts changed: update bench_peer")
        self.mode = mode
        self.ctrl = Controller(
            self.robot, self.scene.contacts, settings=settings(mode, dt, backend)
        )

    def step(self, state: State, t: float) -> Any:
        robot, sc = self.robot, self.scene
        robot.update(state)
        com = sc.com.evaluate(robot, t)
        chest = sc.chest.evaluate(robot, t)
        hand = sc.hand.evaluate(robot, t)
        posture = sc.posture.evaluate(robot, t)
        w = WEIGHTS
        if self.mode == "weighted":
            levels = [
                [(com, w["com"]), (chest, w["chest"]), (hand, w["hand"]), (posture, w["posture"])]
            ]
        else:
            levels = [[(com, 1.0)], [(chest, 1.0), (hand, 1.0)], [(posture, 1.0)]]
        return self.ctrl.solve(state, levels)


def _contact_frames(robot: Robot, scene: Scene) -> dict[str, tuple[str, np.ndarray, float, float]]:
    """Per sole: (parent sole frame, centre of the contact rectangle in it, length
    along its x, width along its y), from lqpscen's contact points."""
    out = {}
    for c in scene.contacts:
        sole = c.frame.replace("_foot", "_sole")
        P, S = robot.frame_pose(c.frame), robot.frame_pose(sole)
        world = c.points @ P.rotation.T + P.translation
        local = (world - S.translation) @ S.rotation
        if np.ptp(local[:, 2]) > 1e-9:
            raise SystemExit(f"{c.name}: contact points are not in a plane of {sole}")
        lo, hi = local.min(axis=0), local.max(axis=0)
        out[c.name] = (sole, (lo + hi) / 2.0, float(hi[0] - lo[0]), float(hi[1] - lo[1]))
    return out


class Peer:
    """placo's DynamicsSolver set up as the module docstring says."""

    def __init__(self, ours: Ours, dt: float) -> None:
        import icub_models
        import placo

        robot = ours.robot
        robot.update(ours.scene.state)
        self.frames = _contact_frames(robot, ours.scene)
        urdf = Path(str(robot.urdf_path)).read_text()
        extra = "".join(
            f'<link name="{name}_peer"/><joint name="{name}_peer_joint" type="fixed">'
            f'<parent link="{sole}"/><child link="{name}_peer"/>'
            f'<origin xyz="{c[0]:.17g} {c[1]:.17g} {c[2]:.17g}" rpy="0 0 0"/></joint>'
            for name, (sole, c, _, _) in self.frames.items()
        )
        urdf = urdf.replace("</robot>", extra + "</robot>")
        os.environ["ROS_PACKAGE_PATH"] = str(Path(icub_models.get_models_path()).parent)
        self._tmp = tempfile.TemporaryDirectory()
        path = Path(self._tmp.name) / "robot.urdf"
        path.write_text(urdf)
        flags = placo.Flags.collision_as_visual | placo.Flags.ignore_collisions
        pr = placo.RobotWrapper(str(path), flags)
        names = list(pr.joint_names())
        if names != list(robot.joint_names):
            raise SystemExit("placo's joint order differs from lqpscen's")
        lim = robot.limits
        for j, name in enumerate(names):
            pr.set_torque_limit(name, float(lim.tau_max[j]))
            pr.set_velocity_limit(name, float(lim.v_max[j]))
            pr.set_joint_limits(name, float(lim.q_min[j]), float(lim.q_max[j]))
        self.robot = pr
        s = placo.DynamicsSolver(pr)
        s.dt = dt
        s.torque_cost = TORQUE_REG
        self.contacts = {}
        for name, (_, _, length, width) in self.frames.items():
            ft = s.add_frame_task(f"{name}_peer", np.eye(4))
            ft.configure(f"{name}_peer", "hard", 1.0, 1.0)
            for part in (ft.position(), ft.orientation()):
                part.kp, part.kd = 0.0, 0.0
            contact = s.add_planar_contact(ft)
            contact.length, contact.width = length, width
            contact.mu = FRICTION * math.cos(math.pi / FACETS)
            contact.weight_forces = FORCE_REG / 4.0
            self.contacts[name] = (ft, contact)
        sc = ours.scene
        self.scene = sc
        self.com = s.add_com_task(np.zeros(3))
        self.com.configure("com", "soft", WEIGHTS["com"])
        self.chest = s.add_orientation_task("chest", sc.chest.reference.sample(0.0).value)
        self.chest.configure("chest", "soft", WEIGHTS["chest"])
        self.hand = s.add_position_task("l_hand", np.zeros(3))
        self.hand.configure("hand", "soft", WEIGHTS["hand"])
        self.posture = s.add_joints_task()
        q_ref = sc.posture.reference.sample(0.0).value
        self.posture.set_joints({n: float(q_ref[j]) for j, n in enumerate(names)})
        self.posture.configure("posture", "soft", WEIGHTS["posture"])
        for key, task in (
            ("com", self.com),
            ("chest", self.chest),
            ("hand", self.hand),
            ("posture", self.posture),
        ):
            task.kp, task.kd = GAINS[key], 2.0 * math.sqrt(GAINS[key])
        s.enable_torque_limits(True)
        s.enable_joint_limits(True)
        s.enable_velocity_limits(True)
        self.solver = s
        self._com_ref: Callable[[float], Any] = sc.com.reference.sample
        self._hand_ref: Callable[[float], Any] = sc.hand.reference.sample

    def step(self, state: State, t: float) -> Any:
        pr = self.robot
        pr.state.q = state.q
        pr.state.qd = state.v
        pr.update_kinematics()
        c, h = self._com_ref(t), self._hand_ref(t)
        self.com.target_world, self.com.dtarget_world = c.value, c.velocity
        self.com.ddtarget_world = c.acceleration
        self.hand.target_world, self.hand.dtarget_world = h.value, h.velocity
        self.hand.ddtarget_world = h.acceleration
        return self.solver.solve(False)

    def place_feet(self) -> None:
        """The foot tasks' targets: the soles where they are (their kp is 0, so
        the target only matters for the reported error)."""
        for name, (ft, _) in self.contacts.items():
            ft.T_world_frame = self.robot.get_T_world_frame(f"{name}_peer")


def record_states(steps: int, dt: float, backend: str) -> list[tuple[float, State]]:
    ours = Ours("weighted", dt, backend)
    state = ours.scene.state
    out = []
    for k in range(steps):
        t = k * dt
        out.append((t, state))
        sol = ours.step(state, t)
        state = ours.robot.integrate(state, sol.vdot, dt)
    return out


def _wrench_ours(sol: Any, name: str, origin: np.ndarray) -> np.ndarray:
    f, p = sol.contact_forces[name], sol.contact_points[name]
    return np.concatenate([f.sum(axis=0), np.cross(p - origin, f).sum(axis=0)])


def agreement(ours: Ours, peer: Peer, states: list[tuple[float, State]]) -> dict[str, Any]:
    """Differences between lqpscen's weighted step and placo on the same states."""
    rows = []
    for t, state in states:
        sol = ours.step(state, t)
        res = peer.step(state, t)
        if not res.success:
            raise SystemExit(f"placo failed at t = {t}")
        dv = np.abs(sol.vdot - res.qdd)
        dtau = np.abs(sol.tau - res.tau[6:])
        wrench = {}
        total_ours, total_peer = np.zeros(3), np.zeros(3)
        for name, (_, contact) in peer.contacts.items():
            T = peer.robot.get_T_world_frame(f"{name}_peer")
            R, o = T[:3, :3], T[:3, 3]
            w_peer = np.concatenate([R @ contact.wrench[:3], R @ contact.wrench[3:]])
            w_ours = _wrench_ours(sol, name, o)
            total_ours += w_ours[:3]
            total_peer += w_peer[:3]
            wrench[name] = {
                "force_N": np.round(w_ours[:3], 3).tolist(),
                "force_diff_N": round(float(np.abs(w_ours[:3] - w_peer[:3]).max()), 4),
                "moment_diff_Nm": round(float(np.abs(w_ours[3:] - w_peer[3:]).max()), 5),
            }
        rows.append(
            {
                "t": round(t, 4),
                "vdot_max_abs_diff": float(dv.max()),
                "vdot_rel_diff": float(
                    np.linalg.norm(sol.vdot - res.qdd) / np.linalg.norm(res.qdd)
                ),
                "vdot_norm": float(np.linalg.norm(res.qdd)),
                "tau_max_abs_diff_Nm": float(dtau.max()),
                "tau_max_abs_Nm": float(np.abs(res.tau[6:]).max()),
                "total_force_diff_N": round(float(np.abs(total_ours - total_peer).max()), 4),
                "wrench": wrench,
            }
        )
    return {
        "states": rows,
        "vdot_rel_diff_max": max(r["vdot_rel_diff"] for r in rows),
        "tau_max_abs_diff_Nm_max": max(r["tau_max_abs_diff_Nm"] for r in rows),
        "total_force_diff_N_max": max(r["total_force_diff_N"] for r in rows),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=500)
    parser.add_argument("--dt", type=float, default=0.001)
    parser.add_argument("--backend", choices=("dense", "sparse"), default="dense")
    parser.add_argument("--check", type=int, default=5, help="states compared (agreement)")
    parser.add_argument(
        "--contact-model",
        choices=("points", "wrench", "both"),
        default="both",
        help="lqpscen's sole contacts: 4 points each, one wrench each, or both timed",
    )
    args = parser.parse_args(argv)
    models = ("points", "wrench") if args.contact_model == "both" else (args.contact_model,)
    try:
        import placo  # noqa: F401
    except ImportError:
        raise SystemExit(
            "placo is not installed: see this script's docstring (benchmark-only group)"
        ) from None

    warm = 20
    states = record_states(args.steps + warm, args.dt, args.backend)
    runners: list[tuple[str, Callable[[State, float], Any]]] = []
    weighted: dict[str, Ours] = {}
    for model in models:
        suffix = "" if model == "points" else "_wrench"
        weighted[model] = Ours("weighted", args.dt, args.backend, model)
        cascade = Ours("hierarchical", args.dt, args.backend, model)
        runners += [("weighted" + suffix, weighted[model].step), ("cascade" + suffix, cascade.step)]
    peer = Peer(weighted[models[0]], args.dt)
    peer.place_feet()
    runners.append(("placo", peer.step))
    times: dict[str, list[float]] = {name: [] for name, _ in runners}
    clock = time.perf_counter
    n = len(runners)
    for k, (t, state) in enumerate(states):
        for j in range(n):
            name, fn = runners[(k + j) % n]
            t0 = clock()
            fn(state, t)
            elapsed = clock() - t0
            if k >= warm:
                times[name].append(elapsed * 1e3)
    check = [states[i] for i in np.linspace(warm, len(states) - 1, args.check).astype(int)]
    med = {k: float(np.median(v)) for k, v in times.items()}
    out: dict[str, Any] = {
        "machine": {
            "python": sys.version.split()[0],
            "platform": platform.platform(),
            "load_average": list(os.getloadavg()),
            "placo": importlib.metadata.version("placo"),
            "pinocchio": importlib.metadata.version("pin"),
        },
        "steps": args.steps,
        "dt": args.dt,
        "backend": args.backend,
        "contact_models": list(models),
        "step_ms": {k: stats(v) for k, v in times.items()},
    }
    for model in models:
        sx = "" if model == "points" else "_wrench"
        w, c = med["weighted" + sx], med["cascade" + sx]
        out[f"ratio_weighted{sx}_to_placo"] = round(w / med["placo"], 3)
        out[f"ratio_cascade{sx}_to_placo"] = round(c / med["placo"], 3)
        out[f"ratio_cascade{sx}_to_weighted{sx}"] = round(c / w, 3)
        out["agreement" + sx] = agreement(
            Ours("weighted", args.dt, args.backend, model), peer, check
        )
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
