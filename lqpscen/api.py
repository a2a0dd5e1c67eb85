"""The public Python API of lqpscen: what the command line does, as functions.

    from lqpscen import api

    scenario = api.load("scenarios/reach.toml")      # structure only; raises SpecError
    scenario = api.validate("scenarios/reach.toml")  # + semantic checks against the robot
    faster = api.override(scenario, "tasks.reach.stiffness=80")
    run = api.run(faster, "runs/reach-80", duration=1.0)
    run.status, run.summary["continuity"], run.trace.array("tau/r_elbow")
    report = api.diff(run, "runs/reach")
    table = api.sweep("scenarios/reach.toml", {"tasks.reach.stiffness": [20, 40, 80]},
                      "runs/reach-sweep").table

Every error is a :class:`lqpscen.errors.LqpscenError`; a scenario's are
:class:`~lqpscen.errors.SpecError` with located diagnostics (file:line:col, key); an
override's point at the override (``--set PATH=VALUE``, or the sweep file's line).
``docs/api.md`` is the guide; its example runs as a test.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from lqpscen.compile.check import check
from lqpscen.errors import LqpscenError, SpecError, TraceError
from lqpscen.spec import Scenario, dumps, load, loads, to_data
from lqpscen.spec.limits import Limits
from lqpscen.spec.overrides import Origin, Override, parse_assignment, parse_value
from lqpscen.spec.source import Format, detect_format

if TYPE_CHECKING:
    from lqpscen.control.result import RunResult
    from lqpscen.sweep import Parameter, SweepResult
    from lqpscen.trace.diff import DiffReport, Tolerances
    from lqpscen.trace.reader import Trace


def validate(path: str | Path, fmt: Format | None = None, limits: Limits | None = None) -> Scenario:
    """Load ``path`` and check it against its robot; raises SpecError with every diagnostic."""
    lim = limits if limits is not None else Limits.from_environment()
    return check(load(path, fmt, lim), lim)


def validate_text(
    text: str, path_name: str = "<string>", fmt: Format = "toml", limits: Limits | None = None
) -> Scenario:
    """:func:`validate` for text."""
    return check(loads(text, path_name, fmt), limits)


def run_scenario_of(run_dir: str | Path, file: str | Path | None = None) -> Scenario:
    """The scenario a run directory was made from: ``file`` if given, else the text the
    run's trace keeps in its provenance (validated again, at the path it was run from)."""
    from lqpscen.trace.reader import Trace

    if file is not None:
        return validate(file)
    path = Path(run_dir) / "trace.parquet"
    if not path.exists():
        raise TraceError(f"{run_dir}: no trace.parquet: not a run directory")
    meta = Trace.load(path).provenance
    text = meta.get("scenario_text")
    if not text:
        raise TraceError(f"{path}: the trace keeps no scenario text; give the scenario file")
    name = meta.get("scenario_path", "<run>")
    return validate_text(text, name, detect_format(name))


def replay(run_dir: str | Path, at: float, file: str | Path | None = None) -> Any:
    """Replay the step of a run at ``at`` (s): the program and the controller rebuilt as
    they were and the step re-solved (:mod:`lqpscen.control.replay`); ``file`` the
    scenario (default: the one the run kept)."""
    from lqpscen.control.replay import replay_run

    return replay_run(run_scenario_of(run_dir, file), Path(run_dir), at)


def explain(
    run_dir: str | Path, at: float | None = None, task: str | None = None
) -> dict[str, Any]:
    """Why a run's step failed, or why a task falls short (:mod:`lqpscen.control.explain`)."""
    from lqpscen.control.explain import explain_run

    return explain_run(Path(run_dir), at, task, scenario_of=lambda: run_scenario_of(run_dir))


def from_dict(data: Mapping[str, Any], path_name: str = "<dict>") -> Scenario:
    """A scenario from plain data (the document's tables as dicts); structure only, like
    :func:`load` (errors located by key; ``path_name`` names the source)."""
    import toml_rs

    try:
        text = str(toml_rs.dumps(dict(data)))
    except Exception as exc:  # toml_rs's own errors: data TOML cannot hold (None, objects)
        raise SpecError(
            [Origin(path_name).diagnostic(f"not a TOML document's data: {exc}")]
        ) from None
    return loads(text, path_name, "toml")


