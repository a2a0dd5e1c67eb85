"""The sweep's table: ``results.parquet`` (and ``results.csv``), and its report.

One row per variant, in the plan's order; the columns: ``variant``, the parameters (by
name), ``status``, ``failure_kind``, ``failure_time``, ``failure_message``,
``wall_time``, ``variant_time``, ``run_time``, ``cpu_time``, ``worker_rss_mib``, ``real_time_factor``, ``sim_time``, then the metrics
(:mod:`lqpscen.sweep.metrics`) in name order. A variant not yet run is ``pending`` with
null figures. The files are written atomically after each variant.

``lqpscen sweep report DIR`` prints the table and writes ``DIR/plots/<metric>.png``:
each metric against each numeric parameter (one panel per parameter; failed variants
drawn as crosses at their value, when they have one).
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from lqpscen.errors import TraceError

FIXED = (
    "variant",
    "status",
    "failure_kind",
    "failure_time",
    "failure_message",
    "wall_time",
    "variant_time",
    "run_time",
    "cpu_time",
    "worker_rss_mib",
    "real_time_factor",
    "sim_time",
)
TEXT = ("variant", "status", "failure_kind", "failure_message")
RESULTS = "results.parquet"
CSV = "results.csv"
PLOTS = "plots"


def columns(rows: Sequence[Mapping[str, Any]], parameters: Sequence[str]) -> list[str]:
    metrics = sorted({k for r in rows for k in r} - set(FIXED) - set(parameters))
    return ["variant", *parameters, *FIXED[1:], *metrics]


def to_table(rows: Sequence[Mapping[str, Any]], parameters: Sequence[str]) -> Any:
    """The rows as a ``pyarrow.Table`` (columns in the module docstring's order)."""
    import pyarrow as pa

    cols = columns(rows, parameters)
    data: dict[str, Any] = {}
    for c in cols:
        values = [r.get(c) for r in rows]
        numeric = all(
            v is None or isinstance(v, int | float) and not isinstance(v, bool) for v in values
        )
        if c in TEXT or c in parameters and not numeric:
            data[c] = pa.array(
                [None if v is None or v != v else str(v) for v in values], pa.string()
            )
            continue
        if numeric:
            data[c] = pa.array([math.nan if v is None else float(v) for v in values], pa.float64())
        else:
            data[c] = pa.array([None if v is None else str(v) for v in values], pa.string())
    return pa.table(data)


def write(
    rows: Sequence[Mapping[str, Any]], parameters: Sequence[str], out: Path, csv: bool
) -> None:
    """``out/results.parquet`` (and ``results.csv``), each atomically."""
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq

    from lqpscen.trace.durable import write_bytes_atomically

    table = to_table(rows, parameters)
    buf = io.BytesIO()
    pq.write_table(table, buf)
    write_bytes_atomically(out / RESULTS, buf.getvalue())
    if csv:
        cbuf = io.BytesIO()
        pcsv.write_csv(table, cbuf)
        write_bytes_atomically(out / CSV, cbuf.getvalue())


def read(directory: str | Path) -> Any:
    """A sweep directory's table (TraceError when it has none)."""
    import pyarrow.parquet as pq

    path = Path(directory) / RESULTS
    try:
        return pq.read_table(path)
    except (OSError, ValueError) as exc:
        raise TraceError(f"{directory}: no sweep results ({path}: {exc})") from None


def parameters_of(directory: str | Path) -> list[str]:
    import json

    plan = json.loads((Path(directory) / "sweep.json").read_text(encoding="utf-8"))
    return [p["name"] for p in plan["parameters"]]


def metric_columns(table: Any, parameters: Sequence[str]) -> list[str]:
    skip = set(FIXED) | set(parameters)
    return [
        c
        for c in table.column_names
        if c not in skip and str(table.schema.field(c).type) == "double"
    ]


def _log_spaced(directory: Path) -> dict[str, bool]:
    import json

    plan = json.loads((directory / "sweep.json").read_text(encoding="utf-8"))
    return {p["name"]: p.get("spacing") == "log" for p in plan["parameters"]}


def write_plots(directory: str | Path) -> list[Path]:
    """``DIR/plots/<metric>.png``: each metric against each numeric parameter (a log axis
    for a ``logspace`` parameter)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lqpscen.trace.durable import write_bytes_atomically

    d = Path(directory)
    table = read(d)
    log_x = _log_spaced(d)
    params = [p for p in parameters_of(d) if str(table.schema.field(p).type) == "double"]
    status = table.column("status").to_pylist()
    ok = np.array([s == "ok" for s in status])
    out: list[Path] = []
    if not params:
        return out
    for metric in metric_columns(table, params):
        y = np.asarray(table.column(metric).to_numpy(zero_copy_only=False), dtype=float)
        if not np.isfinite(y).any():
            continue
        fig, axes = plt.subplots(1, len(params), figsize=(4.5 * len(params), 3.4), squeeze=False)
        for ax, p in zip(axes[0], params, strict=True):
            x = np.asarray(table.column(p).to_numpy(zero_copy_only=False), dtype=float)
            order = np.argsort(x, kind="stable")
            sel = order[ok[order]]
            ax.plot(x[sel], y[sel], "o-", label="ok")
            bad = order[~ok[order]]
            if len(bad):
                ax.plot(
                    x[bad],
                    np.where(np.isfinite(y[bad]), y[bad], np.nanmin(y)),
                    "x",
                    color="tab:red",
                    label="failed",
                )
                ax.legend()
            if log_x.get(p) and np.all(x[np.isfinite(x)] > 0):
                ax.set_xscale("log")
            ax.set_xlabel(p)
            ax.set_ylabel(metric)
            ax.grid(True, alpha=0.3)
        fig.tight_layout()
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=90)
        plt.close(fig)
        safe = metric.replace("/", "__")
        path = d / PLOTS / f"{safe}.png"
        path.parent.mkdir(exist_ok=True)
        write_bytes_atomically(path, buf.getvalue())
        out.append(path)
    return out
