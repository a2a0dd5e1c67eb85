"""The trace's series as rerun scalars (``plots/...``) and its events as a text log."""

from __future__ import annotations

import json

import rerun as rr

from lqpscen.trace.columns import names_with
from lqpscen.trace.reader import Trace
from lqpscen.viz.recording._rerun import TIMELINE, time_index


def log_series(rec: rr.RecordingStream, trace: Trace, prefix: str) -> None:
    """Scalars under ``<prefix>plots/...``."""
    series: dict[str, str] = {}
    for j in trace.group("tau"):
        series[f"plots/tau/{j}"] = f"tau/{j}"
    for t in names_with(trace.columns, "task", "error"):
        for k in ("error", "weight", "level"):
            if f"task/{t}/{k}" in trace:
                series[f"plots/task/{t}/{k}"] = f"task/{t}/{k}"
    for c in ("com/x", "com/y", "com/z", "zmp/x", "zmp/y"):
        if c in trace:
            series[f"plots/{c}"] = c
    for name in names_with(trace.columns, "contact", "fz"):
        series[f"plots/contact/{name}/fz"] = f"contact/{name}/fz"
    for name in names_with(trace.columns, "push", "force_x"):
        for a in "xyz":
            series[f"plots/push/{name}/force_{a}"] = f"push/{name}/force_{a}"
    for c in trace.columns:
        if c.startswith(("solver/", "closure/")) or c == "step_ms":
            series[f"plots/{c if '/' in c else 'solver/' + c}"] = c
    for entity, column in series.items():
        rec.send_columns(
            prefix + entity,
            indexes=time_index(trace),
            columns=rr.Scalars.columns(scalars=trace.array(column)),
        )


def log_events(rec: rr.RecordingStream, trace: Trace, prefix: str) -> None:
    for e in trace.events:
        rec.set_time(TIMELINE, duration=float(e["time"]))
        text = f"{e.get('event', '')}: {json.dumps(e.get('actions', []))}"
        rec.log(f"{prefix}events", rr.TextLog(text, level="INFO"))
    rec.reset_time()