def override(
    scenario: Scenario,
    *changes: str | Override | Mapping[str, Any],
    checked: bool = True,
    limits: Limits | None = None,
) -> Scenario:
    """A new scenario with ``changes`` set by dotted path (:mod:`lqpscen.spec.overrides`):
    each a ``"PATH=VALUE"`` string (VALUE a TOML literal), an :class:`Override`, or a
    mapping ``{path: value}`` of plain values. Every path is checked before any value is
    set; ``checked``: also check the result against the robot (:func:`check`). Errors of
    an overridden value point at its override."""
    from lqpscen.spec import overrides as ov

    items: list[Override] = []
    for c in changes:
        if isinstance(c, str):
            items.append(parse_assignment(c))
        elif isinstance(c, Override):
            items.append(c)
        else:
            items += [Override(str(k), v, Origin(f"override {k}")) for k, v in c.items()]
    new, keyed = ov.apply(scenario, items)
    if checked:
        try:
            check(new, limits)
        except SpecError as exc:
            raise ov.relocate(exc, keyed) from None
    return new


@dataclass
class Run:
    """A run directory and what it holds: ``summary`` (``summary.json``), ``trace``
    (``trace.parquet``, loaded on first use), ``result`` (only for a run of this process)."""

    directory: Path
    summary: dict[str, Any]
    result: RunResult | None = None
    _trace: Trace | None = field(default=None, repr=False)

    @property
    def status(self) -> str:
        """``ok``, ``failed`` or ``interrupted``."""
        return str(self.summary.get("status"))

    @property
    def failure(self) -> dict[str, Any] | None:
        """``{"kind", "time", "message"}`` of a run that stopped early, else None."""
        return self.summary.get("failure")

    @property
    def failed_outputs(self) -> dict[str, str]:
        """The optional outputs (plots, recording) that could not be written, with why."""
        outputs = self.summary.get("outputs") or {}
        return {k: str(v) for k, v in outputs.items() if str(v).startswith("failed")}

    @property
    def exit_code(self) -> int:
        """The command line's exit code for this run (README): the failure's code for a
        run that stopped early, else 7 if an optional output could not be written, else 0."""
        from lqpscen.control.result import FAILURE_EXIT_CODES

        failure = self.failure
        if failure is not None:
            return FAILURE_EXIT_CODES.get(str(failure.get("kind")), 6)
        return FAILURE_EXIT_CODES["output"] if self.failed_outputs else 0

    @property
    def trace(self) -> Trace:
        """The run's trace (:class:`lqpscen.trace.reader.Trace`)."""
        if self._trace is None:
            from lqpscen.trace.reader import Trace

            self._trace = Trace.load(self.directory / "trace.parquet")
        return self._trace


