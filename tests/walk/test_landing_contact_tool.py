"""``tools/landing_contact.py`` on a synthetic trace whose answers are known by
construction: a foot landing at row 10 with a known tangential/normal ratio in the QP's
and DART's forces, a sole edge dropping 20 µm in one step at row 30, a 5 µm step that is
not reported, and a slide of known length."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq


def _trace(path: Path) -> None:
    n, dt = 120, 0.002
    t = np.arange(n) * dt
    cols: dict[str, np.ndarray] = {"time": t}
    for contact, frame in (("left_foot", "l_sole"), ("right_foot", "r_sole")):
        active = np.ones(n) if contact == "left_foot" else (np.arange(n) >= 10).astype(float)
        cols[f"contact/{contact}/active"] = active
        fz = np.where(active > 0, 10.0 + np.arange(n), 0.0)
        cols[f"qp_force/{contact}/z"] = fz
        cols[f"qp_force/{contact}/x"] = 0.1 * fz
        cols[f"qp_force/{contact}/y"] = np.where(np.arange(n) == 20, -0.4, -0.2) * fz
        cols[f"sim_force/{contact}/z"] = fz
        cols[f"sim_force/{contact}/x"] = 0.0 * fz
        cols[f"sim_force/{contact}/y"] = np.where(np.arange(n) == 25, 0.7, 0.1) * fz
        x = np.zeros(n)
        if contact == "right_foot":  # 1 mm/s for rows 40..49, at rest otherwise
            x[40:] = np.minimum(np.arange(n - 40), 10) * 1e-3 * dt
        cols[f"frame/{frame}/x"] = x
        cols[f"frame/{frame}/y"] = np.zeros(n)
        for j in range(4):
            z = np.zeros(n)
            if contact == "right_foot" and j < 2:
                z[30:] -= 20e-6  # an edge drops 20 µm at row 30
            if contact == "left_foot":
                z[50:] -= 5e-6  # below the threshold
            cols[f"contact/{contact}/p{j}/z"] = z
    pq.write_table(pa.table(cols), path / "trace.parquet")


def test_landing_contact_report(tmp_path: Path, capsys, tool_script) -> None:  # type: ignore[no-untyped-def]
    _trace(tmp_path)
    tool_script("landing_contact").report(tmp_path, 8.0)
    out = capsys.readouterr().out
    landing = next(line for line in out.splitlines() if "right on" in line)
    assert "on 0.020 s" in landing
    assert "QP max|f_t|/f_z 0.40" in landing  # the row-20 peak of |f_y|/f_z
    assert "DART max|f_t|/f_z 0.70" in landing  # the row-25 peak
    # the slide: rows 41..49 at 1 mm/s by the central difference, rows 40 and 50 at
    # 0.5 mm/s (half a step's motion over two steps), all above 0.3 mm/s
    assert "slide rows  11" in landing
    assert "right: 1 rows" in out and "left: 0 rows" in out
    sink = next(line for line in out.splitlines() if line.strip().startswith("0.060 s"))
    assert "-20." in sink and "DART f_z 39 -> 40 N" in sink
