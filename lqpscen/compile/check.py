"""The semantic check of a loaded scenario against its robot, before it is compiled.

:func:`lqpscen.api.check` is this function; it lives below the layers that run
scenarios (:mod:`lqpscen.control`, :mod:`lqpscen.sweep`) so that they check what they
run, and the public API re-exports it.
"""

from __future__ import annotations

from pathlib import Path

from lqpscen.errors import ModelError
from lqpscen.spec import Scenario
from lqpscen.spec.limits import Limits
from lqpscen.spec.semantic import resolve_urdf, validate_scenario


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
