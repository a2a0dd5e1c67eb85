"""The paper's Fig. 8 from a walk run: CoM and ZMP seen from above with the footprints,
and CoM / ZMP against time, to a PNG.

    uv run python tools/fig8_walk.py RUN_DIR OUT.png

It prints the PNG's path and the RMS and largest distance of DART's ZMP to the plan's
from the walk's activation on, leaving out ``SWITCH_MARGIN`` around every contact
switch (:func:`zmp_error`).

The ZMP is the one computed from DART's contact forces (trace columns ``zmp/x|y``);
the ZMP reference is the footstep plan's, rebuilt as the walk runtime builds it (from
the sole frames' poses when the walk task becomes active); footprints are the sole
corners (``contact/<foot>/p<i>``) in the middle of each stance.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from lqpscen import spec  # noqa: E402
from lqpscen.trace.reader import Trace  # noqa: E402
from lqpscen.viz._figures import save_png  # noqa: E402
from lqpscen.walk import FootPose, convex_hull  # noqa: E402
from lqpscen.walk.behaviour import (  # noqa: E402
    SOLE_BOX_CENTRE,
    WalkSpec,
    build_plan,
    profile_foot_frame,
)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    edges = np.diff(np.concatenate(([0], mask.astype(int), [0])))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))


#: Rows within this time of a contact switch (s) are left out of the ZMP error: DART's
#: contact forces, hence its ZMP, jump there by construction.
SWITCH_MARGIN = 0.02


def sole_centre(
    trace: Trace, walk: Any, sole: dict[str, np.ndarray], yaw: float, k0: int
) -> tuple[float, float]:
    """Centre of the feet's contact points in their sole frames (m, x forward, y outward;
    both feet averaged) at row ``k0``, from the trace's ``contact/<foot>/p<i>`` columns:
    the walk runtime's ``sole_centre``, where it puts each foot's ZMP point (the sole
    frames taken level, at heading ``yaw``). Without point columns, the iCub sole box's
    centre the plan defaults to."""
    c, s = math.cos(yaw), math.sin(yaw)
    xs, ys = [], []
    for foot in ("left", "right"):
        name = getattr(walk.feet, foot).contact
        n = sum(
            1 for col in trace.columns if col.startswith(f"contact/{name}/p") and col.endswith("/x")
        )
        if n == 0:
            return SOLE_BOX_CENTRE
        points = np.array(
            [[trace.array(f"contact/{name}/p{i}/{a}")[k0] for a in "xy"] for i in range(n)]
        )
        d = points.mean(axis=0) - sole[foot][:2]
        xs.append(c * d[0] + s * d[1])
        ys.append((-s * d[0] + c * d[1]) * (1.0 if foot == "left" else -1.0))
    return (sum(xs) / 2.0, sum(ys) / 2.0)


def _walk_plan(trace: Trace) -> tuple[Any, str, Any, int, np.ndarray, np.ndarray]:
    """(scenario, walk task name, walk spec, activation row, DART's ZMP (n, 2), the
    plan's ZMP reference (n, 2), NaN before the activation)."""
    prov = trace.provenance
    name = prov.get("scenario_path") or "walk.toml"
    fmt = "yaml" if name.endswith((".yaml", ".yml")) else "toml"
    scenario = spec.loads(prov["scenario_text"], name, fmt)
    walks = [(n, w) for n, w in scenario.tasks.items() if isinstance(w, WalkSpec)]
    if not walks:
        raise SystemExit(f"{trace.path}: the run's scenario has no walk task")
    walk_name, walk = walks[0]
    t = trace.time
    zmp = np.stack([trace.array("zmp/x"), trace.array("zmp/y")], axis=1)
    on = np.flatnonzero(trace.array(f"task/{walk_name}/weight") > 0)
    k0 = int(on[0]) if on.size else 0
    feet = {"left": walk.feet.left, "right": walk.feet.right}
    # a foot without a frame walks on its robot profile's sole frame
    frames = {
        f: fs.frame or profile_foot_frame(scenario.robot.builtin, f) for f, fs in feet.items()
    }

    # the plan's ZMP reference, rebuilt from the soles at the walk's activation
    sole = {
        f: np.array([trace.array(f"frame/{frames[f]}/{a}")[k0] for a in "xyz"])
        for f, fs in feet.items()
    }
    lateral = sole["left"][:2] - sole["right"][:2]
    yaw = math.atan2(-lateral[0], lateral[1])
    plan = build_plan(
        walk,
        FootPose(sole["left"], yaw),
        FootPose(sole["right"], yaw),
        float(t[k0]),
        float(scenario.controller.dt),
        sole_centre(trace, walk, sole, yaw, k0),
    )
    ref = plan.zmp_reference(t)
    ref[: k0 + 1] = np.nan  # no plan before the walk
    return scenario, walk_name, walk, k0, zmp, ref


def zmp_error(trace: Trace) -> dict[str, float] | None:
    """RMS and largest horizontal distance (m) of DART's ZMP to the plan's ZMP
    reference, from the walk's activation on, away from contact switches
    (``SWITCH_MARGIN``); None when the trace has no walk."""
    try:
        _, _, walk, k0, zmp, ref = _walk_plan(trace)
    except SystemExit:
        return None
    t = trace.time
    keep = np.zeros(len(t), dtype=bool)
    keep[k0 + 1 :] = True
    keep[0] = False
    for foot in ("left", "right"):
        c = getattr(walk.feet, foot).contact
        active = trace.array(f"contact/{c}/active") > 0.5
        for k in np.flatnonzero(np.diff(active.astype(int))) + 1:
            keep &= np.abs(t - t[k]) > SWITCH_MARGIN
    err = np.linalg.norm(zmp[keep] - ref[keep], axis=1)
    err = err[np.isfinite(err)]
    if err.size == 0:
        return None
    return {"rms": float(np.sqrt(np.mean(err**2))), "max": float(err.max()), "rows": int(err.size)}


def draw(run_dir: Path, out: Path) -> Path:
    """Draw Fig. 8 of ``run_dir``'s trace to ``out``; returns ``out``."""
    trace = Trace.load(run_dir)
    scenario, walk_name, walk, k0, zmp, ref = _walk_plan(trace)
    t = trace.time
    com = np.stack([trace.array("com/x"), trace.array("com/y")], axis=1)
    feet = {"left": walk.feet.left, "right": walk.feet.right}

    fig = plt.figure(figsize=(12, 7.5))
    grid = fig.add_gridspec(2, 2, width_ratios=(1.25, 1.0))
    top = fig.add_subplot(grid[:, 0])
    colours = {"left": "tab:blue", "right": "tab:red"}
    for foot, fs in feet.items():
        c = fs.contact
        n = sum(
            1 for col in trace.columns if col.startswith(f"contact/{c}/p") and col.endswith("/x")
        )
        active = trace.array(f"contact/{c}/active") > 0.5
        for a, b in _runs(active):
            k = (a + b) // 2
            pts = np.array([[trace.array(f"contact/{c}/p{i}/{ax}")[k] for ax in "xy"]
                            for i in range(n)])  # fmt: skip
            hull = convex_hull(pts)
            top.add_patch(Polygon(hull, closed=True, fill=False, ec=colours[foot], lw=1.2))
    top.plot(ref[:, 0], ref[:, 1], color="0.6", lw=1.5, ls="--", label="ZMP reference (plan)")
    top.plot(zmp[1:, 0], zmp[1:, 1], color="tab:green", lw=0.6, label="ZMP (DART forces)")
    top.plot(com[:, 0], com[:, 1], color="k", lw=1.8, label="CoM")
    top.set_aspect("equal")
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m)")
    top.set_title("seen from above: footprints (left blue, right red)")
    top.legend(loc="upper left", fontsize=8)
    top.autoscale_view()

    for row, axis in enumerate("xy"):
        ax = fig.add_subplot(grid[row, 1])
        i = "xy".index(axis)
        ax.plot(t, ref[:, i], color="0.6", ls="--", lw=1.5, label="ZMP reference")
        ax.plot(t[1:], zmp[1:, i], color="tab:green", lw=0.6, label="ZMP")
        ax.plot(t, com[:, i], color="k", lw=1.5, label="CoM")
        ax.axvline(t[k0], color="0.8", lw=0.8)
        ax.set_ylabel(f"{axis} (m)")
        if row == 1:
            ax.set_xlabel("time (s)")
        else:
            ax.legend(fontsize=8, loc="upper left")
            ax.set_title("CoM and ZMP against time")
    fig.suptitle(f"{scenario.scenario.name}: ZMP preview walk (paper Fig. 8)")
    fig.tight_layout()
    save_png(fig, out, dpi=120)
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("out", type=Path)
    args = parser.parse_args(argv)
    print(draw(args.run_dir, args.out))
    err = zmp_error(Trace.load(args.run_dir))
    if err is not None:
        print(
            f"ZMP (DART) vs plan, away from contact switches (±{SWITCH_MARGIN:g} s): "
            f"RMS {err['rms'] * 1e3:.2f} mm, max {err['max'] * 1e3:.1f} mm over {err['rows']} rows"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
