"""Stepping semantics: torques held over a control period, exact time, determinism,
reset restoring everything, and argument errors."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np
import pytest

from lqpscen.errors import SimulationError
from lqpscen.model import Robot, State
from lqpscen.sim import Box, DartSimulator, SimSettings, WorldObject

Controller = Callable[[State], np.ndarray]
SUBSTEPS = 4  # sim steps per control period


def _make(icub: Robot, detector: str = "ode") -> DartSimulator:
    # a free box next to the feet: robot–ground and object–ground contacts both present
    crate = WorldObject("crate", Box([0.2, 0.2, 0.2]), 2.0, [0.4, 0.0, 0.12])
    return DartSimulator(
        icub.urdf_path,
        floating_base=True,
        objects=[crate],
        settings=SimSettings(time_step=0.0005, collision_detector=detector),
        joint_names=icub.joint_names,
    )


@pytest.fixture(scope="module")
def sims(icub: Robot) -> Iterator[tuple[DartSimulator, DartSimulator]]:
    first, second = _make(icub), _make(icub)
    yield first, second
    first.close()
    second.close()


@pytest.fixture(scope="module")
def fcl_sims(icub: Robot) -> Iterator[tuple[DartSimulator, DartSimulator]]:
    """The same with FCL, whose detector keeps state that reset renews (ODE's needs not)."""
    first, second = _make(icub, "fcl"), _make(icub, "fcl")
    yield first, second
    first.close()
    second.close()


@pytest.fixture(scope="module")
def start(icub: Robot, standing_posture: dict[str, float]) -> State:
    return icub.standing_state(standing_posture)


def _run(sim: DartSimulator, start: State, control: Controller, periods: int) -> list[np.ndarray]:
    """Control loop: read, set torques, step a control period; returns the trajectory."""
    sim.reset(start)
    out = []
    for _ in range(periods):
        state = sim.state()
        sim.set_torques(control(state))
        sim.step(SUBSTEPS)
        out.append(np.concatenate([state.q, state.v]))
    final = sim.state()
    out.append(np.concatenate([final.q, final.v, *sim.object_pose("crate")]))
    out.append(np.concatenate([c.force for c in sim.contacts()]))
    return out


@pytest.mark.parametrize("pair", ["sims", "fcl_sims"])
def test_identical_runs_are_bit_identical_across_resets_and_instances(
    pair: str,
    request: pytest.FixtureRequest,
    start: State,
    icub: Robot,
    standing_controller: Callable[[Robot, np.ndarray], Controller],
) -> None:
    control = standing_controller(icub, start.q)
    first, second = request.getfixturevalue(pair)
    a = _run(first, start, control, 60)
    b = _run(first, start, control, 60)  # same instance, after reset
    c = _run(second, start, control, 60)  # a fresh instance
    for x, y, z in zip(a, b, c, strict=True):
        np.testing.assert_array_equal(x, y)
        np.testing.assert_array_equal(x, z)
    assert first.time == 60 * SUBSTEPS * 0.0005


def test_torques_are_held_over_the_control_period(
    sims: tuple[DartSimulator, DartSimulator], start: State, icub: Robot
) -> None:
    first, second = sims
    rng = np.random.default_rng(3)
    tau = rng.normal(scale=2.0, size=icub.na)
    first.reset(start)
    first.set_torques(tau)
    first.step(SUBSTEPS)
    # the joint forces are still the commanded torques after the period (not reset)
    np.testing.assert_array_equal(first.robot_skeleton.getForces()[6:], tau)
    second.reset(start)
    for _ in range(SUBSTEPS):
        second.set_torques(tau)  # re-commanding each step changes nothing
        second.step(1)
    np.testing.assert_array_equal(first.state().q, second.state().q)
    np.testing.assert_array_equal(first.state().v, second.state().v)
    # and they act: a run with zero torques ends elsewhere
    second.reset(start)
    second.set_torques(np.zeros(icub.na))
    second.step(SUBSTEPS)
    assert not np.array_equal(first.state().v, second.state().v)


def test_reset_restores_time_torques_objects_and_grasps(
    sims: tuple[DartSimulator, DartSimulator], start: State, icub: Robot
) -> None:
    sim = sims[0]
    sim.reset(start)
    sim.set_torques(np.ones(icub.na))
    sim.grasp("l_hand", "crate")
    sim.step(10)
    sim.reset(start)
    assert sim.time == 0.0
    assert sim.grasped() == {}
    np.testing.assert_array_equal(sim.robot_skeleton.getForces(), np.zeros(icub.nv))
    np.testing.assert_array_equal(sim.object_pose("crate")[0], [0.4, 0.0, 0.12])
    np.testing.assert_array_equal(sim.object_velocity("crate"), np.zeros(6))
    np.testing.assert_allclose(sim.state().q, start.q, atol=1e-15)


def test_time_is_steps_times_step_exactly(
    sims: tuple[DartSimulator, DartSimulator], start: State
) -> None:
    sim = sims[0]
    sim.reset(start)
    for _ in range(7):
        sim.step(3)
    sim.step(0)
    assert sim.time == 21 * 0.0005
    assert sim.time_step == 0.0005


@pytest.mark.parametrize("bad", [-1, 1.5, True, "2"])
def test_bad_step_counts_are_refused(
    sims: tuple[DartSimulator, DartSimulator], bad: object
) -> None:
    with pytest.raises(SimulationError, match="non-negative integer"):
        sims[0].step(bad)  # type: ignore[arg-type]


def test_a_closed_simulator_refuses_to_work(icub: Robot) -> None:
    sim = DartSimulator(icub.urdf_path, floating_base=True, settings=SimSettings(ground=False))
    sim.close()
    sim.close()  # idempotent
    with pytest.raises(SimulationError, match="closed"):
        sim.step(1)
    with pytest.raises(SimulationError, match="closed"):
        sim.state()


def test_protocol_is_satisfied(sims: tuple[DartSimulator, DartSimulator]) -> None:
    from lqpscen.sim import Simulator

    assert isinstance(sims[0], Simulator)


def test_a_start_inside_the_ground_is_refused(icub_fixed: Robot) -> None:
    """A fixed-base iCub at the origin has its legs 0.6 m deep in a ground at z = 0; a
    brick centred on the ground plane is half in it."""
    import dartpy as dart

    sim = DartSimulator(
        icub_fixed.urdf_path,
        floating_base=False,
        objects=[WorldObject("brick", Box([0.1, 0.1, 0.1]), 1.0, [2.0, 0.0, 0.0])],
        joint_names=icub_fixed.joint_names,
    )
    try:
        with pytest.raises(SimulationError, match=r"overlapping bodies: '\w+' in 'ground' by"):
            sim.reset(icub_fixed.neutral())
        lifted = dart.math.Isometry3()
        lifted.set_translation([0.0, 0.0, 1.5])
        sim.robot_skeleton.getRootJoint().setTransformFromParentBodyNode(lifted)
        with pytest.raises(SimulationError) as err:
            sim.reset(icub_fixed.neutral())
        assert str(err.value) == (
            "the initial state has overlapping bodies: 'brick' in 'ground' by 50.0 mm; "
            "place the robot and objects so that they at most touch"
        )
    finally:
        sim.close()