def open_run(directory: str | Path) -> Run:
    """An existing run directory; a missing or unreadable ``summary.json`` is a TraceError."""
    d = Path(directory)
    try:
        summary = json.loads((d / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise TraceError(f"{d}: not a run directory (summary.json: {exc})") from None
    return Run(d, summary)


def run(
    scenario: Scenario | str | Path,
    out: str | Path | None = None,
    *,
    duration: float | None = None,
    recording: bool = False,
    plots: bool = False,
    overwrite: bool = False,
    progress: Callable[[float, float], None] | None = None,
) -> Run:
    """Compile and simulate ``scenario`` (a validated scenario, or a file to validate)
    into the run directory ``out`` (None: a fresh ``runs/<name>-<time>-<random>``);
    ``duration`` cuts it short (s). The recording and plots are off unless asked for (the
    command line turns them on). A run that fails (fall, solver) returns normally: look
    at :attr:`Run.status` and :attr:`Run.failure`."""
    from lqpscen.control.result import RunOptions
    from lqpscen.control.run import run_scenario

    sc = scenario if isinstance(scenario, Scenario) else validate(scenario)
    output = run_scenario(
        sc,
        None if out is None else Path(out),
        options=RunOptions(duration=duration),
        recording=recording,
        plots=plots,
        overwrite=overwrite,
        progress=progress,
    )
    return Run(output.directory, output.result.summary(), output.result)


def _trace_of(x: Run | Trace | str | Path) -> Trace:
    from lqpscen.trace.reader import Trace

    if isinstance(x, Run):
        return x.trace
    if isinstance(x, Trace):
        return x
    return Trace.load(x)


def diff(
    a: Run | Trace | str | Path,
    b: Run | Trace | str | Path,
    channels: str | Sequence[str] = "tau",
    *,
    tolerances: Tolerances | str | Path | None = None,
    atol: float | None = None,
    rtol: float | None = None,
    resample: bool = False,
) -> DiffReport:
    """Compare run ``a`` against the reference ``b`` channel by channel
    (:mod:`lqpscen.trace.diff`); ``report.within`` says whether every channel is within
    tolerance. Incompatible traces are an IncompatibleTracesError."""
    from lqpscen.trace.diff import DEFAULT_TOLERANCES, compare, load_tolerances

    if tolerances is None:
        tol = DEFAULT_TOLERANCES
    elif isinstance(tolerances, str | os.PathLike):
        tol = load_tolerances(tolerances)
    else:
        tol = tolerances
    tol = tol.overridden(atol=atol, rtol=rtol)
    return compare(_trace_of(a), _trace_of(b), channels, tol, resample=resample)


def sweep(
    base: Scenario | str | Path,
    parameters: Mapping[str, Sequence[Any] | str] | Iterable[Parameter] = (),
    out: str | Path = "runs/sweep",
    *,
    mode: str | None = None,
    samples: int | None = None,
    seed: int | None = None,
    metrics: Sequence[Mapping[str, Any]] = (),
    duration: float | None = None,
    jobs: int | None = None,
    backend: str = "local",
    address: str | None = None,
    resume: bool = False,
    csv: bool = False,
    progress: Callable[[Any], None] | None = None,
) -> SweepResult:
    """Run every variant of ``base`` (:mod:`lqpscen.sweep`): a scenario, or a sweep file
    (a ``[sweep]`` table: its base, parameters, mode, metrics; the arguments given here
    are added to, or replace, the file's). ``parameters`` maps a dotted path to its
    values (a list, or ``"LO:HI:N"``); ``mode`` ``"grid"`` (every combination, the
    default) or ``"random"`` (``samples`` draws with ``seed``). Each variant is written as
    a full scenario under ``out`` and run there, ``jobs`` at a time on ``backend``
    (``"local"`` or ``"ray"`` at ``address``); the table is ``out/results.parquet``.
    Paths are checked before any run; a variant whose values are invalid, or whose run
    fails, is a row with its failure. The local backend starts fresh Python processes
    (multiprocessing's spawn): in a script, call this under ``if __name__ == "__main__":``."""
    from lqpscen.sweep import Plan, is_sweep_file, load_sweep_file, parameters_from, run_plan

    params = parameters_from(parameters)
    metric_specs: list[Any] = list(metrics)
    if not isinstance(base, Scenario) and is_sweep_file(base):
        spec, file_params, base_path = load_sweep_file(base)
        given = {p.name for p in params}
        params = [p for p in file_params if p.name not in given] + params
        metric_specs = [*spec.metrics, *metric_specs]
        mode = mode or spec.mode
        samples = samples if samples is not None else spec.samples
        seed = seed if seed is not None else spec.seed
        duration = duration if duration is not None else spec.duration
        base = validate(base_path)
    plan = Plan.build(
        base,
        params,
        mode=mode or "grid",
        samples=samples,
        seed=seed or 0,
        metrics=metric_specs,
        duration=duration,
    )
    return run_plan(
        plan,
        Path(out),
        jobs=jobs,
        backend=backend,
        address=address,
        resume=resume,
        csv=csv,
        progress=progress,
    )


def sweep_results(directory: str | Path) -> Any:
    """A sweep directory's table (``results.parquet``) as a ``pyarrow.Table``."""
    from lqpscen.sweep import results

    return results.read(directory)


def sweep_plots(directory: str | Path) -> list[Path]:
    """Write ``DIR/plots/<metric>.png`` (each metric against each parameter); returns them."""
    from lqpscen.sweep import results

    return results.write_plots(directory)


__all__ = [
    "Limits",
    "LqpscenError",
    "Override",
    "Run",
    "Scenario",
    "SpecError",
    "check",
    "diff",
    "dumps",
    "explain",
    "from_dict",
    "load",
    "loads",
    "open_run",
    "override",
    "parse_value",
    "replay",
    "run",
    "run_scenario_of",
    "sweep",
    "sweep_plots",
    "sweep_results",
    "to_data",
    "validate",
    "validate_text",
]
