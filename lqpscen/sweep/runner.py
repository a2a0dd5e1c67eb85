"""Running a plan into a sweep directory, on a backend, with nothing lost.

The sweep directory::

    DIR/sweep.json                    the plan (its fingerprint: parameters, variants, metrics)
    DIR/variants/v000/scenario.toml   each variant, a full validated scenario
    DIR/variants/v000/run/            its run directory (lqpscen.control.run)
    DIR/variants/v000/row.json        its row, once its run is finished
    DIR/results.parquet               one row per variant (lqpscen.sweep.results)
    DIR/results.csv                   the same, with --csv

**Nothing lost.** Every file is written atomically (temporary name, fsync, rename); a
variant's ``row.json`` is written after its run directory is complete, and the table is
rewritten from the rows after each variant, so at any moment — a SIGKILL included —
every finished run is kept with its row, and the table is whole: each of its rows is a
finished variant's (with its run) or ``pending`` (a variant that finished in the instant
before the kill may still be ``pending`` there; its ``row.json`` is what counts).
``--resume`` checks that ``sweep.json`` is the same plan and runs only the variants
without a row (a half-written run directory is cleared and run again, as is a variant
whose run was interrupted); without ``--resume`` a directory that holds a sweep is
refused. Ctrl-C or SIGTERM starts no more variants; the runs in progress end —
interrupted after their step when the signal reached them too (a terminal's Ctrl-C
reaches the whole process group: their traces kept, their rows ``interrupted``), else
when they finish — and the table takes their rows in before the sweep ends (the
command line's exit 130). Workers die with the sweep's process (Linux: a SIGKILL of the
sweep leaves no run going on in the background).

**Backends.** ``local``: a pool of ``jobs`` processes (default: the cores), each with one
BLAS thread (:data:`lqpscen.sweep.worker.WORKER_ENV`), started once for the sweep (with
``jobs = 1`` the variants run one after the other in this process);
``ray``: ``ray.init(address=…)`` (a local Ray instance when no address is given), one
task per variant (1 CPU each) that ships its scenario's text and brings back its row
and run directory's files, written here by the driver. Both run the same code in a
fresh process per worker, so their traces are bit for bit the same.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import time
from collections.abc import Callable, Generator, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lqpscen.errors import OutputError, UsageError
from lqpscen.sweep import results
from lqpscen.sweep.plan import Plan, Variant, plan_json
from lqpscen.sweep.worker import (
    ROW_FILE,
    RUN_DIR,
    SCENARIO_FILE,
    WORKER_ENV,
    failed_row,
    init_worker,
    run_shipped,
    run_variant,
    write_row,
)

PLAN_FILE = "sweep.json"
VARIANTS = "variants"
BACKENDS = ("local", "ray")


@dataclass
class Progress:
    """The sweep's state, given to the progress callback after each change: variants
    ``done`` (ok) and ``failed`` (failed or invalid; both counting those finished before a
    ``--resume``), ``running``, of ``total``."""

    total: int
    done: int = 0
    failed: int = 0
    running: int = 0
    #: variants this call has run (the pace of :meth:`time_left`)
    ran: int = 0
    started: float = field(default_factory=time.perf_counter)

    @property
    def remaining(self) -> int:
        return self.total - self.done - self.failed

    def time_left(self) -> float | None:
        """Seconds left at this call's pace (variants finished per second, all workers
        together; None before the first)."""
        if self.ran == 0:
            return None
        return (time.perf_counter() - self.started) / self.ran * self.remaining


@dataclass
class SweepResult:
    """A finished (or resumed) sweep: its directory and its rows (one per variant)."""

    directory: Path
    rows: list[dict[str, Any]]
    parameters: list[str]

    @property
    def table(self) -> Any:
        """The rows as a ``pyarrow.Table`` (``results.parquet``)."""
        return results.to_table(self.rows, self.parameters)

    @property
    def failed(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if r.get("status") != "ok"]


def _prepare(plan: Plan, out: Path, resume: bool) -> None:
    text = plan_json(plan)
    existing = out / PLAN_FILE
    if existing.exists():
        if not resume:
            raise OutputError(
                f"{out} holds a sweep already: --resume to continue it, or another --out"
            )
        if existing.read_text(encoding="utf-8") != text:
            old = json.loads(existing.read_text(encoding="utf-8"))
            new = json.loads(text)
            what = [k for k in new if old.get(k) != new.get(k)]
            raise OutputError(
                f"{out}: --resume with another plan than the sweep there (differs in "
                f"{', '.join(what)}); use the same file and options, or another --out"
            )
    elif out.exists() and any(out.iterdir()):
        raise OutputError(f"{out} is not empty and holds no sweep: choose another --out")
    from lqpscen.trace.durable import write_bytes_atomically

    (out / VARIANTS).mkdir(parents=True, exist_ok=True)
    if not existing.exists():
        write_bytes_atomically(existing, text.encode("utf-8"))
    for v in plan.variants:
        vdir = out / VARIANTS / v.id
        vdir.mkdir(exist_ok=True)
        if v.text is not None:
            target = vdir / SCENARIO_FILE
            if not target.exists() or target.read_text(encoding="utf-8") != v.text:
                write_bytes_atomically(target, v.text.encode("utf-8"))
        elif not (vdir / ROW_FILE).exists():
            write_row(vdir, failed_row(v.id, v.values, "invalid", v.invalid or ""))


def read_row(vdir: Path) -> dict[str, Any] | None:
    """A variant's row, or None when it has none (not finished)."""
    try:
        row = json.loads((vdir / ROW_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return {k: (float("nan") if v is None else v) for k, v in row.items()}


def _finished(out: Path, v: Variant) -> bool:
    """Whether a variant needs no run: it has a row, and its run was not interrupted."""
    row = read_row(out / VARIANTS / v.id)
    return row is not None and row.get("status") != "interrupted"


def _rows(plan: Plan, out: Path) -> list[dict[str, Any]]:
    rows = []
    for v in plan.variants:
        row = read_row(out / VARIANTS / v.id)
        rows.append(row if row is not None else {"variant": v.id, **v.values, "status": "pending"})
    return rows


def _task(plan: Plan, out: Path, v: Variant, ship: bool) -> dict[str, Any]:
    task: dict[str, Any] = {
        "variant": v.id,
        "dir": str(out / VARIANTS / v.id),
        "values": v.values,
        "duration": plan.duration,
        "metrics": [m.model_dump(mode="json") for m in plan.metrics],
    }
    if ship:
        task["text"] = v.text
    return task


def default_jobs() -> int:
    """The cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def run_plan(
    plan: Plan,
    out: Path,
    *,
    jobs: int | None = None,
    backend: str = "local",
    address: str | None = None,
    resume: bool = False,
    csv: bool = False,
    progress: Callable[[Progress], None] | None = None,
) -> SweepResult:
    """Run ``plan`` into the sweep directory ``out`` (module docstring)."""
    if backend not in BACKENDS:
        raise UsageError(f"unknown backend '{backend}'; valid: {', '.join(BACKENDS)}")
    if jobs is not None and jobs < 1:
        raise UsageError(f"--jobs must be >= 1, got {jobs}")
    if address is not None and backend != "ray":
        raise UsageError("--address is for --backend ray")
    n_jobs = jobs or default_jobs()
    _prepare(plan, out, resume)
    names = [p.name for p in plan.parameters]
    pending = [v for v in plan.variants if v.text is not None and not _finished(out, v)]
    state = Progress(total=len(plan.variants))
    waiting = {v.id for v in pending}
    for row in _rows(plan, out):
        if row["variant"] in waiting:
            continue
        if row["status"] == "ok":
            state.done += 1
        else:
            state.failed += 1
    results.write(_rows(plan, out), names, out, csv)

    def finished(row: Mapping[str, Any]) -> None:
        if row.get("status") == "ok":
            state.done += 1
        else:
            state.failed += 1
        state.ran += 1
        state.running = max(0, state.running - 1)
        results.write(_rows(plan, out), names, out, csv)
        if progress is not None:
            progress(state)
        if row.get("status") == "interrupted":
            # Ctrl-C / SIGTERM reached the run (it ended after its step, its trace kept):
            # the sweep stops too; --resume runs this variant again
            raise KeyboardInterrupt(f"variant {row.get('variant')} interrupted")

    if progress is not None:
        progress(state)
    if pending:
        if backend == "local" and n_jobs == 1:
            runner = _serial(plan, out, pending, state, progress)
        elif backend == "local":
            runner = _local(plan, out, pending, n_jobs, state, progress)
        else:
            runner = _ray(plan, out, pending, n_jobs, address, state, progress)
        try:
            for row in runner:
                finished(row)
        finally:
            # an interrupted sweep waits for the runs in progress (their rows are written
            # by their workers): the table takes them in before the sweep ends
            runner.close()
            results.write(_rows(plan, out), names, out, csv)
    return SweepResult(out, _rows(plan, out), names)


def _serial(
    plan: Plan,
    out: Path,
    pending: list[Variant],
    state: Progress,
    progress: Callable[[Progress], None] | None,
) -> Generator[dict[str, Any], None, None]:
    """One job: the variants one after the other in this process (no worker to start)."""
    for v in pending:
        state.running = 1
        if progress is not None:
            progress(state)
        yield run_variant(_task(plan, out, v, ship=False))


def _local(
    plan: Plan,
    out: Path,
    pending: list[Variant],
    jobs: int,
    state: Progress,
    progress: Callable[[Progress], None] | None,
) -> Generator[dict[str, Any], None, None]:
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    ctx = multiprocessing.get_context("spawn")
    workers = min(jobs, len(pending))
    with (
        _environment(WORKER_ENV),  # inherited at spawn: one BLAS thread from the start
        ProcessPoolExecutor(workers, mp_context=ctx, initializer=init_worker) as pool,
    ):
        todo = list(pending)
        running: dict[Any, Variant] = {}
        # at most one queued task per worker: 'running' is what the workers hold
        while todo or running:
            while todo and len(running) < workers:
                v = todo.pop(0)
                running[pool.submit(run_variant, _task(plan, out, v, ship=False))] = v
            state.running = len(running)
            if progress is not None:
                progress(state)
            done, _ = wait(list(running), return_when=FIRST_COMPLETED)
            for fut in done:
                v = running.pop(fut)
                try:
                    row = fut.result()
                except Exception as exc:  # the worker process died (out of memory, killed)
                    row = failed_row(v.id, v.values, "internal", f"worker died: {exc!r}")
                    write_row(out / VARIANTS / v.id, row)
                yield row


@contextlib.contextmanager
def _environment(env: Mapping[str, str]) -> Iterator[None]:
    """``env`` set in this process's environment, the previous values back afterwards."""
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _ray(
    plan: Plan,
    out: Path,
    pending: list[Variant],
    jobs: int,
    address: str | None,
    state: Progress,
    progress: Callable[[Progress], None] | None,
) -> Generator[dict[str, Any], None, None]:
    try:
        import ray
    except ImportError:
        raise UsageError(
            "--backend ray needs Ray: install the extra (pip install 'lqpscen[ray]', "
            "or uv sync --extra ray)"
        ) from None
    from lqpscen.trace.durable import write_bytes_atomically

    started = not ray.is_initialized()
    if started:
        env = {"env_vars": dict(WORKER_ENV)}
        if address is None:
            ray.init(num_cpus=jobs, include_dashboard=False, log_to_driver=False, runtime_env=env)
        else:
            ray.init(address=address, log_to_driver=False, runtime_env=env)
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(run_shipped)
        refs = {remote.remote(_task(plan, out, v, ship=True)): v for v in pending}
        state.running = min(jobs, len(refs))
        if progress is not None:
            progress(state)
        while refs:
            ready, _ = ray.wait(list(refs), num_returns=1)
            v = refs.pop(ready[0])
            vdir = out / VARIANTS / v.id
            try:
                row, files = ray.get(ready[0])
            except Exception as exc:  # the task or its node failed
                row, files = failed_row(v.id, v.values, "internal", f"ray: {exc}"), {}
            run_dir = vdir / RUN_DIR
            if run_dir.exists():  # a run cut short by an earlier, killed sweep
                shutil.rmtree(run_dir)
            for rel, data in files.items():
                target = run_dir / rel
                target.parent.mkdir(parents=True, exist_ok=True)
                write_bytes_atomically(target, data)
            write_row(vdir, row)
            state.running = min(jobs, len(refs))
            yield row
    finally:
        if started:
            ray.shutdown()
