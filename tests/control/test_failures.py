"""The run's failure checks: falls, lost contacts, and sliding contacts named."""

from __future__ import annotations

import numpy as np

from lqpscen.control.failures import SLIP_DISTANCE, SLIP_WINDOW, FailureChecks
from lqpscen.control.result import Failure, RunOptions
from lqpscen.model import State
from lqpscen.tasks import ContactCommand

HELD = ContactCommand(True, 1.0, True)
SHEDDING = ContactCommand(True, 50.0, False)


def _checks() -> FailureChecks:
    return FailureChecks(
        RunOptions(),
        floating_base=True,
        ground_height=0.0,
        bodies={"left": "l_foot", "right": "r_foot"},
        frictions={"left": 0.8, "right": 0.8},
        ground_friction=0.05,
    )


def _state(z: float) -> State:
    q = np.zeros(39)
    q[2], q[6] = z, 1.0
    return State(q, np.zeros(38))


def test_a_fall_and_a_lost_contact_are_reported() -> None:
    checks = _checks()
    cmds = {"left": HELD, "right": SHEDDING}
    fz = {"left": 100.0, "right": 0.0}  # the shedding foot may carry nothing
    assert checks.check(0.0, _state(0.6), cmds, fz) is None
    fell = checks.check(0.1, _state(0.2), cmds, fz)
    assert fell is not None and fell.kind == "fall" and "base height 0.200 m" in fell.message
    lost = RunOptions().contact_lost_time
    no_load = {"left": 0.0, "right": 0.0}
    assert checks.check(0.2, _state(0.6), cmds, no_load) is None
    f = checks.check(0.2 + lost + 1e-9, _state(0.6), cmds, no_load)
    assert (
        f is not None and f.kind == "contact_lost" and "contact 'left' (body l_foot)" in f.message
    )


def test_a_contact_that_slides_while_loaded_is_named_with_the_frictions() -> None:
    checks = _checks()
    dt = 0.002
    n = int(SLIP_WINDOW / dt) + 50
    for k in range(n):
        t = k * dt
        x = 4 * SLIP_DISTANCE * t / SLIP_WINDOW
        points = {
            "left": np.array([[0.0, 0.1, 0.0]]),  # still
            "right": np.array([[x - 0.01, -0.11, 0.0], [x + 0.01, -0.09, 0.0]]),  # sliding
        }
        checks.watch(t, {"left": HELD, "right": HELD}, points)
    (slip,) = checks.slipping()
    assert slip.startswith("contact 'right' slid 20.0 mm in the 0.50 s before while carrying load")
    assert "the controller assumes μ = 0.8, the ground's is 0.05" in slip
    failure = checks.explain(Failure("solver", 1.0, "the QP was not solved"))
    assert failure.message == f"the QP was not solved; {slip}"
    # a contact that is released may move: it is not followed
    checks.watch(n * dt, {"left": HELD, "right": SHEDDING}, points)
    assert checks.slipping() == []
