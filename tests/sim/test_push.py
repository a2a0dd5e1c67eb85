"""Pushes in DART (lqpscen/sim/push.py): in zero gravity, with no contact and no torque,
a push's impulse is the robot's change of momentum — linear ``Δp = ∫ f dt``, angular
about the CoM ``ΔL = ∫ (r − c) × f + τ dt`` — measured with Pinocchio's centroidal
momentum on the simulator's states. A push off the CoM spins the robot, and DART's
integration in its own coordinates then conserves momentum to ~1e-4 only: the exact
check pushes at the CoM."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.errors import SimulationError
from lqpscen.model import State
from lqpscen.sim.dartsim import DartSimulator
from lqpscen.sim.push import ExternalWrench, profile_scale
from lqpscen.sim.world import SimSettings

URDF = """<robot name="two">
  <link name="base"><inertial><origin xyz="0 0 0"/><mass value="2.0"/>
    <inertia ixx="0.02" iyy="0.03" izz="0.04" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="hinge" type="revolute"><parent link="base"/><child link="arm"/>
    <origin xyz="0.2 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="10"/>
  </joint>
  <joint name="weld" type="fixed"><parent link="arm"/><child link="tip"/>
    <origin xyz="0.2 0 0"/></joint>
  <link name="tip"><inertial><origin xyz="0 0 0"/><mass value="0.5"/>
    <inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="arm"><inertial><origin xyz="0.1 0 0"/><mass value="1.0"/>
    <inertia ixx="0.001" iyy="0.004" izz="0.004" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>
"""
H = 0.001  # s


@pytest.fixture()
def setup(tmp_path: Path) -> tuple[DartSimulator, pin.Model, State]:
    urdf = tmp_path / "two.urdf"
    urdf.write_text(URDF)
    settings = SimSettings(time_step=H, gravity=np.zeros(3), ground=False)
    sim = DartSimulator(urdf, floating_base=True, settings=settings, package_dirs={})
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    q0 = pin.neutral(model)
    q0[3:7] = [0.0, 0.0, math.sin(0.3), math.cos(0.3)]  # yawed by 0.6 rad
    return sim, model, State(q0, np.zeros(model.nv))


def _momentum(model: pin.Model, state: State) -> tuple[np.ndarray, np.ndarray]:
    data = model.createData()
    h = pin.computeCentroidalMomentum(model, data, state.q, state.v)
    return np.array(h.linear), np.array(h.angular)


def _push(**kw: object) -> ExternalWrench:
    args: dict[str, object] = dict(
        name="p",
        link="base",
        force=(3.0, -2.0, 1.0),
        torque=(0.0, 0.0, 0.0),
        point=(0.0, 0.0, 0.0),
        local=False,
        start=0.0,
        duration=0.05,
    )
    args.update(kw)
    return ExternalWrench(**args)  # type: ignore[arg-type]


def test_constant_push_gives_its_impulse_as_momentum(setup) -> None:  # type: ignore[no-untyped-def]
    sim, model, state0 = setup
    sim.reset(state0)
    # at the CoM, along the hinge's axis: the robot translates as one rigid body
    push = _push(force=(0.0, 0.0, 1.0), point=((1.0 * 0.3 + 0.5 * 0.4) / 3.5, 0.0, 0.0))
    sim.push(push)
    sim.step(80)  # past its end: the push must stop, momentum then stays
    p, _ = _momentum(model, sim.state())
    np.testing.assert_allclose(p, push.impulse(), atol=1e-9)
    assert push.impulse() == pytest.approx(np.array([0.0, 0.0, 1.0]) * 0.05)
    sim.step(20)
    np.testing.assert_allclose(_momentum(model, sim.state())[0], p, atol=1e-9)


def test_half_sine_body_axes_point_and_torque(setup) -> None:  # type: ignore[no-untyped-def]
    sim, model, state0 = setup
    sim.reset(state0)
    # body axes, at a point off the CoM, with a torque: short and small, so that the body
    # barely moves and ΔL = Σ (r_k − c_k) × f_k h + τ h is evaluated on the start pose
    push = _push(
        force=(0.0, 0.4, 0.0),
        torque=(0.0, 0.02, 0.01),
        point=(0.0, 0.0, 0.1),
        local=True,
        duration=0.01,
        profile="half_sine",
    )
    sim.push(push)
    sim.step(12)
    p, L = _momentum(model, sim.state())
    R = pin.Quaternion(state0.q[6], *state0.q[3:6]).toRotationMatrix()
    total = sum(push.step_scale(k * H, H) for k in range(12)) * H  # the midpoint-rule ∫ s dt
    assert total == pytest.approx(2 / math.pi * 0.01, rel=(math.pi / 10) ** 2 / 24 * 1.01)
    f_world = R @ np.array(push.force)
    np.testing.assert_allclose(p, f_world * total, rtol=1e-4, atol=1e-7)
    data = model.createData()
    com = pin.centerOfMass(model, data, state0.q)
    r = state0.q[:3] + R @ np.array(push.point)
    expected_L = (np.cross(r - com, f_world) + R @ np.array(push.torque)) * total
    np.testing.assert_allclose(L, expected_L, rtol=1e-3, atol=1e-9)


def test_reset_removes_pushes_and_bad_pushes_are_refused(setup) -> None:  # type: ignore[no-untyped-def]
    sim, model, state0 = setup
    sim.reset(state0)
    sim.push(_push(duration=1.0))
    sim.step(5)
    sim.reset(state0)
    sim.step(5)
    np.testing.assert_array_equal(_momentum(model, sim.state())[0], np.zeros(3))
    with pytest.raises(SimulationError, match="unknown robot link 'bse'"):
        sim.push(_push(link="bse"))
    with pytest.raises(SimulationError, match="duration"):
        _push(duration=0.0)
    with pytest.raises(SimulationError, match="finite"):
        _push(force=(math.nan, 0.0, 0.0))
    with pytest.raises(SimulationError, match="valid: constant, half_sine"):
        profile_scale("ramp", 0.5)
