"""DART implementation of the :class:`~lqpscen.sim.protocol.Simulator` protocol.

The robot is loaded from the same URDF as the controller's Pinocchio model and made
consistent with it:

- links without ``<inertial>`` get a negligible inertia (1e-15 kg) instead of DART's
  1 kg default, which would make the iCub weigh 207 kg instead of 33; those links are
  all welded, so they only add 1e-15 kg each (DART rejects exactly zero with a warning
  per link); the welded leaf links without shapes (~170 sensor/skin frames of the
  iCub) are then removed, which makes a contact step ~3× cheaper;
- joint damping, spring stiffness and Coulomb friction from the URDF are zeroed: the
  controller's model has none;
- joint position limits are not enforced (DART's default): keeping joints inside their
  limits is the controller's job (paper eq. 3), and a violation must show in the trace,
  not be hidden by the simulator;
- torques are applied as given, without clipping at the URDF effort limits (the iCub's
  upper-body limits there are placeholders; the controller bounds τ, eq. 2);
- only the URDF's ``<collision>`` elements are loaded (visuals are dropped: nothing
  is rendered here, and the meshes would double the load time); a robot is parsed once
  per process and every simulator of it gets a clone (:data:`_PARSED`);
- self-collision is off; robot–ground, robot–object, object–ground and object–object
  collisions are on — every world object against every robot link that has collision
  geometry — using the URDF's ``<collision>`` geometry (the sole boxes of the feet,
  collision meshes elsewhere), never the visual meshes. Fixed bodies (ground, fixed
  objects) are not checked against each other.

Collision detection is ODE's (``SimSettings.collision_detector = "ode"``, the default):
measured right for a sphere, a box and a cylinder against the robot's meshes and against
each other, and the cheapest of DART's detectors (docs/simulation.md). FCL, DART's
default, is kept as ``"fcl"`` to reproduce earlier runs: its sphere–mesh contacts have
the wrong sign, so a sphere sinks through the robot, with up to 1000 contacts and steps
4 to 700 times slower than ODE's; and it reports one contact point between a cylinder
and a box, so a cylinder rocks on its rim (≈1 mm) where ODE rests it on 8 points. DART can use one detector per world only, and dartpy cannot add contacts found
by another, so detectors cannot be combined per pair. The two detectors' sole contacts
differ only in where the point lies in the penetration (FCL: half way, ODE: at the
penetrating corner; ≤ 20 µm apart).

The ground is a welded box whose top face is ``z = ground_height``. Objects are one
skeleton each: a FreeJoint body of uniform density, or a welded body when fixed.

Grasps are DART joint constraints: a weld (:class:`dartpy.constraint.WeldJointConstraint`,
the relative pose at the grasp instant is kept) or, when grasp points are given, one
ball joint per point (:class:`dartpy.constraint.BallJointConstraint`), which is exactly
the controller's point loop closure (paper eq. 8). Both are velocity-level constraints
with 20% position-error reduction per step: a grasp slips by well under a millimetre.
Several links may hold one object (redundant welds are handled); a link may also be
welded to a fixed object. While grasped, collisions between the object and the
grasping link, its parent link and the links welded to either are ignored, since the
hand holds it at a point that may lie inside their collision meshes.

Determinism: one thread, the Dantzig LCP solver, no sleeping bodies, no randomness;
:meth:`reset` restores every piece of state that influences a step (including, for FCL,
a fresh collision detector once one has been used), so two runs from the same reset with
the same torques give bit-identical states, in one process or across processes.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import dartpy as dart
import numpy as np
from numpy.typing import NDArray

from lqpscen.errors import DivergenceError, ModelError, SimulationError, unknown_name
from lqpscen.maths.rotations import matrix_to_quat, quat_to_matrix, quat_to_rotvec
from lqpscen.model.packages import Packages
from lqpscen.model.state import State
from lqpscen.sim import dart_contact
from lqpscen.sim.mapping import dart_to_pin, pin_to_dart
from lqpscen.sim.push import ExternalWrench
from lqpscen.sim.world import (
    COLLISION_DETECTORS,
    GROUND_NAME,
    Box,
    ContactSet,
    Cylinder,
    Shape,
    SimSettings,
    Sphere,
    WorldObject,
)

Vector = NDArray[np.float64]

ROBOT_SKELETON = "robot"
_NEGLIGIBLE_MASS = 1e-15  # kg; see the module docstring
_NEGLIGIBLE_MOMENT = 1e-18  # kg·m²
_GROUND_EXTENT = 100.0  # m, side of the ground box
_GROUND_THICKNESS = 1.0  # m
# DART corrects 1% of a weld's or ball joint's position error per step by default, so a
# grasp slips by ~3 mm while the arm swings; 20% per step keeps it within ~0.3 mm and
# stays stable. The parameter is a class-level (process-wide) setting of DART's
# DynamicJointConstraint, shared by WeldJointConstraint and BallJointConstraint.
_GRASP_ERROR_REDUCTION = 0.2
_MAX_START_PENETRATION = 0.005  # m; deeper overlaps at reset are refused
#: The robots parsed in this process, pruned, by (URDF path, its text without visuals, base,
#: package roots): a simulator of the same robot clones one (0.03 s for the iCub) instead of
#: parsing its URDF again (0.25 s, mostly assimp reading the collision meshes), which serves
#: the processes that run several scenarios (golden checks, sweeps, tests). At most
#: _PARSED_KEPT robots are kept, the oldest dropped first. Mesh files are not in the key: a
#: mesh replaced on disk while the process runs is not read again.
_PARSED: dict[tuple[str, str, bool, tuple[tuple[str, str], ...]], Any] = {}
_PARSED_KEPT = 4


def default_package_dirs(urdf: Path | None = None) -> dict[str, Path]:
    """The directory of each package ``urdf``'s meshes use, found as the controller's model
    finds them (:mod:`lqpscen.model.packages`: ROS_PACKAGE_PATH, AMENT_PREFIX_PATH, the
    installed robot descriptions); without a URDF, icub-models' ``iCub``."""
    if urdf is not None:
        return Packages().check_urdf(urdf)
    try:
        import icub_models
    except ImportError:  # the iCub models are optional for other URDFs
        return {}
    return {"iCub": Path(icub_models.get_models_path()).parent}


