"""The trace row's contact, ZMP, frame and task columns (lqpscen.control.row) against
the per-sample, per-frame formulas they replace, bit for bit, on real closed-loop steps;
the free objects' forces from the environment against the per-sample sum on a contact
set with every kind of pair.

Two short runs: the walk's start (seated: two one-point seat contacts off the ground
and both soles on it) and a walk from standing whose first step lifts a foot early
(a contact without samples, then inactive). At every step the loop's row is compared
with the values computed from the step's contact samples one by one and from each
frame's pose, as the loop computed them before (``_reference``)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from lqpscen import spec
from lqpscen.control.loop import ControlLoop
from lqpscen.control.result import RunOptions
from lqpscen.control.row import RowSources
from lqpscen.control.run import run_scenario
from lqpscen.model import Robot
from lqpscen.sim.world import GROUND_NAME, ContactSample, ContactSet
from lqpscen.walk.support import zmp_from_point_forces

ROOT = Path(__file__).resolve().parents[2]


def _reference(
    loop: ControlLoop, samples: list[ContactSample], command: Any, solution: Any
) -> dict[str, float]:
    """The columns as the loop computed them from one sample and one frame at a time."""
    robot, program = loop.robot, loop.program
    out: dict[str, float] = {}
    ground = [c for c in samples if c.other == GROUND_NAME]
    zmp = (
        zmp_from_point_forces([c.point for c in ground], [c.force for c in ground], loop._ground)
        if ground
        else None
    )
    out["zmp/x"], out["zmp/y"] = (math.nan, math.nan) if zmp is None else zmp
    fz = {}
    for name, c in program.contacts.items():
        total = 0.0
        for s in samples:
            if s.body == c.body:
                total += float(s.force[2])
        fz[name] = total
    sim_force = {c.body: np.zeros(3) for c in program.contacts.values()}
    for s in samples:
        f = sim_force.get(s.body)
        if f is not None:
            f += s.force
    forces = solution.contact_forces if solution is not None else {}
    for name, c in program.contacts.items():
        pose = robot.frame_pose(c.spec.frame)
        offsets = c.spec.points
        if len(offsets) == 1 and not offsets.any():
            points = pose.translation.reshape(1, 3)
        else:
            points = pose.translation + offsets @ pose.rotation.T
        for i, p in enumerate(points):
            for a, v in zip("xyz", p, strict=True):
                out[f"contact/{name}/p{i}/{a}"] = v
        qp = forces[name].sum(axis=0) if name in forces else np.full(3, np.nan)
        for a, v, w in zip("xyz", qp, sim_force[c.body], strict=True):
            out[f"qp_force/{name}/{a}"] = v
            out[f"sim_force/{name}/{a}"] = w
        out[f"contact/{name}/fz"] = fz[name]
        out[f"contact/{name}/active"] = 1.0 if command.contacts[name].active else 0.0
    for f in loop.recorder.schema.frames:
        for a, v in zip("xyz", robot.frame_pose(f).translation, strict=True):
            out[f"frame/{f}/{a}"] = v
    for name, task in command.tasks.items():
        e = math.nan if task.term is None else float(np.linalg.norm(task.term.error))
        out[f"task/{name}/error"] = e
        out[f"task/{name}/weight"] = task.weight
        out[f"task/{name}/level"] = task.level
    return out


def _run(
    text: str, duration: float, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> tuple[set[str], int, dict[str, int]]:
    """Run a scenario for ``duration`` s comparing every row with :func:`_reference`:
    (the columns that differed at some step, the steps, what the samples covered)."""
    differing: set[str] = set()
    seen = {"ground": 0, "other": 0, "a_contact_without_samples": 0, "inactive": 0, "rows": 0}
    last: dict[str, ContactSet] = {}
    observe, record = ControlLoop._observe, ControlLoop._record

    def observing(loop: ControlLoop, contacts: ContactSet) -> Any:
        last["contacts"] = contacts
        return observe(loop, contacts)

    def recording(
        loop: ControlLoop,
        t: float,
        state: Any,
        tau: Any,
        solution: Any,
        command: Any,
        contacts: ContactSet,
        status: int,
    ) -> None:
        record(loop, t, state, tau, solution, command, contacts, status)
        assert contacts is last["contacts"]  # the one the step observed
        samples = list(contacts)
        seen["ground"] += sum(c.other == GROUND_NAME for c in samples)
        seen["other"] += sum(c.other != GROUND_NAME for c in samples)
        bodies = {c.body for c in samples}
        seen["a_contact_without_samples"] += any(
            c.body not in bodies for c in loop.program.contacts.values()
        )
        seen["inactive"] += any(not c.active for c in command.contacts.values())
        index = {c: i for i, c in enumerate(loop.recorder.schema.columns)}
        row = loop.recorder.row
        for column, value in _reference(loop, samples, command, solution).items():
            if np.float64(row[index[column]]).view(np.int64) != np.float64(value).view(np.int64):
                differing.add(column)
        seen["rows"] += 1

    monkeypatch.setattr(ControlLoop, "_observe", observing)
    monkeypatch.setattr(ControlLoop, "_record", recording)
    out = run_scenario(
        spec.loads(text),
        tmp_path / "run",
        options=RunOptions(duration=duration),
        recording=False,
        plots=False,
    )
    assert out.result.status == "ok", out.result.failure
    return differing, out.result.steps, seen


def test_the_walks_seated_start_records_the_per_sample_values(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Seated: the seat's one-point contacts (off the ground: not in the ZMP) and the
    soles' four points each on the ground."""
    text = (ROOT / "scenarios" / "walk.toml").read_text()
    differing, steps, seen = _run(text, 0.1, tmp_path, monkeypatch)
    assert seen["rows"] == steps == 50
    assert seen["ground"] and seen["other"]  # both kinds of samples were there
    assert not differing


