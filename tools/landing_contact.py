"""What a walk's feet do in DART after they land, from a run's trace (docs/simulation.md,
"Landing in contact").

Per touch-down (a foot's contact switching on), over the next 0.15 s: the largest ratio
``max(|f_x|, |f_y|) / f_z`` of the QP's force on that foot (the pyramid of eq. 6 allows
``μ cos(π/4)`` per point, so a foot whose every point is at its pyramid's edge shows that
value) and the largest ``‖f_t‖ / f_z`` of DART's measured force, both where ``f_z`` > 2 N,
and the rows where the sole frame moves horizontally faster than 0.3 mm/s while DART
measures load on the foot (a slide).

Then every row where a sole point of a foot in contact moves down or up by more than
``--sink`` µm in one control step (a sole edge dropping into DART's ground), with DART's
normal force on that foot before and after: the walk's largest velocity reversals
(``tools/continuity.py``) fall on such rows.

    uv run python tools/landing_contact.py RUN_DIR... [--sink 8]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

FEET = (("left", "left_foot", "l_sole"), ("right", "right_foot", "r_sole"))
WINDOW = 0.15  # s after a contact switches on
LOADED = 2.0  # N: ratios only where the normal force exceeds this
SLIDE = 0.3e-3  # m/s: a loaded sole frame moving faster than this slides


def _column(d: dict[str, list[float]], key: str) -> np.ndarray:
    return np.asarray(d[key], dtype=float)


def report(run: Path, sink_um: float) -> None:
    d = pq.read_table(run / "trace.parquet").to_pydict()
    t = _column(d, "time")
    dt = float(np.median(np.diff(t)))
    n_window = int(round(WINDOW / dt))
    print(run)
    slides = 0
    for foot, contact, frame in FEET:
        if f"contact/{contact}/active" not in d:
            continue
        active = _column(d, f"contact/{contact}/active") > 0.5
        qx, qy, qz = (_column(d, f"qp_force/{contact}/{a}") for a in "xyz")
        sx, sy, sz = (_column(d, f"sim_force/{contact}/{a}") for a in "xyz")
        vx = np.gradient(_column(d, f"frame/{frame}/x"), t)
        vy = np.gradient(_column(d, f"frame/{frame}/y"), t)
        speed = np.hypot(vx, vy)
        for i in np.flatnonzero(active[1:] & ~active[:-1]) + 1:
            w = slice(i, i + n_window)
            q_ok, s_ok = qz[w] > LOADED, sz[w] > LOADED
            rq = np.maximum(abs(qx[w]), abs(qy[w]))[q_ok] / qz[w][q_ok]
            rs = np.hypot(sx[w], sy[w])[s_ok] / sz[w][s_ok]
            slide = int(np.sum((speed[w] > SLIDE) & (sz[w] > 0.5)))
            slides += slide
            print(
                f"  {foot:5s} on {t[i]:.3f} s  QP max|f_t|/f_z {rq.max(initial=0):.2f}"
                f"  DART max|f_t|/f_z {rs.max(initial=0):.2f}  slide rows {slide:3d}"
                f"  max speed {speed[w].max() * 1e3:.2f} mm/s"
            )
    print(f"  slide rows in all: {slides}")
    for foot, contact, _ in FEET:
        if f"contact/{contact}/p0/z" not in d:
            continue
        active = _column(d, f"contact/{contact}/active") > 0.5
        k = 0
        while f"contact/{contact}/p{k}/z" in d:
            k += 1
        z = np.stack([_column(d, f"contact/{contact}/p{j}/z") for j in range(k)], axis=1)
        dz = np.diff(z, axis=0) * 1e6
        sz = _column(d, f"sim_force/{contact}/z")
        rows = np.flatnonzero((np.abs(dz).max(axis=1) > sink_um) & active[1:] & active[:-1]) + 1
        print(f"  {foot}: {len(rows)} rows with a sole point moving > {sink_um:g} µm in one step")
        for i in rows:
            print(
                f"    {t[i]:.3f} s  dz (µm) {np.array2string(dz[i - 1], precision=1)}"
                f"  DART f_z {sz[i - 1]:.0f} -> {sz[i]:.0f} N"
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--sink", type=float, default=8.0, help="µm per control step")
    args = parser.parse_args()
    for run in args.runs:
        report(run, args.sink)


if __name__ == "__main__":
    main()
