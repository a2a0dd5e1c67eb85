"""Are two runs' traces the same, bit for bit? Column by column, and their events.

    uv run python tools/trace_bits.py runs/a/trace.parquet runs/b/trace.parquet [more pairs]
    uv run python tools/trace_bits.py --dirs runs/old runs/new    # every <name>/trace.parquet in both

Each column of the first trace is compared with the same column of the second as
64-bit patterns (so NaN equals NaN and −0.0 differs from 0.0), but the wall-time
columns (``TIMING_COLUMNS``: ``solver/solve_ms``, ``step_ms``), which differ between
any two runs; the columns must be the same, in the same order, and so must the events
that fired. A performance change
that must not change the numbers (docs/performance.md) is checked with it against a
trace made by the code before the change. Prints one JSON document (per pair: rows,
columns, the differing columns with their count of differing rows and largest
absolute difference) and exits 1 when any pair differs.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq

from lqpscen.trace.columns import META_EVENTS, TIMING_COLUMNS


def compare(a: Path, b: Path) -> dict[str, Any]:
    """The comparison of the traces at ``a`` and ``b`` (see the module docstring)."""
    ta, tb = pq.read_table(a), pq.read_table(b)
    out: dict[str, Any] = {"a": str(a), "b": str(b), "rows": [ta.num_rows, tb.num_rows]}
    if ta.column_names != tb.column_names:
        only_a = sorted(set(ta.column_names) - set(tb.column_names))
        only_b = sorted(set(tb.column_names) - set(ta.column_names))
        out["columns_differ"] = {"only_a": only_a, "only_b": only_b}
    events = [(t.schema.metadata or {}).get(META_EVENTS.encode()) for t in (ta, tb)]
    out["events_equal"] = events[0] == events[1]
    differing: dict[str, dict[str, float]] = {}
    common = [c for c in ta.column_names if c in set(tb.column_names) and c not in TIMING_COLUMNS]
    n = min(ta.num_rows, tb.num_rows)
    for name in common:
        x = ta.column(name).to_numpy()[:n].astype(np.float64)
        y = tb.column(name).to_numpy()[:n].astype(np.float64)
        bad = x.view(np.int64) != y.view(np.int64)
        if bad.any():
            with np.errstate(invalid="ignore"):
                diff = np.abs(x[bad] - y[bad])
            differing[name] = {
                "rows": int(bad.sum()),
                "max_abs": float(np.nanmax(diff)) if np.isfinite(diff).any() else float("nan"),
            }
    out["columns"] = len(common)
    out["differing"] = differing
    out["identical"] = (
        not differing
        and "columns_differ" not in out
        and ta.num_rows == tb.num_rows
        and out["events_equal"]
    )
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("paths", nargs="*", type=Path, help="pairs of trace files")
    parser.add_argument(
        "--dirs", nargs=2, type=Path, metavar=("OLD", "NEW"), help="two directories of runs"
    )
    args = parser.parse_args(argv)
    pairs: list[tuple[Path, Path]] = []
    if args.dirs is not None:
        old, new = args.dirs
        for trace in sorted(old.glob("*/trace.parquet")):
            pairs.append((trace, new / trace.parent.name / "trace.parquet"))
    if len(args.paths) % 2:
        parser.error("trace files come in pairs")
    pairs += list(zip(args.paths[::2], args.paths[1::2], strict=True))
    if not pairs:
        parser.error("nothing to compare")
    results = [
        compare(a, b) if b.is_file() else {"a": str(a), "b": str(b), "identical": False}
        for a, b in pairs
    ]
    print(
        json.dumps({"identical": all(r["identical"] for r in results), "pairs": results}, indent=2)
    )
    return 0 if all(r["identical"] for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
