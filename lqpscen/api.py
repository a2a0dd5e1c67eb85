"""The public Python API of lqpscen: what the command line does, as functions.

    from lqpscen import api

    scenario = api.load("scenarios/reach.toml")      # structure only; raises SpecError
    scenario = api.validate("scenarios/reach.toml")  # + semantic checks against the robot

Every error is a :class:`lqpscen.errors.LqpscenError`; a scenario's are
:class:`~lqpscen.errors.SpecError` with located diagnostics (file:line:col, key).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from lqpscen.errors import ModelError
from lqpscen.spec import Scenario, dumps, load, loads, to_data
from lqpscen.spec.limits import Limits
from lqpscen.spec.semantic import resolve_urdf, validate_scenario
from lqpscen.spec.source import Format


def check(scenario: Scenario, limits: Limits | None = None) -> Scenario:
    """Check a loaded scenario against its robot (names, limits, geometry, meshes) and
    itself; raises SpecError with every diagnostic, or returns the scenario. ``limits``:
    the resource bounds (README; default: from the environment)."""
    from lqpscen.model.names import builtin_urdf, robot_names
    from lqpscen.model.packages import PackageError, Packages

    robot = scenario.robot
    base_dir = Path(scenario.source.path).parent if scenario.source is not None else None
    try:
        packages = Packages.from_spec(robot.packages, base_dir)
        urdf = resolve_urdf(scenario, builtin_urdf(robot.builtin) if robot.builtin else "")
        names = robot_names(urdf, robot.base == "floating", robot.builtin, packages)
    except PackageError as exc:
        key = ("robot", "packages", exc.package) if exc.explicit and exc.package else None
        return validate_scenario(scenario, str(exc), limits, key=key)
    except ModelError as exc:
        return validate_scenario(scenario, str(exc), limits)
    return validate_scenario(scenario, names, limits)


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
    from lqpscen.errors import TraceError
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
    fmt: Format = "yaml" if name.endswith((".yaml", ".yml")) else "toml"
    return validate_text(text, name, fmt)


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


__all__ = [
    "Limits",
    "Scenario",
    "check",
    "dumps",
    "explain",
    "replay",
    "run_scenario_of",
    "load",
    "loads",
    "to_data",
    "validate",
    "validate_text",
]