def test_a_step_records_the_per_sample_values(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A walk from standing whose first step starts at once: double support, lift-off
    (a contact without samples, then inactive) and single support."""
    text = (ROOT / "scenarios" / "walk_flat.toml").read_text()
    for old, new in (
        ("start = 0.8", "start = 0.0"),
        ("double_support = 0.2", "double_support = 0.06"),
    ):
        assert old in text
        text = text.replace(old, new)
    differing, steps, seen = _run(text, 0.2, tmp_path, monkeypatch)
    assert seen["rows"] == steps == 100
    assert seen["a_contact_without_samples"] and seen["inactive"]
    assert not differing


def test_the_objects_forces_from_the_environment_are_the_per_sample_sums(
    icub_fixed: Robot,
) -> None:
    """Per free object, Σ of its points' forces with the ground, fixed objects and other
    free objects (minus when it is the ``other`` side), none of its points with the
    robot; bit for bit the loop over the samples, over two steps (names extended)."""
    objects = ("box", "ball", "idle")
    rows = RowSources(
        icub_fixed, {"left": ("l_foot", "l_sole", np.zeros((1, 3)))}, (), 0.0, 0, objects
    )
    rng = np.random.default_rng(3)
    pairs = [
        ("l_hand", "box"),  # the hand holding it: not the environment
        ("box", "table"),
        ("box", GROUND_NAME),
        ("box", "ball"),  # force on box, minus it on ball
        ("ball", "box"),
        ("ball", GROUND_NAME),
        ("l_foot", GROUND_NAME),
        ("r_hand", "ball"),
        ("table", GROUND_NAME),  # two non-robot bodies, neither a free object
    ]
    for step in range(2):
        samples = [
            ContactSample(b, o, rng.normal(size=3), rng.normal(size=3) * 10)
            for b, o in pairs[: len(pairs) - (1 - step) * 3]
        ]
        rows.read(ContactSet.from_samples(samples))
        for i, obj in enumerate(objects):
            expected = np.zeros(3)
            for s in samples:
                if s.body == obj:
                    expected += s.force
            for s in samples:
                if s.other == obj and s.body in objects:
                    expected -= s.force
            np.testing.assert_array_equal(rows.env_force[i], expected, err_msg=f"{step} {obj}")
    assert not rows.env_force[2].any()  # 'idle' touches nothing
    rows.read(ContactSet.empty())
    assert not rows.env_force.any()
