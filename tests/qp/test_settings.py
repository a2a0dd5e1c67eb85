"""The controller's defaults are the language's: a scenario without a
``[controller]`` table and a controller built with no settings are the same
controller."""

from __future__ import annotations

import pytest

from lqpscen import api
from lqpscen.compile.program import Program
from lqpscen.compile.setup import load_robot
from lqpscen.errors import CompileError
from lqpscen.qp import ControllerSettings
from lqpscen.solve import SolverSettings
from lqpscen.spec.models import ControllerSpec

SCENARIO = """
[scenario]
name = "defaults"
duration = 1.0

[robot]
model = "icub"

[contacts.left_foot]
body = "l_foot"

[contacts.right_foot]
body = "r_foot"

[tasks.balance]
kind = "com"
"""


def test_defaults_equal_the_languages() -> None:
    language, ours = ControllerSpec(), ControllerSettings()
    assert ours.mode == language.mode == "hierarchical"
    assert ours.dt == language.dt == 0.002
    assert ours.horizon == language.joint_limits.horizon
    assert ours.joint_limits == language.joint_limits.enabled
    assert ours.velocity_limits == language.velocity_limits.enabled
    assert ours.torque_regularisation == language.regularisation.torque
    assert ours.force_regularisation == language.regularisation.force
    solver = SolverSettings()
    assert solver.backend == language.solver.backend
    assert solver.eps_abs == language.solver.eps_abs
    assert solver.eps_rel == language.solver.eps_rel
    assert solver.max_iter == language.solver.max_iter
    assert solver.screening == language.solver.warm_start


def test_a_scenario_without_a_controller_table_gets_the_default_settings() -> None:
    scenario = api.validate_text(SCENARIO, "defaults.toml")
    program = Program(scenario, load_robot(scenario))
    assert program.settings == ControllerSettings()


def test_bad_settings_are_compile_errors() -> None:
    with pytest.raises(CompileError, match="valid modes: weighted, hierarchical"):
        ControllerSettings(mode="strict")  # type: ignore[arg-type]
    with pytest.raises(CompileError, match="dt must be positive"):
        ControllerSettings(dt=0.0)
    with pytest.raises(CompileError, match="force_regularisation must be a finite number ≥ 0"):
        ControllerSettings(force_regularisation=-1.0)
