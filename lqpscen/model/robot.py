"""The controller's robot model: one URDF loaded into Pinocchio.

Conventions used everywhere in lqpscen:
- ``q`` (nq,) and ``v`` (nv,) follow Pinocchio (see :class:`State`); with a
  free-flyer base, ``v[:6]`` is the base twist in the base frame and
  ``v[6:]`` the joint rates in ``joint_names`` order.
- Frame quantities (velocities, Jacobians, drifts) are LOCAL_WORLD_ALIGNED:
  taken at the frame's origin, expressed in world axes, rows ``[linear; angular]``.
- Equation of motion: ``M v̇ + h = Sᵀ τ + Σ Jᵀ f`` with ``h = C(q, v) v + g``.

``update(state)`` computes, once per control step, everything the accessors
return; the accessors then only read or combine cached Pinocchio data.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from lqpscen.errors import GeometryError, ModelError, unknown_listed, unknown_name
from lqpscen.maths.rotations import matrix_to_quat, normalize_quat, rotvec_to_quat
from lqpscen.model.geometry import (
    CollisionShape,
    ContactPointSet,
    Sole,
    lowest_points,
    read_collision_shapes,
)
from lqpscen.model.limits import JointLimits, LimitOverride, apply_overrides, limits_from_arrays
from lqpscen.model.objects import ObjectBody, ObjectJoint, append_object
from lqpscen.model.packages import Packages
from lqpscen.model.state import State

if TYPE_CHECKING:
    from lqpscen.model.profiles.base import RobotProfile
    from lqpscen.model.srdf import Srdf

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_NO_OVERRIDES: Mapping[str, LimitOverride] = {}


class FrameKinematics(NamedTuple):
    """A frame at the last update: world pose, ``[ṗ; ω]`` (6,), J (6, nv) and J̇v (6,),
    LOCAL_WORLD_ALIGNED."""

    pose: pin.SE3
    velocity: NDArray[np.float64]
    jacobian: NDArray[np.float64]
    drift: NDArray[np.float64]


class PointsKinematics(NamedTuple):
    """k points fixed on a frame: positions (k, 3) m, velocities (k, 3) m/s,
    stacked Jacobian (3k, nv) and drift (3k,) m/s² (classical acceleration at v̇ = 0)."""

    positions: NDArray[np.float64]
    velocities: NDArray[np.float64]
    jacobian: NDArray[np.float64]
    drift: NDArray[np.float64]


# (3, 9): r @ _SKEW_BASIS is the row-major flattening of [r]×.
_SKEW_BASIS = np.stack([pin.skew(e).reshape(9) for e in np.eye(3)])


def _skew(r: NDArray[np.float64]) -> NDArray[np.float64]:
    return pin.skew(r)


def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    # np.cross costs ~40 µs per call on 3-vectors here (numpy 2); [a]× b costs ~2 µs.
    return pin.skew(a) @ b


class Robot:
    """A URDF robot in Pinocchio, with named joints, frames, limits and contact geometry.

    Attributes: ``urdf_path``, ``model`` / ``data`` (Pinocchio), ``nq``, ``nv``,
    ``na`` (actuated joints), ``n_base`` (6 with a free-flyer, 0 fixed),
    ``joint_names`` (actuated, velocity order), ``frame_names``, ``body_names``,
    ``bodies_with_collision``, ``limits`` (:class:`JointLimits`), ``S`` (na, nv)
    the actuation selection (``v_joints = S v``); after :meth:`update`: ``q`` / ``v``
    (the state it was given), ``M`` (nv, nv) and ``h`` (nv,) — all overwritten in
    place by every update: copy them to keep them.

    Free world objects (``objects``, :mod:`lqpscen.model.objects`) extend the model:
    each adds a free-flyer after the robot's joints, so ``nq``/``nv`` count them while
    ``nq_robot``/``nv_robot`` are the robot's own; ``joint_names``, ``na``, ``S`` and
    the joint accessors stay the robot's actuated joints. ``actuated`` is the slice of
    v (and of M's rows) driven by τ, ``unactuated`` the indices of the other rows (the
    robot's base and every object). States may be robot-only (what the simulator
    gives): :meth:`update` completes them with the objects' last state
    (:meth:`set_object_state`). ``com()`` and its derivatives are the robot's own
    centre of mass: an object on a table is not part of what the feet balance, and a
    held one acts on the robot through the closure forces of eq. 1.
    """

    _ZERO_OFFSET: ClassVar[NDArray[np.float64]] = np.zeros(3)

    def __init__(
        self,
        urdf_path: Path,
        model: pin.Model,
        *,
        floating_base: bool,
        limits_profile: Mapping[str, LimitOverride] = _NO_OVERRIDES,
        limit_overrides: Mapping[str, LimitOverride] = _NO_OVERRIDES,
        profile_name: str = "robot profile",
        objects: Sequence[ObjectBody] = (),
        profile: RobotProfile | None = None,
        packages: Packages | None = None,
    ) -> None:
        self.urdf_path = Path(urdf_path)
        #: the built-in profile the robot comes from (None for a plain URDF)
        self.profile: RobotProfile | None = profile
        #: where its package:// meshes are found (:mod:`lqpscen.model.packages`)
        self.packages: Packages = packages if packages is not None else Packages()
        #: package name → directory, for every package the URDF's meshes use; a mesh
        #: that cannot be found fails here (PackageError), when the scenario is validated
        self.package_dirs: dict[str, Path] = self.packages.check_urdf(self.urdf_path)
        #: the profile's SRDF (named states, disabled self-collision pairs), or None
        self.srdf: Srdf | None = profile.read_srdf() if profile is not None else None
        self.model = model
        self.floating_base = floating_base
        self.nq_robot: int = model.nq
        self.nv_robot: int = model.nv
        n_joints_robot = model.njoints
        self._n_joints_robot = n_joints_robot
        #: a fixed base's pose in the world (:meth:`place_fixed_base`; None: the origin)
        self.fixed_base_placement: pin.SE3 | None = None
        #: the free objects appended to the model, by name (their joints come last)
        self.objects: dict[str, ObjectJoint] = {}
        for body in objects:
            if body.name in self.objects:
                raise ModelError(f"object '{body.name}' is added to the model twice")
            self.objects[body.name] = append_object(model, body)
        self.data = model.createData()
        self.nq: int = model.nq
        self.nv: int = model.nv
        self.n_base: int = 6 if floating_base else 0
        self._nq_base = 7 if floating_base else 0
        self.nq_base: int = self._nq_base

        first = 2 if floating_base else 1  # joint 0 is "universe", joint 1 the free-flyer
        names: list[str] = []
        for j in range(first, n_joints_robot):
            jm = model.joints[j]
            if jm.nq != 1 or jm.nv != 1:
                raise ModelError(
                    f"joint '{model.names[j]}' has {jm.nq} position and {jm.nv} velocity "
                    "coordinates; only 1-DoF (revolute, prismatic) actuated joints are supported"
                )
            names.append(model.names[j])
        self.joint_names: tuple[str, ...] = tuple(names)
        self.na: int = len(names)
        if self.nv_robot != self.n_base + self.na:
            raise ModelError(
                f"unexpected model layout: nv {self.nv_robot} != {self.n_base} + {self.na}"
            )
        self.actuated = slice(self.n_base, self.n_base + self.na)
        self.unactuated: NDArray[np.intp] = np.r_[0 : self.n_base, self.nv_robot : self.nv].astype(
            np.intp
        )
        self._object_q = np.concatenate(
            [o.body.configuration() for o in self.objects.values()] or [np.zeros(0)]
        )
        self._object_v = np.zeros(self.nv - self.nv_robot)
        self._joint_index = {n: i for i, n in enumerate(self.joint_names)}

        self._frame_ids: dict[str, int] = {}
        for i, f in enumerate(model.frames):
            self._frame_ids.setdefault(f.name, i)
        self.frame_names: tuple[str, ...] = tuple(self._frame_ids)
        self.body_names: tuple[str, ...] = tuple(
            f.name for f in model.frames if f.type == pin.FrameType.BODY
        )
        self._shapes: dict[str, list[CollisionShape]] = {
            k: v for k, v in read_collision_shapes(self.urdf_path).items() if k in self.body_names
        }
        self.bodies_with_collision: tuple[str, ...] = tuple(
            b for b in self.body_names if b in self._shapes
        )
        self._contact_sets: dict[str, ContactPointSet] = {}

        sq, sv = self._nq_base, self.n_base
        urdf_limits = limits_from_arrays(
            self.joint_names,
            model.lowerPositionLimit[sq : sq + self.na],
            model.upperPositionLimit[sq : sq + self.na],
            model.velocityLimit[sv : sv + self.na],
            model.effortLimit[sv : sv + self.na],
        )
        merged = apply_overrides(urdf_limits, limits_profile, source=profile_name)
        self.limits: JointLimits = apply_overrides(
            merged, limit_overrides, source="limit overrides"
        )

        self.S: NDArray[np.float64] = np.zeros((self.na, self.nv))
        self.S[:, self.actuated] = np.eye(self.na)

        self.M: NDArray[np.float64] = np.zeros((self.nv, self.nv))
        self.h: NDArray[np.float64] = np.zeros(self.nv)
        # The state of the last update (copied, so later edits of the caller's
        # arrays cannot desynchronise it from the cached kinematics).
        self.q: NDArray[np.float64] = pin.neutral(model)
        self.v: NDArray[np.float64] = np.zeros(self.nv)
        self._strict_lower = np.tril(np.ones((self.nv, self.nv), dtype=bool), -1)
        self._acceleration = pin.KinematicLevel.ACCELERATION
        self._mass: float | None = None
        self._updated = False

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_urdf(
        cls,
        urdf: Path | str,
        *,
        floating_base: bool = True,
        limit_overrides: Mapping[str, LimitOverride] = _NO_OVERRIDES,
        objects: Sequence[ObjectBody] = (),
        packages: Packages | None = None,
    ) -> Robot:
        """Load ``urdf`` with a free-flyer (or fixed) base; limits from the URDF + overrides;
        ``objects`` appended as free bodies (:mod:`lqpscen.model.objects`); ``packages``
        where its ``package://`` meshes are (default: the environment's and the installed
        robot descriptions)."""
        return cls._load(
            Path(urdf),
            floating_base,
            _NO_OVERRIDES,
            limit_overrides,
            "URDF",
            objects,
            packages=packages,
        )

    @classmethod
    def builtin(
        cls,
        name: str,
        *,
        floating_base: bool = True,
        limit_overrides: Mapping[str, LimitOverride] = _NO_OVERRIDES,
        objects: Sequence[ObjectBody] = (),
        packages: Packages | None = None,
    ) -> Robot:
        """A built-in robot (:mod:`lqpscen.model.profiles`: ``icub``, ``talos``, ``g1``):
        its URDF with the profile's limits, then ``limit_overrides``; ``objects`` appended
        as free bodies (:mod:`lqpscen.model.objects`)."""
        from lqpscen.model.profiles import robot_profile

        profile = robot_profile(name)
        return cls._load(
            profile.urdf(),
            floating_base,
            profile.limits,
            limit_overrides,
            profile.label,
            objects,
            profile=profile,
            packages=packages,
        )

    @classmethod
    def icub(
        cls,
        *,
        floating_base: bool = True,
        limit_overrides: Mapping[str, LimitOverride] = _NO_OVERRIDES,
        objects: Sequence[ObjectBody] = (),
    ) -> Robot:
        """iCubGazeboV2_5 from icub-models with the built-in limits of
        ``lqpscen.model.profiles.icub`` (``Robot.builtin("icub")``)."""
        return cls.builtin(
            "icub", floating_base=floating_base, limit_overrides=limit_overrides, objects=objects
        )

    @classmethod
    def _load(
        cls,
        urdf: Path,
        floating_base: bool,
        profile_limits: Mapping[str, LimitOverride],
        overrides: Mapping[str, LimitOverride],
        profile_name: str,
        objects: Sequence[ObjectBody] = (),
        *,
        profile: RobotProfile | None = None,
        packages: Packages | None = None,
    ) -> Robot:
        if not urdf.is_file():
            raise ModelError(f"URDF file not found: '{urdf}'")
        try:
            if floating_base:
                model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
            else:
                model = pin.buildModelFromUrdf(str(urdf))
        except (RuntimeError, ValueError) as e:
            raise ModelError(f"cannot load URDF '{urdf}': {e}") from e
        return cls(
            urdf,
            model,
            floating_base=floating_base,
            limits_profile=profile_limits,
            limit_overrides=overrides,
            profile_name=profile_name,
            objects=objects,
            profile=profile,
            packages=packages,
        )

    def place_fixed_base(self, position: Sequence[float], rotation: NDArray[np.float64]) -> None:
        """Weld a fixed base's root link at ``position`` (m) and ``rotation`` (3, 3) in the
        world instead of the origin: the robot's joints and frames attached to the world
        move with it (objects do not). Once; raises ModelError for a floating base."""
        if self.floating_base:
            raise ModelError(
                "only a fixed base is placed; a floating base starts where its state says"
            )
        if self.fixed_base_placement is not None:
            raise ModelError("the fixed base is already placed")
        M = pin.SE3(np.asarray(rotation, dtype=float), np.asarray(position, dtype=float))
        model = self.model
        for j in range(1, self._n_joints_robot):
            if model.parents[j] == 0:
                model.jointPlacements[j] = M * model.jointPlacements[j]
        for i in range(1, len(model.frames)):  # frame 0 is the world itself
            frame = model.frames[i]
            if frame.parentJoint == 0:
                frame.placement = M * frame.placement
                model.frames[i] = frame
        self.fixed_base_placement = M
        self._contact_sets.clear()
        self._updated = False

    # ------------------------------------------------------------------ names
    def joint_index(self, name: str) -> int:
        """Index of actuated joint ``name`` in ``joint_names`` (and in τ, S's rows)."""
        try:
            return self._joint_index[name]
        except KeyError:
            raise ModelError(unknown_listed("joint", name, self.joint_names)) from None

    def joint_indices(self, names: Sequence[str]) -> NDArray[np.intp]:
        """Indices of several joints in ``joint_names``."""
        return np.array([self.joint_index(n) for n in names], dtype=np.intp)

    def frame_id(self, name: str) -> int:
        """Pinocchio frame id of ``name`` (a link, joint or sensor frame of the URDF)."""
        try:
            return self._frame_ids[name]
        except KeyError:
            raise ModelError(unknown_listed("frame", name, self.frame_names)) from None

    # ------------------------------------------------------------------ states
    def neutral(self) -> State:
        """Base at the world origin, upright; every joint at 0 (clipped into its limits)."""
        q = pin.neutral(self.model)[: self.nq_robot]
        sq = self._nq_base
        q[sq:] = np.clip(q[sq:], self.limits.q_min, self.limits.q_max)
        return State(q, np.zeros(self.nv_robot))

    def joint_positions(self, state: State) -> NDArray[np.float64]:
        """The actuated joints' positions (na,) in ``joint_names`` order (a view)."""
        return state.q[self._nq_base : self._nq_base + self.na]

    def joint_velocities(self, state: State) -> NDArray[np.float64]:
        """The actuated joints' rates (na,) in ``joint_names`` order (a view)."""
        return state.v[self.n_base : self.n_base + self.na]

    def state_from_posture(
        self,
        joints: Mapping[str, float],
        base_position: Sequence[float] | NDArray[np.float64] = (0.0, 0.0, 0.0),
        base_quat: Sequence[float] | NDArray[np.float64] = (0.0, 0.0, 0.0, 1.0),
    ) -> State:
        """A state at rest: named joints at the given angles (rad), others at 0.

        ``base_quat`` is (x, y, z, w), normalised here; both base arguments are
        ignored with a fixed base. Raises ModelError for an unknown joint or an
        angle outside the joint's position limits (a start outside the limits
        makes the limit constraints infeasible from the first step).
        """
        state = self.neutral()
        qj = state.q[self._nq_base :]
        for name, value in joints.items():
            i = self.joint_index(name)
            lo, hi = self.limits.q_min[i], self.limits.q_max[i]
            if not lo <= value <= hi:
                raise ModelError(
                    f"initial position {value:.6g} rad of joint '{name}' is outside its limits "
                    f"[{lo:.6g}, {hi:.6g}] rad"
                )
            qj[i] = value
        if self.floating_base:
            p = np.asarray(base_position, dtype=float)
            quat = np.asarray(base_quat, dtype=float)
            if p.shape != (3,) or quat.shape != (4,):
                raise ModelError(
                    f"base position must have 3 and quaternion 4 components, got {p.shape}, {quat.shape}"
                )
            try:
                state.q[3:7] = normalize_quat(quat)
            except GeometryError as exc:
                raise ModelError(f"base {exc}") from exc
            state.q[:3] = p
        return state

    def posture(self, posture: Mapping[str, float] | str) -> dict[str, float]:
        """Joint positions (rad) by joint: ``posture`` itself, or the named state of the
        profile's SRDF (its 1-DoF joints); raises ModelError for an unknown state or a
        robot without an SRDF."""
        if not isinstance(posture, str):
            return dict(posture)
        if self.srdf is None:
            raise ModelError(f"posture '{posture}' names an SRDF state, but the robot has no SRDF")
        return self.srdf.posture(posture, self.joint_names)

    def standing_state(
        self,
        joints: Mapping[str, float],
        feet: Sequence[str | ContactPointSet] = ("l_foot", "r_foot"),
        ground_height: float = 0.0,
    ) -> State:
        """A state at rest with the feet's lowest contact points on the ground.

        ``feet``: bodies (their :meth:`contact_points`) or contact point sets. The
        base orientation is the smallest rotation that makes the average
        sole normal vertical (so the soles are flat when the posture keeps them
        parallel); the base is then raised so the lowest contact point of
        ``feet`` is at ``ground_height`` (m). The base stays at x = y = 0.
        """
        if not self.floating_base:
            raise ModelError("standing_state needs a floating base (the robot was loaded fixed)")
        if not feet:
            raise ModelError("standing_state needs at least one foot body")
        state = self.state_from_posture(joints)
        sets = [self.contact_points(f) if isinstance(f, str) else f for f in feet]

        normals = []
        for cps, world in zip(sets, self._world_points(state, sets), strict=True):
            if len(cps.points) < 3:
                continue
            centred = world - world.mean(axis=0)
            n = np.linalg.svd(centred)[2][-1]
            normals.append(n if n[2] < 0 else -n)  # outward normal of a sole points down
        if normals:
            n_mean = np.mean(normals, axis=0)
            n_mean /= np.linalg.norm(n_mean)
            target = np.array([0.0, 0.0, -1.0])
            axis = _cross(n_mean, target)
            s, c = np.linalg.norm(axis), float(n_mean @ target)
            if s > 1e-12:
                state.q[3:7] = rotvec_to_quat(axis / s * np.arctan2(s, c))
        lowest = min(float(w[:, 2].min()) for w in self._world_points(state, sets))
        state.q[2] += ground_height - lowest
        return state

    def _world_points(
        self, state: State, sets: Sequence[ContactPointSet]
    ) -> list[NDArray[np.float64]]:
        pin.framesForwardKinematics(self.model, self.data, self.full_state(state).q)
        out = []
        for cps in sets:
            M = self.data.oMf[self.frame_id(cps.frame)]
            out.append(cps.points @ M.rotation.T + M.translation)
        self._updated = False  # data now holds kinematics only, not a full update
        return out

    # ------------------------------------------------------------------ objects
    def full_state(self, state: State) -> State:
        """``state`` over the whole model: a robot-only state (``nq_robot``, ``nv_robot``)
        is completed with the objects' last state (:meth:`set_object_state`); a full one
        is returned as it is. Raises ModelError for any other size."""
        q, v = state.q, state.v
        if q.shape == (self.nq,) and v.shape == (self.nv,):
            return state
        if self.objects and q.shape == (self.nq_robot,) and v.shape == (self.nv_robot,):
            return State(np.concatenate((q, self._object_q)), np.concatenate((v, self._object_v)))
        expected = f"({self.nq},), ({self.nv},)"
        if self.objects:
            expected += f" or, robot only, ({self.nq_robot},), ({self.nv_robot},)"
        raise ModelError(f"state has shapes q {q.shape}, v {v.shape}; expected {expected}")

    def robot_state(self, state: State) -> State:
        """The robot's part of a full state (what the simulator's robot takes)."""
        return State(state.q[: self.nq_robot].copy(), state.v[: self.nv_robot].copy())

    def set_object_state(
        self,
        name: str,
        position: NDArray[np.float64],
        rotation: NDArray[np.float64],
        linear_velocity: NDArray[np.float64],
        angular_velocity: NDArray[np.float64],
    ) -> None:
        """The measured state of object ``name`` for the next :meth:`update` of a
        robot-only state: centre position (m) and rotation (3, 3) in the world, velocity
        of the centre (m/s) and angular velocity (rad/s) in world axes. Stored in
        Pinocchio's free-flyer coordinates: ``q = (p, quat)``, ``v = (Rᵀ ṗ, Rᵀ ω)``."""
        obj = self.objects.get(name)
        if obj is None:
            raise ModelError(unknown_name("object of the model", name, self.objects))
        R = np.asarray(rotation, dtype=float)
        oq = obj.q.start - self.nq_robot
        ov = obj.v.start - self.nv_robot
        self._object_q[oq : oq + 3] = position
        self._object_q[oq + 3 : oq + 7] = matrix_to_quat(R)
        self._object_v[ov : ov + 3] = R.T @ np.asarray(linear_velocity, dtype=float)
        self._object_v[ov + 3 : ov + 6] = R.T @ np.asarray(angular_velocity, dtype=float)

    def integrate(self, state: State, vdot: NDArray[np.float64], dt: float) -> State:
        """Semi-implicit Euler on the configuration manifold.

        ``v⁺ = v + v̇ dt`` then ``q⁺ = q ⊕ v⁺ dt`` (``pin.integrate``).
        """
        v = state.v + np.asarray(vdot) * dt
        return State(pin.integrate(self.model, state.q, v * dt), v)

    # ------------------------------------------------------------------ per-step update
    def update(self, state: State) -> None:
        """Compute M, h, joint Jacobians, frame kinematics and CoM terms at ``state``.

        ``computeAllTerms`` gives M (upper triangle), h, the joint Jacobians,
        the CoM and its Jacobian; its RNEA pass (h = RNEA(q, v, 0)) also leaves
        in ``data.a`` the body accelerations at v̇ = 0 — exactly what a
        second-order forward kinematics pass with v̇ = 0 would write (checked
        bit for bit) — from which every ``*_drift`` is read, and the CoM's drift
        follows from it.
        """
        full = self.full_state(state)
        q, v = full.q, full.v
        model, data = self.model, self.data
        pin.computeAllTerms(model, data, q, v)
        pin.centerOfMass(model, data, self._acceleration, False)
        # Pinocchio fills only M's upper triangle (the lower one holds stale values):
        # copy it, then mirror the strict upper triangle into the lower one (two
        # preallocated copies; np.triu allocates and is 4x slower).
        A = data.M
        np.copyto(self.M, A)
        np.copyto(self.M, A.T, where=self._strict_lower)
        np.copyto(self.h, data.nle)
        np.copyto(self.q, q)
        np.copyto(self.v, v)
        self._updated = True

    def _check_updated(self) -> None:
        if not self._updated:
            raise ModelError("Robot.update(state) must be called before reading kinematics")

    # ------------------------------------------------------------------ frames
    def frame_pose(self, name: str) -> pin.SE3:
        """World pose of frame ``name`` (a copy)."""
        self._check_updated()
        return pin.SE3(pin.updateFramePlacement(self.model, self.data, self.frame_id(name)))

    def frame_velocity(self, name: str) -> NDArray[np.float64]:
        """(6,) ``[ṗ (m/s); ω (rad/s)]`` of the frame, LOCAL_WORLD_ALIGNED."""
        self._check_updated()
        return pin.getFrameVelocity(self.model, self.data, self.frame_id(name), _LWA).vector

    def frame_jacobian(self, name: str) -> NDArray[np.float64]:
        """(6, nv) Jacobian mapping v to ``[ṗ; ω]``, LOCAL_WORLD_ALIGNED."""
        self._check_updated()
        return pin.getFrameJacobian(self.model, self.data, self.frame_id(name), _LWA)

    def frame_drift(self, name: str) -> NDArray[np.float64]:
        """(6,) ``J̇ v = [p̈; ω̇]`` at v̇ = 0: the frame origin's classical acceleration
        (m/s²) and angular acceleration (rad/s²), LOCAL_WORLD_ALIGNED."""
        self._check_updated()
        fid = self.frame_id(name)
        return pin.getFrameClassicalAcceleration(self.model, self.data, fid, _LWA).vector

    # ------------------------------------------------------------------ points on frames
    def _lever(self, fid: int, offset: NDArray[np.float64]) -> tuple[pin.SE3, NDArray[np.float64]]:
        oMf = pin.updateFramePlacement(self.model, self.data, fid)
        return oMf, oMf.rotation @ offset

    def point_position(
        self, frame: str, offset: NDArray[np.float64] | None = None
    ) -> NDArray[np.float64]:
        """(3,) world position (m) of the point at ``offset`` (m, in ``frame``)."""
        self._check_updated()
        off = self._ZERO_OFFSET if offset is None else np.asarray(offset, dtype=float)
        oMf, r = self._lever(self.frame_id(frame), off)
        return oMf.translation + r

    def point_jacobian(
        self, frame: str, offset: NDArray[np.float64] | None = None
    ) -> NDArray[np.float64]:
        """(3, nv) Jacobian of the point's world velocity: ``J_lin − [R r]× J_ang``."""
        self._check_updated()
        off = self._ZERO_OFFSET if offset is None else np.asarray(offset, dtype=float)
        fid = self.frame_id(frame)
        _, r = self._lever(fid, off)
        J = pin.getFrameJacobian(self.model, self.data, fid, _LWA)
        return J[:3] - _skew(r) @ J[3:]

    def point_velocity(
        self, frame: str, offset: NDArray[np.float64] | None = None
    ) -> NDArray[np.float64]:
        """(3,) world velocity (m/s) of the point: ``ṗ + ω × R r``."""
        self._check_updated()
        off = self._ZERO_OFFSET if offset is None else np.asarray(offset, dtype=float)
        fid = self.frame_id(frame)
        _, r = self._lever(fid, off)
        vel = pin.getFrameVelocity(self.model, self.data, fid, _LWA).vector
        return vel[:3] + _cross(vel[3:], r)

    def point_drift(
        self, frame: str, offset: NDArray[np.float64] | None = None
    ) -> NDArray[np.float64]:
        """(3,) classical acceleration (m/s²) of the point at v̇ = 0:
        ``p̈_o + α × r + ω × (ω × r)`` with ``r = R offset``."""
        self._check_updated()
        off = self._ZERO_OFFSET if offset is None else np.asarray(offset, dtype=float)
        fid = self.frame_id(frame)
        _, r = self._lever(fid, off)
        acc = pin.getFrameClassicalAcceleration(self.model, self.data, fid, _LWA).vector
        w = pin.getFrameVelocity(self.model, self.data, fid, _LWA).angular
        return acc[:3] + _cross(acc[3:], r) + _cross(w, _cross(w, r))

    def frame_kinematics(self, frame: str | int) -> FrameKinematics:
        """Pose, velocity, Jacobian and drift of a frame in one call (the same values as
        ``frame_pose``, ``frame_velocity``, ``frame_jacobian``, ``frame_drift``).
        ``frame``: its name, or its id from :meth:`frame_id` (a task looks it up once)."""
        self._check_updated()
        model, data = self.model, self.data
        fid = frame if isinstance(frame, int) else self.frame_id(frame)
        pose = pin.SE3(pin.updateFramePlacement(model, data, fid))
        return FrameKinematics(
            pose,
            pin.getFrameVelocity(model, data, fid, _LWA).vector,
            pin.getFrameJacobian(model, data, fid, _LWA),
            pin.getFrameClassicalAcceleration(model, data, fid, _LWA).vector,
        )

    def points_kinematics(self, frame: str | int, offsets: NDArray[np.float64]) -> PointsKinematics:
        """World positions, velocities, stacked Jacobian and drift of k points fixed in ``frame``.

        ``frame``: its name or its id (:meth:`frame_id`); ``offsets`` (k, 3) in m, in
        the frame. Returns positions (k, 3), velocities (k, 3), J (3k, nv) with rows
        ``[x0 y0 z0 x1 ...]`` and drift (3k,) — the same values as the single-point
        accessors, in one vectorised pass (contacts use it).
        """
        self._check_updated()
        model, data = self.model, self.data
        fid = frame if isinstance(frame, int) else self.frame_id(frame)
        off = np.asarray(offsets, dtype=float).reshape(-1, 3)
        k = off.shape[0]
        oMf = pin.updateFramePlacement(model, data, fid)
        J6 = pin.getFrameJacobian(model, data, fid, _LWA)
        vel = pin.getFrameVelocity(model, data, fid, _LWA).vector
        acc = pin.getFrameClassicalAcceleration(model, data, fid, _LWA).vector
        if k == 1 and not off.any():
            # the frame origin itself (a hand or foot task's usual point): r = 0 makes
            # every lever-arm term vanish exactly, so skip the products
            return PointsKinematics(
                oMf.translation.reshape(1, 3).copy(),
                vel[:3].reshape(1, 3).copy(),
                np.ascontiguousarray(J6[:3]),
                acc[:3].copy(),
            )
        r = off @ oMf.rotation.T  # (k, 3) lever arms in world axes
        w, alpha = vel[3:], acc[3:]
        # J_i = J_lin − [r_i]× J_ang for every point at once; [r_i]× = (r_i · _SKEW_BASIS)
        skews = (r @ _SKEW_BASIS).reshape(k, 3, 3)
        J = (J6[:3] - skews @ J6[3:]).reshape(3 * k, self.nv)
        W = pin.skew(w)
        velocities = vel[:3] + r @ W.T
        drift = acc[:3] + r @ (pin.skew(alpha) + W @ W).T
        return PointsKinematics(oMf.translation + r, velocities, J, drift.reshape(-1))

    # ------------------------------------------------------------------ centre of mass
    # The robot's own CoM: Pinocchio's covers the whole model, objects included, and an
    # object's CoM is its frame's origin, so c_r = (m c − Σ m_o p_o) / m_r, and the same
    # for velocities, Jacobians and drifts (each object's linear LWA frame quantities).
    def _robot_only(self, total: NDArray[np.float64], part: int) -> NDArray[np.float64]:
        if not self.objects:
            return total.copy()
        m_all = float(self.data.mass[0])
        out = total * m_all
        for obj in self.objects.values():
            name = obj.body.name
            if part == 0:
                value = self.frame_pose(name).translation
            elif part == 1:
                value = self.frame_velocity(name)[:3]
            elif part == 2:
                value = self.frame_jacobian(name)[:3]
            else:
                value = self.frame_drift(name)[:3]
            out -= obj.body.mass * value
        return np.asarray(out / self._robot_mass(), dtype=np.float64)

    def _robot_mass(self) -> float:
        """:attr:`total_mass`, summed once (the model's inertias do not change)."""
        if self._mass is None:
            self._mass = self.total_mass
        return self._mass

    def com(self) -> NDArray[np.float64]:
        """(3,) the robot's centre of mass in the world (m), objects excluded."""
        self._check_updated()
        return self._robot_only(self.data.com[0], 0)

    def com_velocity(self) -> NDArray[np.float64]:
        """(3,) CoM velocity (m/s)."""
        self._check_updated()
        return self._robot_only(self.data.vcom[0], 1)

    def com_jacobian(self) -> NDArray[np.float64]:
        """(3, nv) CoM Jacobian (ċ = J_com v)."""
        self._check_updated()
        return self._robot_only(self.data.Jcom, 2)

    def com_drift(self) -> NDArray[np.float64]:
        """(3,) CoM acceleration at v̇ = 0 (m/s²)."""
        self._check_updated()
        return self._robot_only(self.data.acom[0], 3)

    def com_kinematics(
        self,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``(com(), com_velocity(), com_jacobian(), com_drift())`` in one call (copies)."""
        self._check_updated()
        data = self.data
        if not self.objects:
            return data.com[0].copy(), data.vcom[0].copy(), data.Jcom.copy(), data.acom[0].copy()
        # the four quantities of _robot_only, each object's frame read once
        m_all = float(data.mass[0])
        c, c_dot = data.com[0] * m_all, data.vcom[0] * m_all
        J, drift = data.Jcom * m_all, data.acom[0] * m_all
        for obj in self.objects.values():
            fk = self.frame_kinematics(obj.body.name)
            m = obj.body.mass
            c -= m * fk.pose.translation
            c_dot -= m * fk.velocity[:3]
            J -= m * fk.jacobian[:3]
            drift -= m * fk.drift[:3]
        m_r = self._robot_mass()
        return c / m_r, c_dot / m_r, J / m_r, drift / m_r

    @property
    def total_mass(self) -> float:
        """The robot's mass (kg), objects excluded."""
        return float(pin.computeTotalMass(self.model)) - sum(
            o.body.mass for o in self.objects.values()
        )

    # ------------------------------------------------------------------ contact geometry
    def contact_points(self, body: str) -> ContactPointSet:
        """Contact points of ``body``: its robot profile's sole when the profile gives
        one, else from its URDF collision geometry (:mod:`lqpscen.model.geometry`: box
        corners of the face lowest at the neutral upright posture, a sphere's lowest
        point, a cylinder's, the support rectangle of a mesh's lowest vertices)."""
        if body in self._contact_sets:
            return self._contact_sets[body]
        if body not in self.body_names:
            raise ModelError(unknown_listed("body", body, self.body_names))
        if self.profile is not None and body in self.profile.soles:
            cps = ContactPointSet(body, body, self.profile.soles[body].points())
            self._contact_sets[body] = cps
            return cps
        shapes = self._shapes.get(body, [])
        if not shapes:
            raise ModelError(
                f"body '{body}' has no collision geometry, so its contact points cannot be "
                f"taken from it; bodies with collision geometry: "
                f"{', '.join(self.bodies_with_collision) or 'none'}"
            )
        # Reference posture: neutral, base upright at the origin.
        q0 = pin.neutral(self.model)
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, q0)
        R = data.oMf[self.frame_id(body)].rotation

        def mesh_file(uri: str) -> Path:
            return self.packages.resolve(uri, self.urdf_path)

        points = np.vstack([lowest_points(s, R, mesh_file) for s in shapes])
        cps = ContactPointSet(body, body, points)
        self._contact_sets[body] = cps
        return cps

    def collision_shapes(self, body: str) -> list[CollisionShape]:
        """The URDF's ``<collision>`` shapes of ``body`` (empty if it has none); mesh
        URIs resolve with ``self.packages.resolve(uri, self.urdf_path)``."""
        if body not in self.body_names:
            raise ModelError(unknown_listed("body", body, self.body_names))
        return list(self._shapes.get(body, []))

    def contact_point_set(
        self,
        body: str,
        points: Sequence[Sequence[float]] | NDArray[np.float64] | None = None,
        sole: Sole | None = None,
    ) -> ContactPointSet:
        """A contact's points on ``body``: ``points`` (k, 3) as given (m, body frame), else
        the corners of ``sole``, else :meth:`contact_points`."""
        if body not in self.body_names:
            raise ModelError(unknown_listed("body", body, self.body_names))
        if points is not None:
            return ContactPointSet(body, body, np.asarray(points, dtype=float).reshape(-1, 3))
        if sole is not None:
            return ContactPointSet(body, body, sole.points())
        return self.contact_points(body)
