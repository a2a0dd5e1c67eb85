"""The imperfect world of a run, built from its scenario: sensor, actuation, model error.

:func:`make_sensor` and :func:`make_actuation` build the loop's
:class:`~lqpscen.control.sensing.Sensor` (None without ``[sensing]``) and
:mod:`~lqpscen.sim.actuation` model; :func:`extra_columns` names the trace columns they
add (none for a scenario that configures neither, whose trace is then unchanged);
:func:`sim_model_error` turns ``[simulation.model_error]`` into the simulator's
:class:`~lqpscen.sim.model_error.ModelErrorSettings`. Each noise source draws from its
own stream of the scenario's ``seed`` (:mod:`lqpscen.maths.seeding`).
"""

from __future__ import annotations

import numpy as np

from lqpscen.compile.program import Program
from lqpscen.control.sensing import Sensor, sensed_columns
from lqpscen.errors import CompileError
from lqpscen.maths.seeding import stream
from lqpscen.sim.actuation import Actuation, IdealTorque
from lqpscen.sim.model_error import JointTerms, ModelErrorSettings, PayloadError
from lqpscen.sim.protocol import Simulator
from lqpscen.spec import models as sm
from lqpscen.spec.realism import SensingSpec

#: Name of the actuator noise's random stream.
ACTUATION_STREAM = "actuation"


def make_sensor(program: Program) -> Sensor | None:
    """The run's sensor, or None when ``[sensing]`` is absent (the true state is read)."""
    scenario = program.scenario
    if scenario.sensing == SensingSpec():
        return None
    robot = program.robot
    return Sensor(scenario.sensing, robot.joint_names, robot.floating_base, scenario.seed)


def applied_columns(joints: tuple[str, ...] | list[str]) -> list[str]:
    """``applied_tau/<joint>``: the torque the simulator applied, averaged over the period."""
    return [f"applied_tau/{j}" for j in joints]


def extra_columns(program: Program) -> tuple[str, ...]:
    """The trace columns of the sensed state (``sensed/…``), the applied torques
    (``applied_tau/<joint>``) and the position servos' targets (``desired/q/<joint>``),
    each only when configured."""
    robot, scenario = program.robot, program.scenario
    cols: list[str] = []
    if scenario.sensing != SensingSpec():
        cols += sensed_columns(robot.joint_names, robot.floating_base)
    if not scenario.actuation.is_ideal:
        cols += applied_columns(robot.joint_names)
    if scenario.actuation.mode == "position":
        cols += [f"desired/q/{j}" for j in robot.joint_names]
    return tuple(cols)


def servo_gains(program: Program) -> tuple[np.ndarray, np.ndarray]:
    """(kp, kd) per actuated joint: ``actuation.gains.<joint>``, else ``actuation.kp/kd``,
    else the robot profile's ``position_gains`` (validation guarantees one of them)."""
    a = program.scenario.actuation
    robot = program.robot
    profile = robot.profile.position_gains if robot.profile is not None else {}
    kp, kd = np.zeros(robot.na), np.zeros(robot.na)
    for i, j in enumerate(robot.joint_names):
        if j in a.gains:
            kp[i], kd[i] = a.gains[j].kp, a.gains[j].kd
        elif a.kp is not None and a.kd is not None:
            kp[i], kd[i] = a.kp, a.kd
        elif j in profile:
            kp[i], kd[i] = profile[j]
        else:
            raise CompileError(f"actuation: no position servo gains for joint '{j}'")
    return kp, kd


def reads_desired_state(program: Program) -> bool:
    """Whether the controller reads its own desired state, not a measurement
    (``actuation.mode = "position"`` with ``feedback = "open_loop"``)."""
    a = program.scenario.actuation
    return a.mode == "position" and a.feedback == "open_loop"


def make_actuation(program: Program, sim: Simulator) -> IdealTorque | Actuation:
    """The run's actuation: :class:`IdealTorque` by default, else :class:`Actuation`."""
    a = program.scenario.actuation
    tau_max = program.robot.limits.tau_max
    if a.is_ideal:
        return IdealTorque(sim, tau_max)
    kp, kd = servo_gains(program) if a.mode == "position" else (None, None)
    return Actuation(
        sim,
        tau_max,
        mode=a.mode,
        control_dt=program.settings.dt,
        substeps=program.substeps,
        n_base=program.robot.n_base,
        delay=a.delay,
        bandwidth=a.bandwidth,
        noise=a.noise,
        kp=kp,
        kd=kd,
        feedforward=a.feedforward,
        rng=stream(program.scenario.seed, ACTUATION_STREAM),
    )


def sim_model_error(
    scenario: sm.Scenario, joints: tuple[str, ...] | list[str]
) -> ModelErrorSettings:
    """``[simulation.model_error]`` as the simulator's plain values (objects' true masses
    and frictions are applied where the objects are made: :func:`true_object`)."""
    me = scenario.simulation.model_error
    terms: dict[str, JointTerms] = {}
    if me.joint_friction is not None:
        f = me.joint_friction
        terms = {j: JointTerms(f.viscous, f.coulomb) for j in joints}
    for j, f in me.joints.items():
        terms[j] = JointTerms(f.viscous, f.coulomb)
    return ModelErrorSettings(
        mass_scale=me.mass_scale,
        bodies={b: PayloadError(e.added_mass, tuple(e.com_offset)) for b, e in me.bodies.items()},
        joints=terms,
    )


def true_object(scenario: sm.Scenario, obj: sm.WorldObject) -> tuple[float | None, float]:
    """(mass (kg) or None when fixed, friction) of ``obj`` as simulated: its
    ``model_error.objects`` entry where given, else the scenario's (believed) values."""
    err = scenario.simulation.model_error.objects.get(obj.name)
    mass = None if obj.fixed else obj.mass
    friction = obj.friction
    if err is not None:
        mass = err.mass if err.mass is not None and not obj.fixed else mass
        friction = err.friction if err.friction is not None else friction
    return mass, friction


def true_ground_friction(scenario: sm.Scenario) -> float:
    """The simulated ground's friction coefficient."""
    me = scenario.simulation.model_error
    return (
        me.ground_friction
        if me.ground_friction is not None
        else scenario.simulation.ground.friction
    )
