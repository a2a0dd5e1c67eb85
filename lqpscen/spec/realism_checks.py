"""Semantic checks of ``[simulation.model_error]``, ``[sensing]`` and ``[actuation]``
(:mod:`lqpscen.spec.realism`) against the robot and the scenario.

Checked: the bodies, joints and objects named exist (did-you-mean, valid choices); an
object's true mass is not given for a fixed object; base noise and bias need a floating
base; a delay is shorter than the run; gains belong to the position mode, and the
position mode has gains for every actuated joint, from the scenario or the robot
profile (``RobotProfile.position_gains``); sensing is not configured for an open-loop
position mode, which reads no measurement.
"""

from __future__ import annotations

from typing import Any, Protocol

from lqpscen.errors import unknown_listed, unknown_name
from lqpscen.spec import models as m
from lqpscen.spec.realism import SensingSpec
from lqpscen.spec.robot_names import RobotNames
from lqpscen.spec.source import Key


class _Reporter(Protocol):
    """What the checks need of :class:`lqpscen.spec.semantic._Checker`."""

    s: m.Scenario
    robot: RobotNames | None
    duration: float
    objects: dict[str, m.WorldObject]

    def err(self, key: Key, message: str, at_key: bool = False) -> None: ...


def check_realism(c: _Reporter) -> None:
    """Every finding of the three sections, reported through ``c.err``."""
    _check_model_error(c)
    _check_sensing(c)
    _check_actuation(c)


def _names(c: _Reporter, key: Key, kind: str, names: Any, valid: Any) -> None:
    for name in names:
        if name not in valid:
            c.err((*key, name), unknown_listed(kind, name, valid), at_key=True)


def _check_model_error(c: _Reporter) -> None:
    me = c.s.simulation.model_error
    key: Key = ("simulation", "model_error")
    if c.robot is not None:
        _names(c, (*key, "bodies"), "body", me.bodies, c.robot.bodies)
        _names(c, (*key, "joints"), "joint", me.joints, c.robot.joints)
    if me.ground_friction is not None and not c.s.simulation.ground.enabled:
        c.err(
            (*key, "ground_friction"),
            "the simulation has no ground (simulation.ground.enabled = false): remove it",
        )
    for name, err in me.objects.items():
        obj = c.objects.get(name)
        if obj is None:
            c.err(
                (*key, "objects", name),
                f"{unknown_name('object', name, c.objects)}; valid: "
                f"{', '.join(c.objects) or 'none (the world has no objects)'}",
                at_key=True,
            )
        elif obj.fixed and err.mass is not None:
            c.err(
                (*key, "objects", name, "mass"),
                f"object '{name}' is fixed and has no mass; remove it",
            )


def _delay(c: _Reporter, key: Key, steps: int) -> None:
    dt = c.s.controller.dt
    if steps * dt >= c.duration:
        c.err(
            key,
            f"a delay of {steps} control steps ({steps * dt:g} s at controller.dt = {dt:g} s) "
            f"is not shorter than the run ({c.duration:g} s)",
        )


def _check_sensing(c: _Reporter) -> None:
    s = c.s.sensing
    key: Key = ("sensing",)
    _delay(c, (*key, "delay"), s.delay)
    if c.robot is not None:
        _names(c, (*key, "bias", "joints"), "joint", s.bias.joints, c.robot.joints)
    if c.s.robot.base == "fixed":
        noise = s.noise
        for name in (
            "base_position",
            "base_orientation",
            "base_linear_velocity",
            "base_angular_velocity",
        ):
            if getattr(noise, name) != 0.0:
                c.err(
                    (*key, "noise", name),
                    "a fixed base is not measured: remove it (or use a floating base)",
                )
        if any(b != 0.0 for b in s.bias.base_position):
            c.err(
                (*key, "bias", "base_position"),
                "a fixed base is not measured: remove it (or use a floating base)",
            )


def _check_actuation(c: _Reporter) -> None:
    a = c.s.actuation
    key: Key = ("actuation",)
    _delay(c, (*key, "delay"), a.delay)
    # set and not the default: a scenario written back in full (dumps, sweeps) keeps them
    fields = type(a).model_fields
    given = [
        k
        for k in ("kp", "kd", "gains", "feedforward", "feedback")
        if k in a.model_fields_set
        and getattr(a, k) != fields[k].get_default(call_default_factory=True)
    ]
    if a.mode == "torque":
        for k in given:
            c.err((*key, k), "applies to mode = 'position' only; remove it", at_key=True)
        return
    if a.feedback == "open_loop" and c.s.sensing != SensingSpec():
        c.err(
            ("sensing",),
            "the controller reads no measurement with actuation.feedback = 'open_loop' (its "
            "own desired state): remove [sensing] or set actuation.feedback = 'measured'",
            at_key=True,
        )
    if (a.kp is None) != (a.kd is None):
        missing = "kd" if a.kd is None else "kp"
        c.err((*key, "kp" if a.kp is not None else "kd"), f"needs {missing} too", at_key=True)
    if c.robot is None:
        return
    _names(c, (*key, "gains"), "joint", a.gains, c.robot.joints)
    profile = getattr(c.robot.robot, "profile", None)
    profile_gains = getattr(profile, "position_gains", {}) or {}
    if a.kp is not None and a.kd is not None:
        return
    missing_joints = [j for j in c.robot.joints if j not in a.gains and j not in profile_gains]
    if missing_joints:
        source = (
            f"the built-in '{profile.name}' profile has none for them"
            if profile is not None
            else "a URDF robot has no profile gains"
        )
        shown = ", ".join(missing_joints[:8]) + (" …" if len(missing_joints) > 8 else "")
        c.err(
            (*key, "mode"),
            f"the position mode needs servo gains for every actuated joint; "
            f"{len(missing_joints)} have none ({shown}) and {source}: give actuation.kp "
            "and actuation.kd (all joints) or actuation.gains.<joint> = { kp, kd }",
        )
