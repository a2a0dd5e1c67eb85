"""Figures of a run directory's trace for the model-error, sensing and actuation scenarios.

    uv run python tools/measure_realism.py RUN_DIR [RUN_DIR ...]

Prints, per run: the free objects' final positions (m); each foot contact's largest
horizontal displacement of its mean point from t = 0 while active (mm, slip); the
base's distance travelled along x (m); the CoM's largest horizontal distance from its
initial position (mm, drift) and its final one; with sensing, the RMS of the sensed
minus true joint positions (rad); with non-ideal actuation, the RMS of the applied
minus the QP's torques (N·m); the real-time factor (from summary.json).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq


def measure(run: Path) -> None:
    table = pq.read_table(run / "trace.parquet")
    cols = table.column_names
    col = {c: table[c].to_numpy() for c in cols}
    t = col["time"]
    print(f"{run}: {len(t)} steps, t_end = {t[-1] + (t[1] - t[0]):.3f} s")
    for name in sorted({c.split("/")[1] for c in cols if c.startswith("object/")}):
        p = [col[f"object/{name}/{a}"][-1] for a in "xyz"]
        print(f"  object {name} final position: [{p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f}] m")
    for name in sorted({c.split("/")[1] for c in cols if c.startswith("contact/")}):
        xs = [c for c in cols if c.startswith(f"contact/{name}/p") and c.endswith("/x")]
        if not xs:
            continue
        px = np.mean([col[c] for c in xs], axis=0)
        py = np.mean([col[c[:-1] + "y"] for c in xs], axis=0)
        active = col[f"contact/{name}/active"] > 0.5
        # slip: displacement while continuously active from the start
        run_len = int(np.argmin(active)) if not active.all() else len(active)
        if run_len:
            d = np.hypot(px[:run_len] - px[0], py[:run_len] - py[0])
            print(f"  contact {name}: largest slip while held from t=0: {1e3 * d.max():.2f} mm")
    bx = col["base/x"]
    print(f"  base x travelled: {bx[-1] - bx[0]:.4f} m")
    cx, cy = col["com/x"], col["com/y"]
    drift = np.hypot(cx - cx[0], cy - cy[0])
    print(
        f"  CoM horizontal drift from t=0: max {1e3 * drift.max():.2f} mm, "
        f"final {1e3 * drift[-1]:.2f} mm"
    )
    sensed = [c for c in cols if c.startswith("sensed/q/")]
    if sensed:
        err = np.array([col[c] - col["q/" + c[len("sensed/q/") :]] for c in sensed])
        print(f"  sensed − true q: RMS {np.sqrt(np.mean(err**2)):.5f} rad")
    applied = [c for c in cols if c.startswith("applied_tau/")]
    if applied:
        diff = np.array([col[c] - col["tau/" + c[len("applied_tau/") :]] for c in applied])
        print(f"  applied − QP torque: RMS {np.sqrt(np.mean(diff**2)):.3f} N·m")
    summary = run / "summary.json"
    if summary.is_file():
        s = json.loads(summary.read_text())
        keys = ("status", "real_time_factor", "wall_time", "sim_time")
        print("  summary:", {k: s[k] for k in keys if k in s})


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, metavar="RUN_DIR", help="run directories")
    args = parser.parse_args(argv)
    missing = [run for run in args.runs if not (run / "trace.parquet").is_file()]
    if missing:
        parser.error("no trace.parquet in " + ", ".join(str(run) for run in missing))
    for run in args.runs:
        measure(run)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
