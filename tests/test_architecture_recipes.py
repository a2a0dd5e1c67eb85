"""The recipes of docs/architecture.md work as written: each code block is saved as
a module of its own, imported in a fresh process (a kind added to a running language
would leak into the other tests), and used in a scenario end to end — validation,
errors, the schema, the compiled program's step commands."""

from __future__ import annotations

import re
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "architecture.md"


def _recipe(name: str) -> str:
    text = DOC.read_text(encoding="utf-8")
    m = re.search(rf"<!-- recipe: {name} -->\n```python\n(.*?)```", text, re.S)
    assert m is not None, f"docs/architecture.md has no '{name}' recipe block"
    return m.group(1)


STAND = """
[scenario]
name = "recipe"
duration = 2.0

[contacts.left_foot]
body = "l_foot"

[contacts.right_foot]
body = "r_foot"

[tasks.posture]
kind = "posture"
level = 1
weight = 0.1
"""


def _run(tmp_path: Path, module: str, name: str, script: str) -> None:
    (tmp_path / f"{name}.py").write_text(_recipe(module), encoding="utf-8")
    (tmp_path / "stand.toml").write_text(STAND, encoding="utf-8")
    prelude = textwrap.dedent(
        f"""
        import sys
        sys.path.insert(0, {str(tmp_path)!r})
        import numpy as np
        import {name}  # the recipe's one import line
        from lqpscen import api
        from lqpscen.compile.program import Program
        from lqpscen.compile.setup import load_robot
        from lqpscen.errors import SpecError
        STAND = open({str(tmp_path / "stand.toml")!r}).read()
        def program(extra):
            sc = api.validate_text(STAND + extra, "recipe.toml")
            p = Program(sc, load_robot(sc))
            p.robot.update(p.initial_state)
            return p
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", prelude + textwrap.dedent(script)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.strip().endswith("ok"), proc.stdout + proc.stderr


def test_the_task_kind_recipe_works_as_written(tmp_path: Path) -> None:
    _run(
        tmp_path,
        "task-kind",
        "frame_height",
        """
        from lqpscen.spec.kinds import task_kinds
        from lqpscen.spec.schema import build_schema
        assert "frame_height" in task_kinds()
        union = build_schema()["properties"]["tasks"]["patternProperties"]
        (tasks,) = union.values()
        assert "frame_height" in tasks["properties"]["kind"]["enum"]
        task = '''
        [tasks.pelvis]
        kind = "frame_height"
        frame = "root_link"
        height = { target = 0.5, duration = 1.0 }

        [[events]]
        at = 1.2
        set_target.pelvis.height = { target = 0.52, duration = 0.5 }
        '''
        p = program(task)
        robot = p.robot
        cmd = p.command(0.0)
        term = cmd.tasks["pelvis"].term
        assert term.J.shape == (1, robot.nv)
        # J v is the frame's vertical velocity (random v)
        v = np.random.default_rng(0).normal(size=robot.nv)
        from lqpscen.model import State
        robot.update(State(p.initial_state.q, v))
        term = p.command(0.0).tasks["pelvis"].term
        assert abs(float((term.J @ v)[0]) - robot.frame_velocity("root_link")[2]) < 1e-9
        robot.update(p.initial_state)
        assert p.command(1.0).tasks["pelvis"].term is not None
        fired = p.fire_events(1.2)
        assert [a for e in fired for a in e.actions] == ["target pelvis"]
        z = float(p.tasks["pelvis"].task.reference.sample(1.7).value[0])
        assert abs(z - 0.52) < 1e-12
        # a wrong frame and a wrong target field are located errors naming the choices
        for bad, msg in [
            (task.replace('frame = "root_link"', 'frame = "root_lnk"'), "did you mean 'root_link'"),
            (task.replace("set_target.pelvis.height", "set_target.pelvis.heigth"),
             "a frame_height task has no 'heigth' reference; valid: height"),
        ]:
            try:
                api.validate_text(STAND + bad, "bad.toml")
            except SpecError as exc:
                assert msg in str(exc) and "bad.toml:" in str(exc), str(exc)
            else:
                raise AssertionError("accepted: " + bad)
        print("ok")
        """,
    )


def test_the_behaviour_recipe_works_as_written(tmp_path: Path) -> None:
    _run(
        tmp_path,
        "behaviour",
        "weight_shift",
        """
        from lqpscen.tasks.behaviour import RELEASE_FORCE_WEIGHT
        p = program('''
        [tasks.shift]
        kind = "weight_shift"
        support = "left_foot"
        unload = "right_foot"
        duration = 1.0
        ''')
        assert "shift" in p.behaviours
        weights = [p.command(t).contacts["right_foot"].weight for t in (0.0, 0.5, 1.0, 1.5)]
        assert weights[0] == 1.0 and abs(weights[2] - RELEASE_FORCE_WEIGHT) < 1e-9
        assert weights == sorted(weights)
        cmd = p.command(0.5)
        assert cmd.contacts["right_foot"].carries_load is False
        assert cmd.contacts["left_foot"].carries_load is True
        # the CoM task (the behaviour's own slot) heads for the left sole
        end = p.tasks["shift"].task.reference.sample(1.0).value
        robot = p.robot
        c = p.contacts["left_foot"].spec
        above = robot.points_kinematics(c.frame, c.points).positions.mean(axis=0)
        assert np.allclose(end[:2], above[:2], atol=1e-12)
        assert cmd.tasks["shift"].term.J.shape[0] == 2  # x, y
        print("ok")
        """,
    )


def test_the_constraint_recipe_works_as_written(tmp_path: Path) -> None:
    _run(
        tmp_path,
        "constraint",
        "wall",
        """
        from wall import Wall
        from lqpscen.qp import Controller, ControllerSettings
        from lqpscen.tasks import Fixed, FramePositionTask
        p = program('''
        [tasks.balance]
        kind = "com"
        axes = "xy"
        ''')
        robot = p.robot
        cmd = p.command(0.0)
        hand0 = robot.point_position("l_hand", np.zeros(3))
        # the wall is in front of the hand (-x of it) and pushes along +x: the task pulls into it
        into = FramePositionTask("into", robot, Fixed(hand0 - [0.1, 0.0, 0.0]), frame="l_hand", kp=50.0)
        tasks = [pair for level in cmd.levels for pair in level] + [(into.evaluate(robot, 0.0), 1.0)]
        ctrl = Controller(robot, p.contact_specs, p.closure_specs,
                          settings=ControllerSettings(mode="weighted", dt=0.002), terms=[Wall("l_hand")])
        sol = ctrl.solve(p.initial_state, [tasks], cmd.contact_states, cmd.closures)
        f = sol.forces["wall"]
        # the wall carries part of the robot and only ever pushes (f_x >= 0)
        assert f.shape == (3,) and f[0] >= -1e-9 and np.abs(f).max() > 1.0, f
        acc = robot.point_jacobian("l_hand") @ sol.vdot + robot.point_drift("l_hand")
        assert np.abs(acc).max() < 1e-7, acc
        print("ok")
        """,
    )
