"""Acceptance figures of the box experiment (paper §5.2) from two run directories.

    uv run python tools/box_acceptance.py RUN_A RUN_SWITCH [--window 0.1] [--json-only]

``RUN_A`` is a run of ``scenarios/box.toml`` (weights interpolated), ``RUN_SWITCH`` one of
``scenarios/box_switch.toml`` (the same importance change as a step of the weights, in the
middle of box.toml's ramp after the lift) or of ``scenarios/box_levels.toml`` (a switch of
strict levels there). Prints one JSON document; every figure is measured on the
simulator's state in the traces:

* ``box``: final position error (m) against the target place and tilt (deg) of the box
  in RUN_A; whether it rests on its support after the release (speed over the last
  0.5 s, height above the rest height, no closure force). The target place is derived
  from the scenario: the hands' targets of the last event before the release (their
  mean, minus the mean handle offset) in x and y, and the box's initial height (it is
  put down on the table it was taken from) in z;
* ``robot``: run status, lowest base height, feet slip (largest horizontal displacement
  of any contact point of a foot from where it was at t = 0, m);
* ``bend``: how far the robot bent to reach the box (paper §4.3): the chest frame's
  rotation from its orientation at t = 0 (upright), as a rotation vector in world axes
  (rad), at the lift in RUN_A — its y component (forward pitch for a robot facing +x or
  −x) and its norm; ``ok`` when the norm is at least ``BEND_GOAL``;
* ``torque_continuity``: the transition after the lift (``tools/fig6_box.py``): the
  largest torque step |τ[k] − τ[k−1]| (N·m, any joint) of each run inside RUN_A's weight
  ramp that starts at the lift, the lift's own jump left out, and their ``ratio``
  (RUN_SWITCH / RUN_A ≥ ``fig6_box.RATIO_GOAL`` required: both runs change the same
  thing there, one smoothly, one at once); for context, lift and put-down instants
  (the events that grasp and release) and, for the torso and arm joints, the largest
  step inside and outside the windows of ``--window`` s around them;
* ``joint_limits``: the largest excursion beyond any joint's position limits (rad; ≤ 0
  means inside) in each run;
* ``real_time_factor`` of each run (``summary.json``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lqpscen import api
from lqpscen.compile.setup import load_robot
from lqpscen.maths.rotations import matrix_to_quat, quat_to_matrix, quat_to_rotvec
from lqpscen.model.state import State
from lqpscen.trace.reader import Trace

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the sibling tool fig6_box
import fig6_box  # noqa: E402

FloatArray = NDArray[np.float64]
ARM_OR_TORSO = ("torso", "shoulder", "elbow", "wrist")
#: the chest must have turned at least this far from upright at the grasp (rad)
BEND_GOAL = 0.35


def _events(trace: Trace) -> tuple[float | None, float | None]:
    lift = put = None
    for e in trace.events:
        actions = " ".join(str(a) for a in e.get("actions", []))
        if lift is None and "grasp " in actions:
            lift = float(e["time"])
        if put is None and "release " in actions and "(not held)" not in actions:
            put = float(e["time"])
    return lift, put


def _target_place(scenario: Any, obj: str, release_time: float) -> FloatArray:
    """Where the scenario puts the object down (see the module docstring)."""
    o = scenario.world.object(obj)
    if o is None:
        raise SystemExit(f"the scenario has no object '{obj}'")
    start = np.asarray(o.pose.position, dtype=float)
    grasps = [g for e in scenario.events for g in (e.grasp or []) if g.point.startswith(obj)]
    hand_task = {}
    for name, t in scenario.tasks.items():
        frame = getattr(t, "frame", None)
        for g in grasps:
            if frame == g.hand:
                hand_task[name] = g
    targets: dict[str, FloatArray] = {}
    for e in scenario.events:
        if e.at is None or e.at >= release_time - 1e-9:
            continue
        for name, change in (e.set_target or {}).items():
            pos = change.get("position")  # set_target: new references by target field
            value = pos.get("target") if isinstance(pos, dict) else pos
            if name in hand_task and isinstance(value, list | tuple):
                targets[name] = np.asarray(value, dtype=float)
    if not targets:
        return start
    offsets = [np.asarray(o.points[hand_task[n].point.split(".", 1)[1]]) for n in targets]
    place = np.mean(list(targets.values()), axis=0) - np.mean(offsets, axis=0)
    place[2] = start[2]
    return np.asarray(place, dtype=np.float64)


def _tilt_deg(quat_xyzw: FloatArray) -> float:
    """Angle (deg) between the box's z axis and the world's."""
    R = quat_to_matrix(quat_xyzw)
    return math.degrees(math.acos(max(-1.0, min(1.0, float(R[2, 2])))))


def _max_step(tau: FloatArray, mask: NDArray[np.bool_]) -> float:
    """Largest |τ[k+1] − τ[k]| over the steps k whose both ends lie where ``mask``."""
    if len(tau) < 2:
        return 0.0
    d = np.abs(np.diff(tau, axis=0)).max(axis=1)
    keep = mask[1:] & mask[:-1]
    return float(d[keep].max()) if keep.any() else 0.0


def _joint_excursion(trace: Trace, robot: Any) -> float:
    worst = -math.inf
    for i, j in enumerate(robot.joint_names):
        q = trace.array(f"q/{j}")
        lo, hi = robot.limits.q_min[i], robot.limits.q_max[i]
        worst = max(worst, float(np.max(q - hi)), float(np.max(lo - q)))
    return worst


def _chest_rotation(trace: Trace, robot: Any, t: float) -> FloatArray:
    """The chest's rotation from its orientation at t = 0, a rotation vector in world
    axes (rad), at the first row at or after ``t``."""
    base = ("x", "y", "z", "qx", "qy", "qz", "qw")

    def chest(k: int) -> FloatArray:
        q = np.concatenate(
            [
                [trace.array(f"base/{c}")[k] for c in base],
                [trace.array(f"q/{j}")[k] for j in robot.joint_names],
            ]
        )
        robot.update(State(q, np.zeros(robot.nv_robot)))
        return np.asarray(robot.frame_pose("chest").rotation)

    k = min(int(np.searchsorted(trace.time, t - 1e-9)), len(trace) - 1)
    R = chest(k) @ chest(0).T
    return np.asarray(quat_to_rotvec(matrix_to_quat(R)), dtype=np.float64)


def _feet_slip(trace: Trace) -> float:
    slip = 0.0
    for col in trace.columns:
        if col.startswith("contact/") and col.endswith("/x") and "/p" in col:
            base = col[:-2]
            xy = np.stack([trace.array(f"{base}/x"), trace.array(f"{base}/y")], axis=1)
            slip = max(slip, float(np.max(np.linalg.norm(xy - xy[0], axis=1))))
    return slip


def _summary(run: Path) -> dict[str, Any]:
    path = run / "summary.json"
    return dict(json.loads(path.read_text())) if path.is_file() else {}


def measure(run_a: Path, run_s: Path, window: float = 0.1, obj: str = "box") -> dict[str, Any]:
    """Every acceptance figure of the box experiment (see the module docstring)."""
    ta, ts = Trace.load(run_a), Trace.load(run_s)
    scenario = api.validate_text(ta.metadata["scenario_text"], ta.metadata.get("scenario_path", ""))
    robot = load_robot(scenario)
    lift, put = _events(ta)
    lift_s, put_s = _events(ts)
    out: dict[str, Any] = {"runs": {"box": str(run_a), "switch": str(run_s)}}

    # the box
    t = ta.time
    p = np.stack([ta.array(f"object/{obj}/{k}") for k in "xyz"], axis=1)
    quat = np.stack([ta.array(f"object/{obj}/q{k}") for k in "xyzw"], axis=1)
    target = _target_place(scenario, obj, put if put is not None else math.inf)
    error = float(np.linalg.norm(p[-1] - target))
    tilt = _tilt_deg(quat[-1])
    last = t >= t[-1] - 0.5
    speed = np.linalg.norm(np.diff(p[last], axis=0), axis=1) / np.diff(t[last])
    closure_cols = [c for c in ta.columns if c.startswith("closure/")]
    held_at_end = any(abs(ta.array(c)[-1]) > 1e-9 for c in closure_cols)
    rest_z = float(target[2])  # the initial height: put back on the table it came from
    rest_speed = float(speed.max()) if len(speed) else math.nan
    resting = bool(
        put is not None and not held_at_end and rest_speed < 0.01 and abs(p[-1, 2] - rest_z) < 0.005
    )
    out["box"] = {
        "target": target.tolist(),
        "final_position": p[-1].tolist(),
        "position_error_m": error,
        "tilt_deg": tilt,
        "max_speed_last_0.5s_m_per_s": rest_speed,
        "height_above_rest_m": float(p[-1, 2] - rest_z),
        "held_at_end": held_at_end,
        "resting": resting,
        "ok": bool(error < 0.03 and tilt < 10.0 and resting),
    }

    # the robot
    sa, ss = _summary(run_a), _summary(run_s)
    slip_a, slip_s = _feet_slip(ta), _feet_slip(ts)
    out["robot"] = {
        "status": {"box": sa.get("status"), "switch": ss.get("status")},
        "min_base_height_m": {
            "box": float(ta.array("base/z").min()),
            "switch": float(ts.array("base/z").min()),
        },
        "feet_slip_m": {"box": slip_a, "switch": slip_s},
        "ok": bool(sa.get("status") == "ok" and slip_a < 0.005),
    }

    rotation = _chest_rotation(ta, robot, lift) if lift is not None else None
    out["bend"] = {
        "at_s": lift,
        "chest_rotation_rad": None if rotation is None else rotation.tolist(),
        "chest_pitch_rad": None if rotation is None else float(rotation[1]),
        "chest_angle_rad": None if rotation is None else float(np.linalg.norm(rotation)),
        "goal_rad": BEND_GOAL,
        "ok": bool(rotation is not None and np.linalg.norm(rotation) >= BEND_GOAL),
    }

    # torque continuity
    joints = [j for j in robot.joint_names if any(k in j for k in ARM_OR_TORSO)]
    tau_a = np.stack([ta.array(f"tau/{j}") for j in joints], axis=1)
    tau_s = np.stack([ts.array(f"tau/{j}") for j in joints], axis=1)
    instants = [x for x in (lift, put) if x is not None]

    def inside(time: FloatArray) -> NDArray[np.bool_]:
        m = np.zeros(len(time), dtype=bool)
        for x in instants:
            m |= np.abs(time - x) <= window / 2 + 1e-9
        return m

    in_a, in_s = inside(ta.time), inside(ts.time)
    a_out = _max_step(tau_a, ~in_a)
    s_in = _max_step(tau_s, in_s)
    # where the steps are largest, for the report
    da = np.abs(np.diff(tau_a, axis=0))
    k_a = int(np.argmax(np.where((~in_a[1:] & ~in_a[:-1])[:, None], da, -1.0).max(axis=1)))
    try:
        transition = fig6_box.measure({"smooth": ta, "switch": ts})
    except ValueError as exc:  # no ramp at the lift, or the runs lift at different times
        transition = {"error": str(exc), "window_s": None, "runs": {}, "ratios": {}}
    ratio = transition["ratios"].get("switch/smooth", 0.0)
    out["torque_continuity"] = {
        "transition_window_s": transition["window_s"],
        "transition_error": transition.get("error"),
        "box_max_step_in_transition_Nm": transition["runs"].get("smooth"),
        "switch_max_step_in_transition_Nm": transition["runs"].get("switch"),
        "ratio": ratio,
        "ratio_goal": fig6_box.RATIO_GOAL,
        "joints": joints,
        "lift_s": lift,
        "put_down_s": put,
        "switch_lift_s": lift_s,
        "switch_put_down_s": put_s,
        "window_s": window,
        "box_max_step_outside_windows_Nm": a_out,
        "box_max_step_outside_windows_at": {
            "time": float(ta.time[k_a + 1]),
            "joint": joints[int(np.argmax(da[k_a]))],
        },
        "switch_max_step_inside_windows_Nm": s_in,
        "box_max_step_inside_windows_Nm": _max_step(tau_a, in_a),
        "switch_max_step_outside_windows_Nm": _max_step(tau_s, ~in_s),
        "ok": bool(ratio >= fig6_box.RATIO_GOAL),
    }
    out["joint_limits"] = {
        "max_excursion_rad": {
            "box": _joint_excursion(ta, robot),
            "switch": _joint_excursion(ts, robot),
        },
    }
    out["joint_limits"]["ok"] = bool(max(out["joint_limits"]["max_excursion_rad"].values()) <= 1e-6)
    out["real_time_factor"] = {
        "box": sa.get("real_time_factor"),
        "switch": ss.get("real_time_factor"),
    }
    out["ok"] = all(
        out[k]["ok"] for k in ("box", "robot", "bend", "torque_continuity", "joint_limits")
    )
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_a", type=Path, help="run directory of scenarios/box.toml")
    parser.add_argument("run_switch", type=Path, help="run directory of scenarios/box_switch.toml")
    parser.add_argument("--window", type=float, default=0.1, help="window around lift/put-down (s)")
    args = parser.parse_args(argv)
    result = measure(args.run_a, args.run_switch, args.window)
    print(json.dumps(result, indent=2))
    return 0 if result["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
