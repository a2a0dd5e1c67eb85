"""The paper's Fig. 7 ("Sequence of the walk") from a run's trace: the robot as a stick
figure seen from its side at chosen instants, with the ground and the world's fixed
boxes (the chair's seat), to a PNG.

    uv run python tools/fig7_walk.py RUN_DIR OUT.png [--times 0 0.6 1.2 ...]

The poses are the simulator's as the trace records them (base position and orientation,
every joint), put through the robot's Pinocchio model: a segment from each joint to its
parent joint, and to the soles, hands and head frames from their parent joints. Left limbs
blue, right red, the rest black; x along the walk, z up (m).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from lqpscen import spec  # noqa: E402
from lqpscen.compile.setup import load_robot  # noqa: E402
from lqpscen.trace.reader import Trace  # noqa: E402
from lqpscen.viz._figures import save_png  # noqa: E402

#: Frames drawn as the ends of the limbs, when the model has them.
END_FRAMES = ("l_sole", "r_sole", "l_hand", "r_hand", "head")
DEFAULT_TIMES = (0.0, 0.6, 1.0, 1.3, 1.6, 2.0, 3.0, 3.8, 4.6, 5.4, 6.2, 8.0)


def _side(name: str) -> str:
    if name.startswith(("l_", "left")):
        return "tab:blue"
    if name.startswith(("r_", "right")):
        return "tab:red"
    return "k"


def draw(run_dir: Path, out: Path, times: tuple[float, ...] = DEFAULT_TIMES) -> Path:
    """Draw the strip of ``run_dir``'s trace at ``times`` (s) to ``out``; returns ``out``."""
    trace = Trace.load(run_dir)
    prov = trace.provenance
    name = prov.get("scenario_path") or "scenario.toml"
    fmt = "yaml" if name.endswith((".yaml", ".yml")) else "toml"
    scenario = spec.loads(prov["scenario_text"], name, fmt)
    robot = load_robot(scenario, Path(name).resolve().parent)
    model = robot.model
    data = model.createData()
    t = trace.time
    step = float(t[1] - t[0]) if len(t) > 1 else 0.0
    times = tuple(x for x in times if t[0] <= x <= t[-1] + step)
    if not times:
        raise SystemExit(f"{run_dir}: no requested time within {t[0]:g}..{t[-1]:g} s")
    boxes = [
        o
        for o in scenario.world.objects
        if getattr(o, "fixed", False) and getattr(o.shape, "box", None) is not None
    ]
    ends = [(f, model.frames[model.getFrameId(f)].parentJoint) for f in END_FRAMES
            if model.existFrame(f)]  # fmt: skip
    fig, axes = plt.subplots(1, len(times), figsize=(1.35 * len(times), 3.4), sharey=True)
    axes = np.atleast_1d(axes)
    for ax, when in zip(axes, times, strict=True):
        k = int(np.argmin(np.abs(t - when)))
        q = pin.neutral(model)
        if model.joints[1].nq == 7:  # a free-flyer base
            q[:3] = [trace.array(f"base/{a}")[k] for a in "xyz"]
            q[3:7] = [trace.array(f"base/q{a}")[k] for a in "xyzw"]
        for j in range(1, model.njoints):
            col = f"q/{model.names[j]}"
            if model.joints[j].nq == 1 and col in trace.columns:
                q[model.joints[j].idx_q] = trace.array(col)[k]
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        for j in range(2, model.njoints):
            a = data.oMi[model.parents[j]].translation
            b = data.oMi[j].translation
            ax.plot([a[0], b[0]], [a[2], b[2]], color=_side(model.names[j]), lw=1.6)
        for f, parent in ends:
            a = data.oMi[parent].translation
            b = data.oMf[model.getFrameId(f)].translation
            ax.plot([a[0], b[0]], [a[2], b[2]], color=_side(f), lw=1.6)
        com = [trace.array(f"com/{a}")[k] for a in "xz"]
        ax.plot(*com, "o", color="tab:green", ms=4)
        for o in boxes:
            size = o.shape.box
            p = o.pose.position
            ax.add_patch(
                Rectangle((p[0] - size[0] / 2, p[2] - size[2] / 2), size[0], size[2],
                          color="0.8", zorder=0)
            )  # fmt: skip
        ax.axhline(0.0, color="0.4", lw=1.0)
        x0 = float(data.oMi[1].translation[0])
        ax.set_xlim(x0 - 0.3, x0 + 0.3)
        ax.set_ylim(-0.02, 0.95)
        ax.set_aspect("equal")
        ax.set_title(f"{t[k]:.1f} s", fontsize=9)
        ax.tick_params(labelsize=7)
    axes[0].set_ylabel("z (m)")
    fig.suptitle(
        f"{scenario.scenario.name}: sequence (paper Fig. 7), side view; green dot: CoM",
        fontsize=10,
    )
    fig.tight_layout()
    save_png(fig, out, dpi=120)
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--times", type=float, nargs="+", default=list(DEFAULT_TIMES))
    args = parser.parse_args(argv)
    print(draw(args.run_dir, args.out, tuple(args.times)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
