"""The language's references → task references (:mod:`lqpscen.tasks.references`).

The language's reference forms (``lqpscen.spec.models``) are data; here they
become objects that give value, velocity and acceleration at any time:

- fixed ``target``            → :class:`Fixed` / :class:`FixedRotation`;
- ``target`` + ``duration``   → a trajectory from the task's value *at
  activation* (t0) to the target (a frame or object point is read once, at t0);
  with ``start = "reference"``, an event's retarget of an active task starts it
  instead from the state of the reference it replaces (value, velocity,
  acceleration: ``previous``), so that the task error and eq. 11's desired
  acceleration do not step (paper §4.3);
- ``waypoints``               → through the value at activation, then the
  waypoints, whose times count from activation;
- ``target = "initial"``       → the task's value at activation, held (plus
  ``offset`` for positions);
- ``target = "frame"`` or ``"object.point"`` without duration → attached: the
  reference follows that point (position and velocity measured every step,
  acceleration taken as zero — the feedback terms of eq. 11 absorb it).

Orientations are roll-pitch-yaw ``[r, p, y]`` (rad), ``R = Rz(y)·Ry(p)·Rx(r)``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lqpscen.errors import CompileError, unknown_name
from lqpscen.maths.rotations import rpy_to_matrix
from lqpscen.tasks.references import (
    Attached,
    Fixed,
    FixedRotation,
    Reference,
    RefSample,
    RotationTrajectory,
    RotationWaypoints,
    StackedReference,
    Trajectory,
    Waypoints,
)

FloatArray = NDArray[np.float64]
#: The reserved target name: the value the task has when it becomes active.
INITIAL = "initial"
#: Resolves a point name ('l_hand', 'box', 'box.left_handle') to (position, velocity) now.
PointResolver = Callable[[str], tuple[FloatArray, FloatArray]]
#: Resolves a frame/object name to (rotation (3, 3), angular velocity (3,)) now.
RotationResolver = Callable[[str], tuple[FloatArray, FloatArray]]


def _kind(ref: Any) -> str:
    name = type(ref).__name__
    for prefix in ("Fixed", "Trajectory", "Waypoints", "Attached"):
        if name.startswith(prefix):
            return prefix.lower()
    raise CompileError(f"unsupported reference {name}")


def vector_reference(
    ref: Any,
    *,
    current: FloatArray,
    t0: float,
    resolve: PointResolver | None = None,
    convert: Callable[[Any], FloatArray] | None = None,
    previous: RefSample | None = None,
) -> Reference:
    """A vector reference (positions, joint angles) starting at time ``t0``.

    ``current`` is the task's value at ``t0`` (the start of trajectories and
    waypoints, and of ``target = "initial"``); ``convert`` turns a language value into
    a vector (e.g. a posture dict into joint angles); ``resolve`` gives a named point's
    position and velocity now. ``previous``, the sample at ``t0`` of the reference
    this one replaces (given by a retarget of an active task), makes a trajectory with
    ``start = "reference"`` start from it: from its value, velocity and acceleration
    (a ``min_jerk`` move, continuous to second order).
    """
    conv = convert if convert is not None else (lambda v: np.atleast_1d(np.asarray(v, dtype=float)))
    kind = _kind(ref)
    if kind == "fixed":
        return Fixed(conv(ref.target))
    if kind == "trajectory":
        target = ref.target
        if target == INITIAL:
            goal = current + np.asarray(ref.offset, dtype=float)
        elif isinstance(target, str):
            if resolve is None:
                raise CompileError(f"target '{target}' cannot be resolved here")
            goal = resolve(target)[0] + np.asarray(ref.offset, dtype=float)
        else:
            goal = conv(target)
        if previous is None or getattr(ref, "start", "measured") != "reference":
            return Trajectory(current, goal, t0, ref.duration, ref.profile)
        return Trajectory(
            previous.value,
            goal,
            t0,
            ref.duration,
            ref.profile,
            start_velocity=previous.velocity,
            start_acceleration=previous.acceleration,
        )
    if kind == "waypoints":
        times = [t0] + [t0 + w.time for w in ref.waypoints]
        values = [current] + [conv(w.value) for w in ref.waypoints]
        if ref.waypoints[0].time == 0.0:  # the first waypoint replaces the start value
            times, values = times[1:], values[1:]
        if len(times) == 1:
            return Fixed(values[0])
        return Waypoints(times, values, ref.profile)
    # attached
    if ref.target == INITIAL:
        return Fixed(current + np.asarray(ref.offset, dtype=float))
    if resolve is None:
        raise CompileError(f"target '{ref.target}' cannot be resolved here")
    name = ref.target
    offset = np.asarray(ref.offset, dtype=float)
    zero = np.zeros(3)

    def follow(t: float) -> RefSample:
        p, v = resolve(name)
        return RefSample(p + offset, v, zero)

    return Attached(follow, shape=(3,))


def rotation_reference(
    ref: Any,
    *,
    current: FloatArray,
    t0: float,
    resolve: RotationResolver | None = None,
) -> Reference:
    """An orientation reference (rotation matrices) starting at ``t0`` from ``current``."""
    kind = _kind(ref)
    if kind == "fixed":
        return FixedRotation(rpy_to_matrix(*ref.target))
    if kind == "trajectory":
        if ref.target == INITIAL:
            goal = current
        elif isinstance(ref.target, str):
            if resolve is None:
                raise CompileError(f"orientation target '{ref.target}' cannot be resolved here")
            goal = resolve(ref.target)[0]
        else:
            goal = rpy_to_matrix(*ref.target)
        return RotationTrajectory(current, goal, t0, ref.duration, ref.profile)
    if kind == "waypoints":
        times = [t0] + [t0 + w.time for w in ref.waypoints]
        rots = [current] + [rpy_to_matrix(*w.value) for w in ref.waypoints]
        if ref.waypoints[0].time == 0.0:
            times, rots = times[1:], rots[1:]
        if len(times) == 1:
            return FixedRotation(rots[0])
        profile = "min_jerk" if ref.profile == "spline" else ref.profile
        return RotationWaypoints(times, rots, profile)
    if ref.target == INITIAL:
        return FixedRotation(current)
    if resolve is None:
        raise CompileError(f"orientation target '{ref.target}' cannot be resolved here")
    name = ref.target
    zero = np.zeros(3)

    def follow(t: float) -> RefSample:
        R, w = resolve(name)
        return RefSample(R, w, zero)

    return Attached(follow, shape=(3, 3))


def joint_reference(ref: Any, joints: Sequence[str], current: FloatArray, t0: float) -> Reference:
    """A joint-space reference (rad) of the task controlling ``joints``, from ``current``
    (their angles at ``t0``). A value is a number (one joint) or a table of angles by
    joint name, unlisted joints keeping ``current``; ``None`` holds ``current``."""
    if ref is None:
        return Fixed(current)
    index = {j: i for i, j in enumerate(joints)}

    def convert(value: Any) -> FloatArray:
        if isinstance(value, Mapping):
            out = current.copy()
            for joint, angle in value.items():
                if joint not in index:
                    raise CompileError(unknown_name("joint of this task", joint, joints))
                out[index[joint]] = float(angle)
            return out
        return np.atleast_1d(np.asarray(value, dtype=float))

    return vector_reference(ref, current=current, t0=t0, convert=convert)


def stacked_reference(
    spec: Any,
    fields: tuple[str, str],
    start: FloatArray,
    t0: float,
    old: StackedReference | None = None,
) -> StackedReference:
    """A (6,) reference ``[a; b]`` from the two (3,) references ``fields`` of ``spec`` (a
    spec or an event's mapping): each given one starts from its rows of ``start`` (6,) at
    ``t0``; an omitted one keeps ``old``'s part when retargeting, else is zero."""
    parts: list[Reference] = []
    for i, field in enumerate(fields):
        ref = spec.get(field) if isinstance(spec, Mapping) else getattr(spec, field)
        if ref is not None:
            now = np.array(start[3 * i : 3 * i + 3], dtype=float)
            parts.append(vector_reference(ref, current=now, t0=t0))
        elif old is not None:
            parts.append(old.a if i == 0 else old.b)
        else:
            parts.append(Fixed(np.zeros(3)))
    return StackedReference(parts[0], parts[1])
