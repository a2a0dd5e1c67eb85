"""The controller's defaults are the language's: a scenario without a
``[controller]`` table and a controller built with no settings are the same
controller."""

from __future__ import annotations

import numpy as np
import pytest

from lqpscen import api
from lqpscen.compile.program import Program
from lqpscen.compile.setup import load_robot
from lqpscen.errors import CompileError
from lqpscen.qp import ControllerSettings
from lqpscen.qp.controller import Controller
from lqpscen.solve import SolverSettings
from lqpscen.spec.models import ControllerSpec
from lqpscen.tasks import Observation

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
    assert ours.acceleration_regularisation == language.regularisation.acceleration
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


def test_the_acceleration_regularisation_reaches_every_level() -> None:
    """``controller.regularisation.acceleration`` is α_v of the controller's settings, and
    every level's Hessian then has no eigenvalue below 2 α_v: the bound on how far a
    level's solution moves per unit change of its data (qp/settings.py)."""
    text = (
        SCENARIO
        + """
[controller.regularisation]
acceleration = 1e-3
"""
    )
    scenario = api.validate_text(text, "regularised.toml")
    program = Program(scenario, load_robot(scenario))
    assert program.settings.acceleration_regularisation == 1e-3
    default = Program(api.validate_text(SCENARIO, "defaults.toml"), load_robot(scenario))
    for prog, alpha in ((program, 1e-3), (default, 1e-6)):
        controller = Controller(
            prog.robot, prog.contact_specs, prog.closure_specs, settings=prog.settings
        )
        state = prog.initial_state
        prog.robot.update(state)
        command = prog.step(0.0, state, Observation())
        solution = controller.solve(state, command.levels, command.contact_states)
        for qp in solution.qps:
            nv = prog.robot.nv
            least = np.linalg.eigvalsh(qp.P[:nv, :nv])[0]
            assert 2 * alpha * (1 - 1e-6) <= least
        assert least < 2 * alpha * 10  # the level without a posture: α_v is what is left


def test_the_acceleration_error_filter_reaches_the_joint_limits() -> None:
    """``controller.joint_limits.acceleration_error_filter`` gives the controller an
    :class:`AccelerationError` that each solve hands its planned joint accelerations:
    solved twice at the same state, ê is minus the first plan (the joints' rates did
    not change); without the key there is none."""
    text = (
        SCENARIO
        + """
[controller.joint_limits]
acceleration_error_filter = 0.02
"""
    )
    scenario = api.validate_text(text, "observed.toml")
    prog = Program(scenario, load_robot(scenario))
    assert prog.settings.acceleration_error_filter == 0.02
    controller = Controller(
        prog.robot, prog.contact_specs, prog.closure_specs, settings=prog.settings
    )
    assert controller.acceleration_error is not None
    state = prog.initial_state
    prog.robot.update(state)
    command = prog.step(0.0, state, Observation())
    first = controller.solve(state, command.levels, command.contact_states)
    controller.solve(state, command.levels, command.contact_states)
    np.testing.assert_allclose(
        controller.acceleration_error.value, -first.vdot[6:], rtol=1e-12, atol=1e-12
    )
    assert Controller(prog.robot, settings=ControllerSettings()).acceleration_error is None


def test_bad_settings_are_compile_errors() -> None:
    with pytest.raises(CompileError, match="valid modes: weighted, hierarchical"):
        ControllerSettings(mode="strict")  # type: ignore[arg-type]
    with pytest.raises(CompileError, match="dt must be positive"):
        ControllerSettings(dt=0.0)
    with pytest.raises(CompileError, match="force_regularisation must be a finite number ≥ 0"):
        ControllerSettings(force_regularisation=-1.0)
