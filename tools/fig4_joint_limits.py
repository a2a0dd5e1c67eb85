"""Paper Fig. 4: the reach under joint limits for a short and a long anticipation horizon h.

Runs the reach scenario twice, identical but for h (eq. 3:
``q_min ≤ q + q̇ h + q̈ h²/2 ≤ q_max``), and draws the left shoulder's pitch and
roll against their limits and the shoulder torques, one column per h. A short
horizon lets the joint run at its limit and brake at the last moment — the
torque peaks are sharper; a long one slows it down early.

    uv run python tools/fig4_joint_limits.py [--scenario scenarios/reach.toml]
        [--short 0.01] [--long 0.3] [--out docs/figures/fig4_joint_limits.png]

Prints JSON: per h, the peak |τ| and the peak |Δτ| per control step of each
shoulder joint, the closest approach to each limit, and the final hand error.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")
for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from lqpscen import api  # noqa: E402
from lqpscen.control.run import run_scenario  # noqa: E402
from lqpscen.model import Robot  # noqa: E402
from lqpscen.trace.reader import Trace  # noqa: E402
from lqpscen.viz._figures import save_png  # noqa: E402

JOINTS = ("l_shoulder_pitch", "l_shoulder_roll")


def run_with_horizon(path: Path, h: float, out: Path) -> Trace:
    scenario = api.validate(path)
    scenario.controller.joint_limits.horizon = h
    run_scenario(scenario, out, recording=False, plots=False)
    return Trace.load(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenario", type=Path, default=Path("scenarios/reach.toml"))
    parser.add_argument("--short", type=float, default=0.01, help="short horizon h (s)")
    parser.add_argument("--long", type=float, default=0.3, help="long horizon h (s)")
    parser.add_argument("--out", type=Path, default=Path("docs/figures/fig4_joint_limits.png"))
    args = parser.parse_args()

    robot = Robot.icub()
    scenario = api.validate(args.scenario)
    overrides = scenario.robot.limits
    limits = {}
    for j in JOINTS:
        lim = robot.limits.of(j)
        lo, hi = lim.q_min, lim.q_max
        if j in overrides and overrides[j].position is not None:
            lo, hi = overrides[j].position  # type: ignore[misc]
        limits[j] = (lo, hi)
    target = np.array(scenario.tasks["reach"].position.target)  # type: ignore[union-attr]

    report: dict[str, dict[str, object]] = {}
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    with tempfile.TemporaryDirectory() as tmp:
        for col, h in enumerate((args.short, args.long)):
            trace = run_with_horizon(args.scenario, h, Path(tmp) / f"h{h}")
            t = trace.time
            entry: dict[str, object] = {}
            for j, colour in zip(JOINTS, ("C0", "C1"), strict=True):
                q = trace.array(f"q/{j}")
                tau = trace.array(f"tau/{j}")
                lo, hi = limits[j]
                axes[0, col].plot(t, q, colour, label=j)
                axes[0, col].axhline(lo, color=colour, ls="--", lw=0.8)
                axes[0, col].axhline(hi, color=colour, ls="--", lw=0.8)
                axes[1, col].plot(t, tau, colour, label=j)
                entry[j] = {
                    "peak_abs_tau": float(np.max(np.abs(tau))),
                    "peak_abs_dtau_per_step": float(np.max(np.abs(np.diff(tau)))),
                    "closest_to_lower_limit": float(np.min(q - lo)),
                    "closest_to_upper_limit": float(np.min(hi - q)),
                }
            hand = np.array([trace.array(f"frame/l_hand/{a}")[-1] for a in "xyz"])
            entry["final_hand_error_m"] = float(np.linalg.norm(hand - target))
            report[f"h={h:g}"] = entry
            axes[0, col].set_title(f"horizon h = {h:g} s")
            axes[0, col].set_ylabel("joint position (rad); limits dashed")
            axes[1, col].set_ylabel("torque (N·m)")
            axes[1, col].set_xlabel("time (s)")
            axes[0, col].legend(loc="best", fontsize=8)
            axes[1, col].legend(loc="best", fontsize=8)
    # one y scale per row, so the two horizons compare at a glance; the position row is
    # zoomed on the motion (a limit far from it, like the roll's upper one, is off-plot)
    for ax in axes[0]:
        ys = np.concatenate(
            [line.get_ydata() for line in ax.get_lines() if len(line.get_ydata()) > 2]
        )
        ax.set_ylim(float(ys.min()) - 0.25, float(ys.max()) + 0.25)
    for row in range(2):
        lo = min(ax.get_ylim()[0] for ax in axes[row])
        hi = max(ax.get_ylim()[1] for ax in axes[row])
        for ax in axes[row]:
            ax.set_ylim(lo, hi)
    fig.suptitle("Reach with joint-limit anticipation (paper Fig. 4)")
    fig.tight_layout()
    save_png(fig, args.out, dpi=110)
    report["figure"] = {"path": str(args.out)}
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
