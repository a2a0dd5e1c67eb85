"""Acceptance figures of the walk (paper §5.3, ``scenarios/walk.toml``) from a run
directory, as JSON.

    uv run python tools/walk_acceptance.py RUN_DIR [--from T] [--margin M] [--distance D]

Everything is measured on the simulator's state as the trace records it:

- ``base_forward``: displacement of the base (root_link origin) along the walk's
  heading (from the feet at the start), from ``T`` (default: the walk task's
  activation, i.e. after getting up) to the end (m);
- ``final_base_speed``: the largest base speed over the last 0.5 s, from central
  differences of the base position (m/s);
- ``zmp_inside``: share of control steps from ``T`` on whose ZMP — computed from DART's contact
  forces — lies inside the convex hull of the sole corners of the feet in contact
  (simulator's normal force above ``CONTACT_FORCE`` N) with ``margin`` (5 mm);
- ``slip``: per foot, the largest horizontal displacement of its sole frame
  within one stance (a run of steps with the controller's contact on), m;
- ``clearance``: per swing (contact off), the apex of the sole frame above its
  lift-off height (m), and the share of the swing's middle 80 % during which the
  simulator saw the foot touch the ground (should be 0);
- ``joint_limits``: the largest excursion beyond the (scenario-narrowed) position
  limits, rad, with the joint;
- ``zmp_plan_error``: RMS and largest distance (m) of that ZMP to the plan's ZMP
  reference, away from contact switches (``tools/fig8_walk.py``'s ``zmp_error``; for
  information, not a criterion);
- ``real_time_factor`` from ``summary.json``.

``pass`` holds each criterion (forward as planned ± 0.05 m, stops below 1 cm/s, no fall, ZMP
inside ≥ 99 % of steps, slip < 1 cm, swings clear the ground, joint limits within
1e-3 rad, real-time factor ≥ 0.5); ``ok`` is their conjunction. The planned distance
(``forward_goal``) is the walk's own: ``(steps − 1) × stride`` for a generator (its last
step brings the trailing foot alongside), and for explicit footsteps the advance of the
feet's midpoint from the start to each foot's last footprint along the heading;
``--distance`` gives it instead.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lqpscen import spec
from lqpscen.compile.setup import load_robot
from lqpscen.spec import models as sm
from lqpscen.trace.reader import Trace
from lqpscen.walk.behaviour import WalkSpec, profile_foot_frame
from lqpscen.walk.support import convex_hull, signed_distance

FloatArray = NDArray[np.float64]

#: A foot counts as in contact for the support polygon when DART's normal force on it
#: is above this (N).
CONTACT_FORCE = 5.0
#: A swing foot touches the ground when DART's normal force on it is above this (N).
TOUCH_FORCE = 1.0


def _walk_of(scenario: sm.Scenario) -> tuple[str, WalkSpec]:
    for name, task in scenario.tasks.items():
        if isinstance(task, WalkSpec):
            return name, task
    raise SystemExit("the run's scenario has no walk task")


def _runs(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """Half-open index intervals [a, b) where ``mask`` is True."""
    edges = np.diff(np.concatenate(([0], mask.astype(int), [0])))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))


def planned_distance(walk: WalkSpec, start: dict[str, FloatArray], heading: FloatArray) -> float:
    """How far the walk's plan moves the robot along ``heading`` (m): ``(steps − 1) ×
    stride`` for a generator; for footsteps, the midpoint of each foot's last footprint
    (a foot that never steps stays at ``start``, its sole frame [x, y] at t = 0) minus
    the midpoint of ``start``."""
    if walk.generator is not None:
        return (walk.generator.steps - 1) * walk.generator.stride
    end = dict(start)
    for fs in walk.footsteps or ():
        end[fs.foot] = np.asarray(fs.position, dtype=float)
    mid = 0.5 * (end["left"] + end["right"]) - 0.5 * (start["left"] + start["right"])
    return float(mid @ heading)


def _fig8() -> Any:
    """``tools/fig8_walk.py`` as a module (the tools are scripts, not a package)."""
    import importlib.util

    path = Path(__file__).resolve().with_name("fig8_walk.py")
    spec_ = importlib.util.spec_from_file_location("fig8_walk", path)
    if spec_ is None or spec_.loader is None:
        raise SystemExit(f"cannot load {path}")
    module = importlib.util.module_from_spec(spec_)
    spec_.loader.exec_module(module)
    return module


def acceptance(
    run_dir: Path,
    t_from: float | None = None,
    margin: float = 0.005,
    distance: float | None = None,
    tolerance: float = 0.05,
) -> dict[str, Any]:
    """Every acceptance figure of the walk, measured on the trace of ``run_dir``; the
    forward distance is judged against ``distance`` (m; default: the walk's plan)
    within ``tolerance`` (m)."""
    trace = Trace.load(run_dir)
    prov = trace.provenance
    name = prov.get("scenario_path") or "walk.toml"
    fmt = "yaml" if name.endswith((".yaml", ".yml")) else "toml"
    scenario = spec.loads(prov["scenario_text"], name, fmt)
    walk_name, walk = _walk_of(scenario)
    t = trace.time
    dt = float(np.median(np.diff(t)))
    feet = {"left": walk.feet.left, "right": walk.feet.right}
    # a foot without a frame walks on its robot profile's sole frame
    frames = {
        f: fs.frame or profile_foot_frame(scenario.robot.builtin, f) for f, fs in feet.items()
    }
    out: dict[str, Any] = {"run": str(run_dir), "duration": float(t[-1] + dt)}

    # base distance along the heading of the feet at the start, and final speed
    base = np.stack([trace.array(f"base/{a}") for a in "xyz"], axis=1)
    heading = np.array([1.0, 0.0])
    p0 = {f: np.array([trace.array(f"frame/{frames[f]}/{a}")[0] for a in "xy"]) for f, fs in
          feet.items()}  # fmt: skip
    lateral = p0["left"] - p0["right"]
    if np.linalg.norm(lateral) > 1e-6:
        lateral /= np.linalg.norm(lateral)
        heading = np.array([lateral[1], -lateral[0]])
    # from the walk's activation on (after getting up): the task's weight becomes > 0
    if t_from is None:
        w = trace.array(f"task/{walk_name}/weight")
        on = np.flatnonzero(w > 0)
        t_from = float(t[on[0]]) if on.size else float(t[0])
    out["forward_goal"] = {
        "distance": planned_distance(walk, p0, heading) if distance is None else distance,
        "tolerance": tolerance,
        "from": "argument"
        if distance is not None
        else ("generator" if walk.generator else "footsteps"),
    }
    k0 = int(np.searchsorted(t, t_from - 1e-9))
    out["walk_from"] = t_from
    out["base_forward"] = float((base[-1, :2] - base[k0, :2]) @ heading)
    vel = np.gradient(base, t, axis=0)
    last = t >= t[-1] - 0.5
    out["final_base_speed"] = float(np.linalg.norm(vel[last], axis=1).max())
    out["fell"] = (
        json.loads((run_dir / "summary.json").read_text()).get("status") != "ok"
        if (run_dir / "summary.json").exists()
        else None
    )

    # ZMP inside the support polygon of the feet the simulator sees in contact
    zmp = np.stack([trace.array("zmp/x"), trace.array("zmp/y")], axis=1)
    corners: dict[str, FloatArray] = {}
    fz: dict[str, FloatArray] = {}
    for foot, fs in feet.items():
        c = fs.contact
        n = sum(
            1 for col in trace.columns if col.startswith(f"contact/{c}/p") and col.endswith("/x")
        )
        corners[foot] = np.stack(
            [np.stack([trace.array(f"contact/{c}/p{i}/{a}") for a in "xy"], axis=1) for i in
             range(n)], axis=1,
        )  # fmt: skip
        fz[foot] = trace.array(f"contact/{c}/fz")
    # the first sample is recorded before the simulator's first step: no contact yet
    steps = np.flatnonzero(t >= max(t_from, t[0] + 0.5 * dt) - 1e-9)
    inside = 0
    worst = np.inf
    for k in steps:
        pts = [corners[f][k] for f in feet if fz[f][k] > CONTACT_FORCE]
        if not pts or not np.all(np.isfinite(zmp[k])):
            worst = min(worst, -np.inf)
            continue
        d = signed_distance(zmp[k], convex_hull(np.vstack(pts)))
        worst = min(worst, d)
        inside += d >= margin
    out["zmp_from"] = t_from
    out["zmp_inside"] = float(inside / max(1, steps.size))
    out["zmp_worst_margin"] = float(worst)
    # information, not a criterion: DART's ZMP against the plan's (tools/fig8_walk.py)
    out["zmp_plan_error"] = _fig8().zmp_error(trace)

    # stance slip and swing clearance, per foot
    slip: dict[str, float] = {}
    swings: list[dict[str, float | str]] = []
    for foot, fs in feet.items():
        sole = np.stack([trace.array(f"frame/{frames[foot]}/{a}") for a in "xyz"], axis=1)
        active = trace.array(f"contact/{fs.contact}/active") > 0.5
        worst_slip = 0.0
        for a, b in _runs(active):
            d = np.linalg.norm(sole[a:b, :2] - sole[a, :2], axis=1)
            worst_slip = max(worst_slip, float(d.max()))
        slip[foot] = worst_slip
        for a, b in _runs(~active):
            if b - a < 5 or a == 0:
                continue
            z0 = sole[a, 2]
            mid = slice(a + (b - a) // 10, b - (b - a) // 10)
            touching = float(np.mean(fz[foot][mid] > TOUCH_FORCE))
            swings.append(
                {
                    "foot": foot,
                    "lift_off": float(t[a]),
                    "touch_down": float(t[b - 1] + dt),
                    "apex": float(sole[a:b, 2].max() - z0),
                    "touching": touching,
                }
            )
    out["slip"] = slip
    out["swings"] = swings

    # joint limits (the scenario's narrowed ones)
    robot = load_robot(scenario)
    worst_j, worst_v = "", 0.0
    for i, j in enumerate(robot.joint_names):
        q = trace.array(f"q/{j}")
        lo, hi = robot.limits.q_min[i], robot.limits.q_max[i]
        v = float(max(0.0, lo - q.min(), q.max() - hi))
        if v > worst_v:
            worst_j, worst_v = j, v
    out["joint_limit_excess"] = {"joint": worst_j, "rad": worst_v}

    summary = run_dir / "summary.json"
    if summary.exists():
        s = json.loads(summary.read_text())
        out["status"] = s.get("status")
        out["real_time_factor"] = s.get("real_time_factor")
        out["wall_time"] = s.get("wall_time")
    passed = {
        "forward_as_planned": abs(out["base_forward"] - out["forward_goal"]["distance"])
        <= tolerance,
        "stops_below_1cm_s": out["final_base_speed"] < 0.01,
        "no_fall": out.get("status", "ok") == "ok",
        "zmp_inside_99pc": out["zmp_inside"] >= 0.99,
        "slip_below_1cm": max(slip.values()) < 0.01,
        "swing_clears": bool(swings)
        and all(float(s["apex"]) > 0.005 and float(s["touching"]) == 0.0 for s in swings),
        "joint_limits": worst_v <= 1e-3,
        "real_time_factor_0.5": (out.get("real_time_factor") or 0.0) >= 0.5,
    }
    out["pass"] = passed
    out["ok"] = all(passed.values())
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument(
        "--from", dest="t_from", type=float, default=None, help="ZMP check from (s)"
    )
    parser.add_argument("--margin", type=float, default=0.005, help="ZMP margin (m)")
    parser.add_argument(
        "--distance",
        type=float,
        default=None,
        help="forward distance to pass (m); default: the walk's plan",
    )
    parser.add_argument(
        "--tolerance", type=float, default=0.05, help="tolerance on the distance (m)"
    )
    args = parser.parse_args(argv)
    figures = acceptance(args.run_dir, args.t_from, args.margin, args.distance, args.tolerance)
    print(json.dumps(figures, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