_WARNED: set[str] = set()


def _warn_once(message: str) -> None:
    """A RuntimeWarning, once per process for each message."""
    if message not in _WARNED:
        import warnings

        _WARNED.add(message)
        warnings.warn(message, RuntimeWarning, stacklevel=3)


@dataclass
class _Grasp:
    """One grasp: its DART constraints and the collision pairs it switched off."""

    robot_body: str
    constraints: list[Any]
    ignored_pairs: list[tuple[Any, Any]] = field(default_factory=list)


@dataclass
class _Push:
    """A push being applied: its wrench, the DART body node and its vectors as arrays."""

    wrench: ExternalWrench
    body: Any
    force: Vector
    torque: Vector | None
    point: Vector


class DartSimulator:
    """The robot and its world simulated in DART (see the module docstring for the model).

    ``urdf``: the robot's URDF; ``floating_base``: a free-floating root (FreeJoint) or a
    root link welded to the world; ``objects``: the world objects; ``settings``: time
    step, gravity, ground. ``joint_names``: the controller's actuated-joint order
    (default: the URDF loader's, which is Pinocchio's); ``package_dirs``: the directory
    of each ``package://`` package (default: :func:`default_package_dirs`); ``base_pose``:
    a fixed base's 4×4 pose in the world (default: the origin).
    """

    def __init__(
        self,
        urdf: Path,
        *,
        floating_base: bool,
        objects: Sequence[WorldObject] = (),
        settings: SimSettings | None = None,
        joint_names: Sequence[str] | None = None,
        package_dirs: Mapping[str, Path] | None = None,
        base_pose: NDArray[np.float64] | None = None,
    ) -> None:
        self._settings = settings if settings is not None else SimSettings()
        self._floating = floating_base
        self._dt = float(self._settings.time_step)
        self._steps = 0
        self._closed = False

        self._world = dart.simulation.World()
        self._world.setTimeStep(self._dt)
        self._world.setGravity(np.asarray(self._settings.gravity, dtype=np.float64))
        # One thread keeps the contact solve order, hence the results, reproducible.
        self._world.setNumSimulationThreads(1)
        self._world.getConstraintSolver().setCollisionDetector(
            _collision_detector(self._settings.collision_detector)
        )
        self._detector_used = False
        # Split impulse corrects penetration in positions only: without it the correction
        # shows as a spurious ~1 mm/s velocity of bodies at rest, which the controller
        # would read as motion.
        self._world.getConstraintSolver().setSplitImpulseEnabled(True)
        # Resting contacts keep up to this depth uncorrected: with DART's 0 a sole corner
        # driven to zero depth leaves the contact set for a step and the foot tips. And
        # loaded resting contacts sink into that layer (constraint-force mixing): DART's
        # position integration lifts a stance foot out of the ground by ½ Δt² (J̇ v)·n per
        # step, which only a compliance that lets the load press it back in makes up for
        # (lqpscen.sim.dart_contact, docs/simulation.md). A dartpy build that does not
        # export DART's setters (another platform's wheel) runs with DART's own values,
        # saying so once: the trace is then that of DART's defaults.
        for name, key, value, dart_default in (
            ("error_allowance", "contact_error_allowance",
             self._settings.contact_error_allowance, 0.0),
            ("constraint_force_mixing", "contact_force_mixing",
             self._settings.contact_force_mixing, 1e-5),
        ):  # fmt: skip
            try:
                dart_contact.set_parameter(name, value)
            except dart_contact.DartContactParameterError as exc:
                if value != dart_default:
                    _warn_once(f"simulation.{key} not applied: {exc}")
        # DART puts bodies at rest to sleep, and a sleeping body's contacts report zero
        # force: the loop reads those forces (ZMP, contact checks), so nothing sleeps.
        deactivation = self._world.getDeactivationOptions()
        deactivation.mEnabled = False
        self._world.setDeactivationOptions(deactivation)

        self._robot = self._load_robot(Path(urdf), package_dirs)
        if base_pose is not None and not floating_base:  # the root link welded there
            pose = dart.math.Isometry3()
            pose.set_matrix(np.asarray(base_pose, dtype=np.float64))
            self._robot.getRootJoint().setTransformFromParentBodyNode(pose)
        self._world.addSkeleton(self._robot)
        self._nv = self._robot.getNumDofs()
        self._nbase = 6 if floating_base else 0
        self._na = self._nv - self._nbase
        dart_joints = [self._robot.getDof(i).getName() for i in range(self._nbase, self._nv)]
        self._joint_names = self._joint_order(dart_joints, joint_names)
        # Controller joint i is DART dof _dof_index[i]; identity for the URDF's order.
        self._dof_index = np.array(
            [self._nbase + dart_joints.index(n) for n in self._joint_names], dtype=np.intp
        )
        self._identity_order = bool(
            np.array_equal(self._dof_index, np.arange(self._nbase, self._nv))
        )
        self._forces = np.zeros(self._nv)
        self._link_names = {
            self._robot.getBodyNode(i).getName() for i in range(self._robot.getNumBodyNodes())
        }

        self._objects: dict[str, WorldObject] = {}
        self._object_skels: dict[str, Any] = {}
        self._fixed_bodies: list[Any] = []
        if self._settings.ground:
            ground = self._make_ground()
            self._world.addSkeleton(ground)
            self._fixed_bodies.append(ground.getBodyNode(0))
        for obj in objects:
            self._add_object(obj)
        self._filter = self._world.getConstraintSolver().getCollisionOption().collisionFilter
        for i, first in enumerate(self._fixed_bodies):
            for second in self._fixed_bodies[i + 1 :]:
                self._filter.addBodyNodePairToBlackList(first, second)
        self._grasps: dict[str, list[_Grasp]] = {}
        self._pushes: list[_Push] = []
        # contact labelling caches (contacts()): the bodies' names and index by name, the
        # label of each collision object wrapper and the reported side of each pair
        self._names: tuple[str, ...] = ()
        self._name_index: dict[str, int] = {}
        self._labels: dict[Any, tuple[int, int]] = {}
        self._sides: dict[tuple[Any, Any], tuple[int, int, bool]] = {}
        self._ignored: dict[tuple[str, str], int] = {}

    # ------------------------------------------------------------------ building
    def _load_robot(self, urdf: Path, package_dirs: Mapping[str, Path] | None) -> Any:
        if not urdf.is_file():
            raise ModelError(f"URDF '{urdf}' does not exist or is not a file")
        loader = dart.utils.DartLoader()
        dirs = default_package_dirs(urdf) if package_dirs is None else dict(package_dirs)
        for package, root in dirs.items():
            loader.addPackageDirectory(package, str(root))
        options = loader.getOptions()
        options.mDefaultInertia = dart.dynamics.Inertia(
            _NEGLIGIBLE_MASS, np.zeros(3), _NEGLIGIBLE_MOMENT * np.eye(3)
        )
        options.mDefaultRootJointType = (
            dart.utils.DartLoaderRootJointType.FLOATING
            if self._floating
            else dart.utils.DartLoaderRootJointType.FIXED
        )
        loader.setOptions(options)
        try:
            text = _without_visuals(urdf)
        except ET.ParseError as e:
            raise ModelError(f"URDF '{urdf}' is not valid XML: {e}") from e
        key = (str(urdf), text, self._floating, tuple(sorted((k, str(v)) for k, v in dirs.items())))
        parsed = _PARSED.get(key)
        if parsed is None:
            parsed = loader.parseSkeletonString(text, dart.common.Uri.createFromPath(str(urdf)))
            if parsed is None:
                raise ModelError(
                    f"DART could not load '{urdf}' (a mesh under an unknown package:// root? "
                    f"known roots: {sorted(dirs) or 'none'})"
                )
            _prune_inert_leaves(parsed)
            while len(_PARSED) >= _PARSED_KEPT:
                _PARSED.pop(next(iter(_PARSED)))
            _PARSED[key] = parsed
        # every simulator gets a copy: the parsed robot is never simulated nor changed
        skel = parsed.clone(ROBOT_SKELETON)
        skel.setName(ROBOT_SKELETON)
        skel.setSelfCollisionCheck(False)
        for i in range(skel.getNumDofs()):
            dof = skel.getDof(i)
            dof.setDampingCoefficient(0.0)
            dof.setSpringStiffness(0.0)
            dof.setCoulombFriction(0.0)
        return skel

    def _joint_order(self, dart_joints: list[str], joint_names: Sequence[str] | None) -> list[str]:
        if joint_names is None:
            return list(dart_joints)
        names = list(joint_names)
        missing = [n for n in names if n not in dart_joints]
        if missing:
            raise ModelError(
                "; ".join(unknown_name("joint", n, dart_joints) for n in missing)
                + " in the DART model"
            )
        if len(names) != len(dart_joints) or len(set(names)) != len(names):
            extra = sorted(set(dart_joints) - set(names))
            raise ModelError(
                f"joint_names must list each of the {len(dart_joints)} actuated joints once"
                + (f"; not listed: {', '.join(extra)}" if extra else "")
            )
        return names

    def _make_ground(self) -> Any:
        skel = dart.dynamics.Skeleton(GROUND_NAME)
        _, body = skel.createWeldJointAndBodyNodePair()
        body.setName(GROUND_NAME)
        offset = dart.math.Isometry3()
        offset.set_translation(
            [0.0, 0.0, float(self._settings.ground_height) - 0.5 * _GROUND_THICKNESS]
        )
        body.getParentJoint().setTransformFromParentBodyNode(offset)
        shape = dart.dynamics.BoxShape([_GROUND_EXTENT, _GROUND_EXTENT, _GROUND_THICKNESS])
        node = body.createShapeNode(shape, GROUND_NAME)
        node.createVisualAspect()
        node.createCollisionAspect()
        node.createDynamicsAspect().setFrictionCoeff(float(self._settings.ground_friction))
        return skel

    def _add_object(self, obj: WorldObject) -> None:
        if obj.name in self._objects or obj.name == GROUND_NAME:
            raise SimulationError(
                f"object name '{obj.name}' is used twice (or is the reserved name '{GROUND_NAME}')"
            )
        if obj.name in self._link_names or obj.name == ROBOT_SKELETON:
            raise SimulationError(
                f"object name '{obj.name}' is also a robot link name; contacts would be ambiguous"
            )
        skel = dart.dynamics.Skeleton(obj.name)
        if obj.mass is None:
            joint, body = skel.createWeldJointAndBodyNodePair()
            pose = dart.math.Isometry3()
            pose.set_translation(obj.position)
            pose.set_rotation(quat_to_matrix(obj.quaternion))
            joint.setTransformFromParentBodyNode(pose)
            self._fixed_bodies.append(body)
        else:
            joint, body = skel.createFreeJointAndBodyNodePair()
            body.setInertia(
                dart.dynamics.Inertia(float(obj.mass), np.zeros(3), obj.shape.inertia(obj.mass))
            )
        joint.setName(f"{obj.name}_joint")
        body.setName(obj.name)
        node = body.createShapeNode(_dart_shape(obj.shape), obj.name)
        node.createVisualAspect().setRGBA(np.asarray(obj.color, dtype=np.float64))
        node.createCollisionAspect()
        dynamics = node.createDynamicsAspect()
        dynamics.setFrictionCoeff(float(obj.friction))
        dynamics.setRestitutionCoeff(float(obj.restitution))
        self._world.addSkeleton(skel)
        self._objects[obj.name] = obj
        self._object_skels[obj.name] = skel
        self._place_object(obj.name)

    def _place_object(self, name: str) -> None:
        obj = self._objects[name]
        if obj.fixed:
            return
        skel = self._object_skels[name]
        skel.setPositions(np.concatenate([quat_to_rotvec(obj.quaternion), obj.position]))
        skel.setVelocities(np.zeros(6))
        skel.setForces(np.zeros(6))

    # ------------------------------------------------------------------ properties
    @property
    def time(self) -> float:
        """Simulated time (s) since the last reset: steps taken × time step, exactly."""
        return self._steps * self._dt

    @property
    def time_step(self) -> float:
        return self._dt

    @property
    def joint_names(self) -> list[str]:
        """Actuated joints in the order of torques and of ``State`` joint entries."""
        return list(self._joint_names)

    @property
    def object_names(self) -> list[str]:
        return list(self._objects)

    @property
    def link_names(self) -> list[str]:
        return sorted(self._link_names)

    @property
    def robot_mass(self) -> float:
        """Total mass of the simulated robot (kg)."""
        return float(self._robot.getMass())

    @property
    def world(self) -> Any:
        """The underlying :class:`dartpy.simulation.World`, for inspection and tests."""
        return self._world

    @property
    def robot_skeleton(self) -> Any:
        """The robot's :class:`dartpy.dynamics.Skeleton` (DART coordinates, see mapping)."""
        return self._robot

    # ------------------------------------------------------------------ state
    def reset(self, state: State) -> None:
        self._check_open()
        for name in list(self._grasps):
            self.release(name)
        self._pushes.clear()
        self._robot.clearExternalForces()
        positions, velocities = self._to_dart(state)
        self._robot.resetAccelerations()
        self._robot.clearConstraintImpulses()
        self._robot.setPositions(positions)
        self._robot.setVelocities(velocities)
        self._forces[:] = 0.0
        self._robot.setForces(self._forces)
        for name in self._objects:
            self._place_object(name)
            skel = self._object_skels[name]
            skel.resetAccelerations()
            skel.clearConstraintImpulses()
        # DART's FCL detector keeps state from step to step that changes the contacts'
        # rounding (measured: runs after a reset differ in the last bits from the first
        # run; removing and re-adding the skeletons does not help): a fresh detector makes
        # a run after reset bit-identical to a run on a new simulator. It rebuilds the
        # collision meshes' bounding volumes (~0.9 s for the iCub), so it is only done
        # when the detector has stepped since it was made. ODE's runs after a reset are
        # bit-identical without it (docs/simulation.md), and a new ODE detector costs
        # ~0.6 s, so it is kept.
        if self._detector_used and self._settings.collision_detector == "fcl":
            self._world.getConstraintSolver().setCollisionDetector(
                _collision_detector(self._settings.collision_detector)
            )
            self._detector_used = False
        self._forget_labels()
        self._world.getConstraintSolver().clearLastCollisionResult()
        self._world.setTime(0.0)
        self._steps = 0
        self._check_initial_overlap()

    def _check_initial_overlap(self) -> None:
        """Refuse a start where bodies overlap by more than ``_MAX_START_PENETRATION``.

        A robot or object started inside the ground or an object (a fixed-base robot at
        the origin with its legs under a ground at z = 0, a box placed through a table)
        is a scenario error, and a costly one: mesh–box overlaps produce thousands of
        contacts and seconds per step. One collision query (~20 µs when nothing
        overlaps) finds it before the first step.
        """
        solver = self._world.getConstraintSolver()
        result = dart.collision.CollisionResult()
        self._world.checkCollision(solver.getCollisionOption(), result)
        deepest: dict[tuple[str, str], float] = {}
        for contact in result.getContacts():
            if contact.penetrationDepth <= _MAX_START_PENETRATION:
                continue
            a = self._label(contact.collisionObject1)
            b = self._label(contact.collisionObject2)
            names = self._names
            pair = (names[a[0]], names[b[0]]) if a[1] >= b[1] else (names[b[0]], names[a[0]])
            deepest[pair] = max(deepest.get(pair, 0.0), float(contact.penetrationDepth))
        self._forget_labels()
        if deepest:
            worst = sorted(deepest.items(), key=lambda item: -item[1])[:5]
            listed = ", ".join(f"'{a}' in '{b}' by {1e3 * d:.1f} mm" for (a, b), d in worst)
            raise SimulationError(
                f"the initial state has overlapping bodies: {listed}; place the robot and "
                "objects so that they at most touch"
            )

    def _to_dart(self, state: State) -> tuple[Vector, Vector]:
        q = np.asarray(state.q, dtype=np.float64)
        v = np.asarray(state.v, dtype=np.float64)
        nq = self._na + (7 if self._floating else 0)
        if q.shape != (nq,) or v.shape != (self._nv,):
            raise SimulationError(
                f"state has nq {q.size} and nv {v.size}; the simulated robot needs "
                f"nq {nq} and nv {self._nv}"
            )
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            raise SimulationError("state contains non-finite numbers")
        positions, velocities = pin_to_dart(q, v, floating_base=self._floating)
        if self._identity_order:
            return positions, velocities
        out_p, out_v = positions.copy(), velocities.copy()
        out_p[self._dof_index] = positions[self._nbase :]
        out_v[self._dof_index] = velocities[self._nbase :]
        return out_p, out_v

    def state(self) -> State:
        self._check_open()
        positions = self._robot.getPositions()
        velocities = self._robot.getVelocities()
        # One dot product is NaN or inf iff an entry is: cheaper than isfinite twice.
        if not math.isfinite(float(positions @ positions + velocities @ velocities)):
            raise DivergenceError(
                f"the simulation diverged (non-finite state) at t={self.time:g} s"
            )
        if not self._identity_order:
            positions = np.concatenate([positions[: self._nbase], positions[self._dof_index]])
            velocities = np.concatenate([velocities[: self._nbase], velocities[self._dof_index]])
        q, v = dart_to_pin(positions, velocities, floating_base=self._floating)
        return State(q, v)

    def set_torques(self, tau: Vector) -> None:
        self._check_open()
        tau = np.asarray(tau, dtype=np.float64)
        if tau.shape != (self._na,):
            raise SimulationError(
                f"torque vector has shape {tau.shape}; the robot has {self._na} actuated joints"
            )
        # cheap screen: the product is finite when every entry is (and not too large)
        if not math.isfinite(float(tau @ tau)):
            bad = [self._joint_names[i] for i in np.flatnonzero(~np.isfinite(tau))]
            if bad:
                raise SimulationError(f"non-finite torque for joint(s) {', '.join(bad)}")
        if self._identity_order:
            self._forces[self._nbase :] = tau
        else:
            self._forces[self._dof_index] = tau
        self._robot.setForces(self._forces)

    def step(self, n: int = 1) -> None:
        self._check_open()
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
            raise SimulationError(f"step count must be a non-negative integer, got {n!r}")
        world = self._world
        self._detector_used = self._detector_used or n > 0
        if self._pushes:
            for _ in range(int(n)):
                self._apply_pushes()
                world.step(False)
                self._steps += 1
            return
        for _ in range(int(n)):
            # resetCommand=False keeps the joint forces set by set_torques for the next
            # step, so torques are held over the control period without per-step calls
            # (and the links' external forces: pushes set theirs before every step).
            world.step(False)
        self._steps += int(n)

    def push(self, wrench: ExternalWrench) -> None:
        self._check_open()
        if wrench.link not in self._link_names:
            raise SimulationError(unknown_name("robot link", wrench.link, self._link_names))
        body = self._robot.getBodyNode(wrench.link)
        torque = np.asarray(wrench.torque, dtype=np.float64)
        self._pushes.append(
            _Push(
                wrench,
                body,
                np.asarray(wrench.force, dtype=np.float64),
                torque if torque.any() else None,
                np.asarray(wrench.point, dtype=np.float64),
            )
        )

    def _apply_pushes(self) -> None:
        """Set each pushed link's external wrench for the coming step ``[t, t + h)``, the
        profiles at its midpoint (:mod:`lqpscen.sim.push`); drop the pushes that are over
        once their links are cleared."""
        t, h = self.time, self._dt
        for p in self._pushes:
            p.body.clearExternalForces()
        for p in self._pushes:
            s = p.wrench.step_scale(t, h)
            if s == 0.0:
                continue
            local = p.wrench.local
            # DART: the force at an offset in the link's frame, in link or world axes
            p.body.addExtForce(s * p.force, p.point, local, True)
            if p.torque is not None:
                p.body.addExtTorque(s * p.torque, local)
        if any(p.wrench.end <= t + 0.5 * h for p in self._pushes):
            self._pushes = [p for p in self._pushes if p.wrench.end > t + 0.5 * h]

    # ------------------------------------------------------------------ contacts
    def contacts(self) -> ContactSet:
        """The last step's contact points as one :class:`ContactSet`, in DART's order.

        Each of DART's contact objects is read once (its two collision objects, point
        and force: the wrapper calls are the cost here) and the set's arrays are built
        from the lists, one conversion each. Which side is reported as ``body``
        depends only on the pair of collision objects, so it is cached per pair
        (:meth:`_side`)."""
        self._check_open()
        sides = self._sides
        points: list[Vector] = []
        forces: list[Vector] = []
        chosen: list[tuple[int, int, bool]] = []
        for contact in self._world.getLastCollisionResult().getContacts():
            pair = (contact.collisionObject1, contact.collisionObject2)
            side = sides.get(pair) or self._side(pair)
            points.append(contact.point)
            # DART's Contact.force acts on collisionObject1 (world frame): negated when
            # the second body is the one reported
            forces.append(-contact.force if side[2] else contact.force)
            chosen.append(side)
        if not chosen:
            return ContactSet.empty(self._names)
        ids = np.array(chosen, dtype=np.intp)
        return ContactSet(self._names, ids[:, 0], ids[:, 1], np.array(points), np.array(forces))

    def _side(self, pair: tuple[Any, Any]) -> tuple[int, int, bool]:
        """(body, other, flipped) of a contact between two DART collision objects: the
        indices in ``_names`` of the body reported and of the one it touches, and
        whether that body is the pair's second (its force is then minus DART's).
        Cached per pair of wrappers (the cache keeps them alive, so pybind11 keeps
        handing back the same ones)."""
        if len(self._sides) > 100_000:  # wrappers not reused after all: stay bounded
            self._forget_labels()
        a, b = self._label(pair[0]), self._label(pair[1])
        side = (a[0], b[0], False) if a[1] >= b[1] else (b[0], a[0], True)
        self._sides[pair] = side
        return side

    def _label(self, collision_object: Any) -> tuple[int, int]:
        """(name index, rank) of the body behind a DART collision object, cached.

        The name is the body's index in ``_names`` (the tuple only grows: a
        :class:`ContactSet` of an earlier step keeps reading right). The rank orders
        which side of a contact is reported as ``body``: the robot (3), then free
        objects (2), fixed objects (1), the ground (0); between two free objects DART's
        order is kept. pybind11 hands back the same Python wrapper for the same C++
        collision object while one is alive, so the cache (which keeps them alive)
        turns three wrapper calls into a dict look-up.
        """
        cached = self._labels.get(collision_object)
        if cached is not None:
            return cached
        body = collision_object.getShapeFrame().asShapeNode().getBodyNodePtr()
        skel_name = body.getSkeleton().getName()
        if skel_name == ROBOT_SKELETON:
            name, rank = body.getName(), 3
        elif skel_name == GROUND_NAME:
            name, rank = skel_name, 0
        else:
            name, rank = skel_name, 1 if self._objects[skel_name].fixed else 2
        index = self._name_index.get(name)
        if index is None:
            index = self._name_index[name] = len(self._names)
            self._names = (*self._names, name)
        label = (index, rank)
        self._labels[collision_object] = label
        return label

    def _forget_labels(self) -> None:
        """Empty the label and side caches (after a reset: DART's collision objects may
        be new ones)."""
        self._labels.clear()
        self._sides.clear()

    # ------------------------------------------------------------------ objects
    def _object(self, name: str) -> Any:
        skel = self._object_skels.get(name)
        if skel is None:
            raise SimulationError(unknown_name("object", name, self._objects))
        return skel

    def object_pose(self, name: str) -> tuple[Vector, Vector]:
        self._check_open()
        transform = self._object(name).getBodyNode(0).getWorldTransform()
        return np.array(transform.translation()), matrix_to_quat(transform.rotation())

    def object_velocity(self, name: str) -> Vector:
        self._check_open()
        body = self._object(name).getBodyNode(0)
        rotation = np.asarray(body.getWorldTransform().rotation())
        linear = rotation.T @ np.asarray(body.getLinearVelocity())
        angular = rotation.T @ np.asarray(body.getAngularVelocity())
        return np.concatenate([linear, angular])

    def grasp(
        self, robot_body: str, object_name: str, points: Sequence[Vector] | None = None
    ) -> None:
        self._check_open()
        if robot_body not in self._link_names:
            raise SimulationError(unknown_name("robot link", robot_body, self._link_names))
        target = self._object(object_name).getBodyNode(0)
        held = self._grasps.setdefault(object_name, [])
        if any(g.robot_body == robot_body for g in held):
            raise SimulationError(f"object '{object_name}' is already grasped by '{robot_body}'")
        link = self._robot.getBodyNode(robot_body)
        solver = self._world.getConstraintSolver()
        dart.constraint.DynamicJointConstraint.setErrorReductionParameter(_GRASP_ERROR_REDUCTION)
        constraints: list[Any] = []
        if points is None:
            constraints.append(dart.constraint.WeldJointConstraint(link, target))
        else:
            pts = [np.asarray(p, dtype=np.float64).reshape(-1) for p in points]
            if not pts or any(p.shape != (3,) or not np.all(np.isfinite(p)) for p in pts):
                raise SimulationError(
                    f"grasp of '{object_name}' by '{robot_body}': points must be a non-empty "
                    "list of finite 3-vectors (world coordinates, m)"
                )
            constraints.extend(dart.constraint.BallJointConstraint(link, target, p) for p in pts)
        for constraint in constraints:
            solver.addConstraint(constraint)
        grasp = _Grasp(robot_body, constraints)
        for other in self._neighbour_links(link):
            self._ignore(other, target, +1)
            grasp.ignored_pairs.append((other, target))
        held.append(grasp)

    def _ignore(self, link: Any, target: Any, change: int) -> None:
        """Count grasps ignoring the collision pair (link, target); the pair is on the
        filter's blacklist while the count is positive (two hands may share a pair)."""
        key = (link.getName(), target.getSkeleton().getName())
        count = self._ignored.get(key, 0) + change
        if count > 0 and key not in self._ignored:
            self._filter.addBodyNodePairToBlackList(link, target)
        if count <= 0:
            self._ignored.pop(key, None)
            self._filter.removeBodyNodePairFromBlackList(link, target)
        else:
            self._ignored[key] = count

    def _neighbour_links(self, link: Any) -> list[Any]:
        """The grasping link, its parent link and the links welded to either."""
        group = [link]
        parent = link.getParentBodyNode()
        if parent is not None:
            group.append(parent)
        out: list[Any] = []
        for root in group:
            out.append(root)
            for i in range(root.getNumChildBodyNodes()):
                child = root.getChildBodyNode(i)
                if child.getParentJoint().getNumDofs() == 0:
                    out.append(child)
        return out

    def release(self, object_name: str) -> None:
        self._check_open()
        self._object(object_name)
        held = self._grasps.pop(object_name, None)
        if not held:
            grasped = sorted(self._grasps)
            raise SimulationError(
                f"object '{object_name}' is not grasped"
                + (f" (grasped: {', '.join(grasped)})" if grasped else " (nothing is grasped)")
            )
        solver = self._world.getConstraintSolver()
        for grasp in held:
            for constraint in grasp.constraints:
                solver.removeConstraint(constraint)
            for first, second in grasp.ignored_pairs:
                self._ignore(first, second, -1)

    def grasped(self) -> dict[str, list[str]]:
        """Object name → the robot links holding it."""
        return {name: [g.robot_body for g in held] for name, held in self._grasps.items()}

    def close(self) -> None:
        if self._closed:
            return
        self._grasps.clear()
        self._world.getConstraintSolver().removeAllConstraints()
        self._world.removeAllSkeletons()
        self._closed = True

    def _check_open(self) -> None:
        if self._closed:
            raise SimulationError("the simulator was closed")

    def __enter__(self) -> DartSimulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _without_visuals(urdf: Path) -> str:
    """The URDF's text without its ``<visual>`` elements.

    The simulator collides with ``<collision>`` geometry only and never renders (the
    recording is drawn from the trace), so loading the visual meshes would only double
    the load time (0.85 s → 0.4 s for the iCub) and memory.
    """
    root = ET.parse(urdf).getroot()
    for link in root.iter("link"):
        for visual in link.findall("visual"):
            link.remove(visual)
        # a zero mass (TALOS's camera frames) makes DART warn per link; the negligible
        # inertia of links without <inertial> is the same for the dynamics
        mass, inertia = link.find("inertial/mass"), link.find("inertial/inertia")
        if mass is not None and float(mass.get("value") or 0.0) <= 0.0:
            mass.set("value", repr(_NEGLIGIBLE_MASS))
            for axis in ("ixx", "iyy", "izz") if inertia is not None else ():
                inertia.set(axis, repr(_NEGLIGIBLE_MOMENT))  # type: ignore[union-attr]
    return ET.tostring(root, encoding="unicode")


