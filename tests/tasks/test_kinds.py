"""Task kinds through the registry: every kind's language model, builder and retarget
come from one place, and a retarget starts from where the task is."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from lqpscen.errors import CompileError, LqpscenError
from lqpscen.maths.rotations import rpy_to_matrix
from lqpscen.model import Robot, State
from lqpscen.spec import models as sm
from lqpscen.spec.kinds import TaskKind, task_kind, task_kinds
from lqpscen.tasks import BuildContext, Task

RS = Callable[[Robot, int], State]


def _context(robot: Robot, state: State) -> BuildContext:
    def point(name: str) -> tuple[np.ndarray, np.ndarray]:
        return robot.frame_pose(name).translation.copy(), robot.frame_velocity(name)[:3].copy()

    def rotation(name: str) -> tuple[np.ndarray, np.ndarray]:
        return robot.frame_pose(name).rotation.copy(), robot.frame_velocity(name)[3:].copy()

    return BuildContext(robot, state, 0.002, point, rotation, {})


def test_the_builtin_kinds_are_registered_with_their_own_models() -> None:
    kinds = task_kinds()
    assert {"com", "frame", "joint", "posture", "walk"} <= set(kinds)
    for name, kind in kinds.items():
        assert kind.spec.model_fields["kind"].default == name
        assert issubclass(kind.spec, sm.TaskSpec)
        assert kind.summary  # the language docs list each kind with its first doc line
        for field in kind.targets:
            assert field in kind.spec.model_fields


def test_an_unknown_kind_lists_the_valid_ones() -> None:
    with pytest.raises(CompileError, match=r"unknown task kind 'fram' \(did you mean 'frame'"):
        task_kind("fram")


def test_a_kind_must_agree_with_its_model() -> None:
    spec = task_kind("com").spec
    with pytest.raises(LqpscenError, match="needs kind: Literal"):
        TaskKind(name="centre", spec=spec, build=lambda *a: None)
    with pytest.raises(LqpscenError, match="target 'target' is not a field"):
        TaskKind(name="com", spec=spec, build=lambda *a: None, targets={"target": "position"})
    with pytest.raises(LqpscenError, match="unknown value kind"):
        TaskKind(name="com", spec=spec, build=lambda *a: None, targets={"position": "force"})


# (kind, spec data, set_target change, the target value reached at the end)
CASES: list[tuple[str, dict, dict, Callable[[Robot], np.ndarray]]] = [
    (
        "com",
        {},
        {"position": {"target": [0.05, 0.02, 0.45], "duration": 1.0}},
        lambda r: np.array([0.05, 0.02, 0.45]),
    ),
    (
        "frame",
        {"frame": "l_hand", "position": {"target": [0.0, 0.0, 0.0]}},
        {"position": {"target": [0.3, 0.2, 0.5], "duration": 1.0}},
        lambda r: np.array([0.3, 0.2, 0.5]),
    ),
    (
        "frame",
        {"frame": "chest", "orientation": {"target": [0.0, 0.0, 0.0]}},
        {"orientation": {"target": [0.1, -0.2, 0.3], "duration": 1.0}},
        lambda r: rpy_to_matrix(*[0.1, -0.2, 0.3]),
    ),
    (
        "frame",
        {
            "frame": "r_hand",
            "position": {"target": [0, 0, 0]},
            "orientation": {"target": [0, 0, 0]},
        },
        {"position": {"target": [0.2, -0.2, 0.4], "duration": 1.0}},
        lambda r: np.array([0.2, -0.2, 0.4]),
    ),
    (
        "joint",
        {"joint": "l_elbow"},
        {"position": {"target": 0.5, "duration": 1.0}},
        lambda r: np.array([0.5]),
    ),
    (
        "posture",
        {"joints": ["l_elbow", "r_knee"]},
        {"position": {"target": {"r_knee": -0.4}, "duration": 1.0}},
        lambda r: np.array([np.nan, -0.4]),  # l_elbow keeps its angle at the retarget
    ),
]


@pytest.mark.parametrize(("kind_name", "data", "change", "goal"), CASES)
def test_retarget_starts_from_the_current_value_and_reaches_the_target(
    icub: Robot, random_state: RS, kind_name: str, data: dict, change: dict, goal: Callable
) -> None:
    from pydantic import TypeAdapter

    kind = task_kind(kind_name)
    state = random_state(icub, 8)
    icub.update(state)
    ctx = _context(icub, state)
    spec = kind.spec.model_validate({"kind": kind_name, "stiffness": 4.0, **data})
    task = kind.build("t", spec, ctx)
    assert isinstance(task, Task)
    refs = {
        f: TypeAdapter(sm.REFERENCE_UNIONS[kind.targets[f]]).validate_python(v)
        for f, v in change.items()
    }
    assert kind.retarget is not None
    before = task.current(icub).copy()
    kind.retarget(task, refs, ctx, 2.0)
    term = task.evaluate(icub, 2.0)
    end = np.asarray(task.reference.sample(3.5).value)
    want = goal(icub)
    if end.shape == (4, 4):  # a pose task: the position moves, the orientation is kept
        np.testing.assert_allclose(term.error[:3], 0.0, atol=1e-12)  # starts where it is
        np.testing.assert_allclose(end[:3, 3], want, atol=1e-12)
        np.testing.assert_allclose(end[:3, :3], np.eye(3), atol=1e-12)
        return
    np.testing.assert_allclose(term.error, 0.0, atol=1e-12)  # starts where it is
    keep = np.isnan(want)
    np.testing.assert_allclose(end[~keep], want[~keep], atol=1e-12)
    np.testing.assert_allclose(end[keep], before[keep], atol=1e-12)


@pytest.mark.parametrize("orientation", [None, {"target": [0.0, 0.0, 0.0]}])
def test_a_retarget_that_continues_the_reference_leaves_eq_11_unchanged(
    icub: Robot, random_state: RS, orientation: dict | None
) -> None:
    """An event's retarget with ``start = "reference"`` of an active task
    (``continue_reference``) mid-move: the new
    reference equals the old one at the restart, with its velocity and acceleration, so
    the error, its rate and v̇des (eq. 11) are the same before and after; the move
    then ends at rest on the new target."""
    import dataclasses

    from pydantic import TypeAdapter

    kind = task_kind("frame")
    state = random_state(icub, 3)
    icub.update(state)
    ctx = dataclasses.replace(_context(icub, state), continue_reference=True)
    data = {"frame": "l_hand", "position": {"target": [0.2, 0.1, 0.6], "duration": 1.0}}
    if orientation is not None:
        data["orientation"] = orientation
    spec = kind.spec.model_validate({"kind": "frame", "stiffness": 40.0, **data})
    task = kind.build("t", spec, ctx)
    assert isinstance(task, Task) and kind.retarget is not None
    t = 0.4  # mid-move: the old reference moves and accelerates
    before = task.evaluate(icub, t)
    old = task.reference.sample(t)
    assert np.abs(old.velocity[:3]).max() > 0.05 and np.abs(old.acceleration[:3]).max() > 0.05
    change = {"target": [0.25, -0.05, 0.7], "duration": 1.2, "start": "reference"}
    ref = TypeAdapter(sm.REFERENCE_UNIONS["position"]).validate_python(change)
    kind.retarget(task, {"position": ref}, ctx, t)
    after = task.evaluate(icub, t)
    for x, y in zip(
        (before.error, before.error_dot, before.vdot_des),
        (after.error, after.error_dot, after.vdot_des),
        strict=True,
    ):
        np.testing.assert_allclose(y, x, atol=1e-12)
    assert np.abs(before.error[:3]).max() > 1e-2  # the error kept is not a zero one
    end = task.reference.sample(t + 1.2)
    value = np.asarray(end.value)
    p_end = value[:3, 3] if value.shape == (4, 4) else value
    np.testing.assert_allclose(p_end, [0.25, -0.05, 0.7], atol=1e-12)
    np.testing.assert_allclose(end.velocity, 0.0, atol=1e-12)
