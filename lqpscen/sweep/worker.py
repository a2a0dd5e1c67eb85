"""One variant's run, in a worker process: load its scenario, run it, measure its row.

:func:`run_variant` runs where the sweep directory is (the local backend's processes):
the run directory and ``row.json`` are written in place. :func:`run_shipped` runs
anywhere (a Ray cluster's node): the scenario travels as text, the run goes to a
temporary directory, and its files travel back with the row for the driver to write.

A row is plain data: ``variant``, the parameter values, ``status`` (``ok``, ``failed``,
``interrupted``, ``invalid``), ``failure_kind``, ``failure_time`` (simulated s),
``failure_message``, ``wall_time`` (s, the control loop's), ``run_time`` (s, the whole run: compiling,
simulating, writing its directory), ``variant_time`` (s, the whole variant in its
worker: the run plus loading its scenario and measuring its row; its first variant
also imports the libraries), ``cpu_time`` (s, the CPU time of that, which a loaded
machine does not stretch as it does the wall times), ``worker_rss_mib`` (the worker's peak resident memory so
far, MiB),
``real_time_factor``, ``sim_time`` and the metrics (:mod:`lqpscen.sweep.metrics`). A
variant that fails, whatever the reason, is a row; it never stops the sweep.
"""

from __future__ import annotations

import json
import math
import os
import sys
import tempfile
import time
import traceback
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

#: The file of a finished variant's row, next to its scenario; its presence is what
#: ``--resume`` reads as "done" (written atomically, after the run directory).
ROW_FILE = "row.json"
SCENARIO_FILE = "scenario.toml"
RUN_DIR = "run"

#: Environment of every worker: one BLAS/OpenMP thread (runs bit-identical, and the
#: pool's processes do not oversubscribe the cores).
WORKER_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def init_worker() -> None:
    """A pool worker's start: one BLAS thread; on Linux, die with the sweep's process
    (a sweep killed outright leaves no variant running on in the background)."""
    os.environ.update(WORKER_ENV)
    try:
        import ctypes
        import signal

        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        pr_set_pdeathsig = 1
        libc.prctl(pr_set_pdeathsig, signal.SIGKILL)
    except (OSError, AttributeError):  # not Linux: the worker ends when the pool does
        pass


def failed_row(variant: str, values: Mapping[str, Any], kind: str, message: str) -> dict[str, Any]:
    """The row of a variant that produced no run (invalid values, an error before its loop)."""
    return {
        "variant": variant,
        **values,
        "status": "invalid" if kind == "invalid" else "failed",
        "failure_kind": kind,
        "failure_time": math.nan,
        "failure_message": message,
        "wall_time": math.nan,
        "variant_time": math.nan,
        "run_time": math.nan,
        "cpu_time": math.nan,
        "real_time_factor": math.nan,
        "sim_time": math.nan,
    }


def _run(
    scenario_path: Path,
    run_dir: Path,
    variant: str,
    values: Mapping[str, Any],
    duration: float | None,
    metrics: Sequence[Mapping[str, Any]],
) -> dict[str, Any]:
    t0 = time.perf_counter()
    c0 = time.process_time()
    from lqpscen.control.result import RunOptions
    from lqpscen.control.run import run_scenario
    from lqpscen.errors import LqpscenError
    from lqpscen.spec import load
    from lqpscen.sweep.metrics import MetricSpec, row_metrics
    from lqpscen.trace.reader import Trace

    try:
        scenario = load(scenario_path)
        t_run = time.perf_counter()
        output = run_scenario(
            scenario,
            run_dir,
            options=RunOptions(duration=duration),
            recording=False,
            plots=False,
            overwrite=True,
        )
        run_time = time.perf_counter() - t_run
    except LqpscenError as exc:
        return failed_row(variant, values, "error", str(exc))
    except Exception as exc:  # a bug must not end the sweep: the row says what happened
        msg = f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}"
        return failed_row(variant, values, "internal", msg)
    summary = output.result.summary()
    failure = summary.get("failure") or {}
    row: dict[str, Any] = {
        "variant": variant,
        **values,
        "status": summary["status"],
        "failure_kind": failure.get("kind"),
        "failure_time": failure.get("time", math.nan),
        "failure_message": failure.get("message"),
        "wall_time": summary["wall_time"],
        "variant_time": math.nan,
        "run_time": run_time,
        "real_time_factor": summary["real_time_factor"],
        "sim_time": summary["sim_time"],
    }
    try:
        trace = Trace.load(output.trace)
        row.update(row_metrics(trace, summary, [MetricSpec.model_validate(m) for m in metrics]))
    except LqpscenError as exc:  # no trace (a full disk): the row keeps the run's status
        row["failure_message"] = f"{row['failure_message'] or ''} (no metrics: {exc})".strip()
    row["variant_time"] = time.perf_counter() - t0
    row["cpu_time"] = time.process_time() - c0
    row["worker_rss_mib"] = _peak_rss_mib()
    return row


def _peak_rss_mib() -> float:
    """The peak resident memory of this process so far (MiB; NaN where unknown)."""
    try:
        import resource
    except ImportError:  # not POSIX
        return math.nan
    kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return kib / 1024 if sys.platform != "darwin" else kib / 1024 / 1024


def _jsonable(row: Mapping[str, Any]) -> dict[str, Any]:
    """NaN as null: JSON has no NaN."""
    return {
        k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()
    }


def write_row(variant_dir: Path, row: Mapping[str, Any]) -> None:
    from lqpscen.trace.durable import write_bytes_atomically

    text = json.dumps(_jsonable(row), indent=2, sort_keys=False) + "\n"
    write_bytes_atomically(variant_dir / ROW_FILE, text.encode("utf-8"))


def run_variant(task: Mapping[str, Any]) -> dict[str, Any]:
    """Run the variant ``task`` (``variant``, ``dir``, ``values``, ``duration``,
    ``metrics``) in place: ``dir/run/`` and then ``dir/row.json``; returns the row."""
    vdir = Path(task["dir"])
    row = _run(
        vdir / SCENARIO_FILE,
        vdir / RUN_DIR,
        task["variant"],
        task["values"],
        task["duration"],
        task["metrics"],
    )
    write_row(vdir, row)
    return row


def run_shipped(task: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, bytes]]:
    """Run the variant ``task`` (as :func:`run_variant`, plus ``text``, its scenario) in a
    temporary directory; returns the row and the run directory's files by relative path."""
    os.environ.update(WORKER_ENV)
    with tempfile.TemporaryDirectory(prefix="lqpscen-sweep-") as tmp:
        path = Path(tmp) / SCENARIO_FILE
        path.write_text(task["text"], encoding="utf-8")
        run_dir = Path(tmp) / RUN_DIR
        row = _run(
            path, run_dir, task["variant"], task["values"], task["duration"], task["metrics"]
        )
        files: dict[str, bytes] = {}
        if run_dir.is_dir():
            for f in sorted(run_dir.rglob("*")):
                if f.is_file() and not f.name.startswith("."):
                    files[str(f.relative_to(run_dir))] = f.read_bytes()
    return row, files