def _collision_detector(kind: str) -> Any:
    """A new collision detector of ``kind`` (one of :data:`COLLISION_DETECTORS`).

    FCL is configured as DART's defaults, stated so that they cannot drift: analytic
    primitives (box–box gives the 4 corners of a sole) and DART's contact-point
    computation.
    """
    if kind == "ode":
        return dart.collision.OdeCollisionDetector()
    if kind == "fcl":
        detector = dart.collision.FCLCollisionDetector()
        detector.setPrimitiveShapeType(dart.collision.FCLCollisionDetector.PrimitiveShape.PRIMITIVE)
        detector.setContactPointComputationMethod(
            dart.collision.FCLCollisionDetector.ContactPointComputationMethod.DART
        )
        return detector
    raise SimulationError(
        f"unknown collision detector '{kind}' (valid: {', '.join(COLLISION_DETECTORS)})"
    )


def _prune_inert_leaves(skel: Any) -> int:
    """Remove welded leaf links without shapes and with only the negligible default inertia.

    The iCub URDF has ~170 such links (sensor and skin frames). They change neither the
    dynamics nor the collisions, but DART's contact solve costs one pass over all body
    nodes per constraint row, so they made a standing step ~5× slower. Repeats until no
    such leaf is left (a chain of frames is removed from its tip). Returns the count.
    """
    removed = 0
    while True:
        leaves = [
            body
            for body in skel.getBodyNodes()
            if body.getNumChildBodyNodes() == 0
            and body.getParentBodyNode() is not None
            and body.getParentJoint().getNumDofs() == 0
            and body.getNumShapeNodes() == 0
            and body.getMass() <= 10.0 * _NEGLIGIBLE_MASS
        ]
        if not leaves:
            return removed
        for body in leaves:
            body.remove()
            removed += 1


def _dart_shape(shape: Shape) -> Any:
    if isinstance(shape, Box):
        return dart.dynamics.BoxShape(np.asarray(shape.size, dtype=np.float64))
    if isinstance(shape, Sphere):
        return dart.dynamics.SphereShape(float(shape.radius))
    if isinstance(shape, Cylinder):
        return dart.dynamics.CylinderShape(float(shape.radius), float(shape.length))
    raise SimulationError(f"unknown shape {type(shape).__name__} (valid: Box, Sphere, Cylinder)")
