"""The scenario language as pydantic v2 models.

One document (TOML or YAML) validates into one :class:`Scenario`. The models
check structure, types, units' signs and ranges only; names of joints, frames,
bodies, tasks, contacts, objects and points are checked against the robot and
the document in :mod:`lqpscen.spec.semantic`.

Conventions: SI units (m, s, rad, kg, N, N·m); world frame z up, x forward;
angles as roll-pitch-yaw ``[r, p, y]`` (rad, applied as Rz(y)·Ry(p)·Rx(r)).
Every model forbids unknown keys, every number is finite, and types are strict
(``"1.5"`` is not a number, ``1`` is not a boolean).

Unions are discriminated so that errors are precise: tasks by their ``kind``;
references, conditions and shapes by which key they carry (see the
``_*_tag`` functions). Tags contain ``=`` so they can never collide with a key
of the document; the loader strips them from error locations.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, Self, Union

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    PrivateAttr,
    StringConstraints,
    Tag,
    create_model,
    field_validator,
    model_validator,
)

from lqpscen.spec import defaults
from lqpscen.spec.limits import (
    MAX_CONTACT_POINTS,
    MAX_CONTROL_DT,
    MAX_FACETS,
    MAX_LEVEL,
    MAX_SIMULATION_DT,
    MAX_SOLVER_ITERATIONS,
    MAX_WAYPOINTS,
    MIN_CONTROL_DT,
)
from lqpscen.spec.realism import DEFAULT_SEED, ActuationSpec, ModelErrorSpec, SensingSpec

#: Default contact damping (1/s): none, eq. 5 as the paper has it (lqpscen/constraints/
#: contacts.py). A standing scenario that is pushed sets it (scenarios/stand.toml).
CONTACT_DAMPING = 0.0

#: Largest gravity component (m/s²): a hundred times the Earth's.
MAX_GRAVITY = 1000.0

# --------------------------------------------------------------------------- basics

NAME_PATTERN = r"^[A-Za-z_][A-Za-z0-9_\-]*$"
Name = Annotated[
    str,
    StringConstraints(pattern=NAME_PATTERN),
    Field(description="identifier: letters, digits, '_' or '-', not starting with a digit"),
]
Vec3 = Annotated[list[float], Field(min_length=3, max_length=3, description="[x, y, z]")]
Vec2 = Annotated[list[float], Field(min_length=2, max_length=2, description="[x, y]")]
Profile = Literal["min_jerk", "linear"]
Ease = Literal["linear", "smoothstep", "cosine", "log"]
Axes = Annotated[
    str,
    StringConstraints(pattern=r"^x?y?z?$", min_length=1),
    Field(description="controlled axes, a subset of 'xyz' in that order (e.g. 'xy')"),
]
PointName = Annotated[
    str,
    Field(
        description="a robot frame ('l_hand'), a world object ('box'), a named point "
        "of an object ('box.left_handle'), or 'initial' (the value at activation)"
    ),
]


class SpecModel(BaseModel):
    """Base of every model of the language: strict, closed, finite numbers.

    The validators are built on first use (``defer_build``): a model nested in the
    :class:`Scenario` gets its validator inside the scenario's, which is built once when
    the language is complete (:func:`lqpscen.spec.kinds.ensure_language`), instead of
    one per model when its module is imported (``docs/performance.md``, start-up)."""

    model_config = ConfigDict(
        extra="forbid", strict=True, allow_inf_nan=False, validate_default=False, defer_build=True
    )


# --------------------------------------------------------------------------- scenario


class ScenarioInfo(SpecModel):
    """What the scenario is called and how long it lasts."""

    name: Name = Field(description="scenario name (used for run directories)")
    description: str = Field(default="", description="free text")
    duration: float = Field(gt=0, description="simulated duration (s)")


# --------------------------------------------------------------------------- robot


class Pose(SpecModel):
    """A rigid placement in the world frame."""

    position: Vec3 = Field(description="origin position in the world frame (m)")
    rpy: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0], description="roll, pitch, yaw (rad)")


class InitialBase(SpecModel):
    """Initial placement of the floating base in the world frame.

    With ``on_ground`` (the default) only x, y of ``position`` are used: the robot is
    lowered until its lowest initially active contact point touches the ground. For
    the iCub, whose root_link x axis points backwards, ``rpy = [0, 0, 3.14159]`` makes
    it face the world's +x. A fixed base is welded at ``position`` and ``rpy``."""

    position: Vec3 = Field(
        default_factory=lambda: [0.0, 0.0, 0.0], description="base origin in the world (m)"
    )
    rpy: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0], description="roll, pitch, yaw (rad)")
    on_ground: bool = Field(
        default=True, description="compute the height so that the active contacts touch the ground"
    )


class JointLimits(SpecModel):
    """Per-joint overrides of the model's limits (the iCub URDF's upper-body
    torque and velocity limits are placeholders)."""

    torque: float | None = Field(
        default=None, gt=0, description="symmetric torque bound |τ| ≤ value (N·m)"
    )
    velocity: float | None = Field(
        default=None, gt=0, description="symmetric velocity bound |q̇| ≤ value (rad/s)"
    )
    position: Vec2 | None = Field(default=None, description="[lower, upper] position limits (rad)")

    @model_validator(mode="after")
    def _ordered(self) -> JointLimits:
        if self.position is not None and self.position[0] >= self.position[1]:
            raise ValueError(
                f"position limits must be [lower, upper] with lower < upper, got {self.position}"
            )
        return self


def _posture_tag(v: Any) -> str:
    return "ref=state" if isinstance(v, str) else "ref=joints"


#: Joint positions by joint (rad), or the name of an SRDF state: a string is a state,
#: anything else must be a table (so a wrong value gets one error, the table's). The
#: tags use the reference prefix, which the loader strips from error locations.
InitialPosture = Annotated[
    Annotated[dict[str, float], Tag("ref=joints")] | Annotated[str, Tag("ref=state")],
    Discriminator(_posture_tag),
]


class RobotSpec(SpecModel):
    """The controlled robot: a built-in model or a URDF, its base and initial state."""

    # RobotModelName: the Literal of the registered robot profiles (lqpscen.spec.robots),
    # completed by lqpscen.spec.kinds.ensure_language (SpecModel defers the build)

    model: RobotModelName | None = Field(  # type: ignore[name-defined]  # noqa: F821
        default=None,
        description="built-in model (a robot profile: URDF, SRDF, realistic limits, feet; "
        "docs/robots.md); 'icub' when neither model nor urdf is given",
    )
    urdf: str | None = Field(
        default=None, description="path to a URDF, relative to the scenario file"
    )
    packages: dict[str, str] = Field(
        default_factory=dict,
        description="package:// roots: package name → its directory, relative to the "
        "scenario file (searched before ROS_PACKAGE_PATH, AMENT_PREFIX_PATH and the "
        "installed robot descriptions)",
    )
    base: Literal["floating", "fixed"] = Field(
        default="floating", description="free-flyer or fixed base"
    )
    initial_posture: InitialPosture = Field(  # type: ignore[valid-type]
        default_factory=dict,
        description="initial joint positions by joint name (rad), others 0; or the name of "
        "a state of the robot profile's SRDF (talos: 'half_sitting')",
    )
    initial_base: InitialBase = Field(
        default_factory=lambda: InitialBase(), description="initial placement of the base"
    )
    limits: dict[str, JointLimits] = Field(
        default_factory=dict, description="per-joint limit overrides by joint name"
    )

    @model_validator(mode="after")
    def _one_source(self) -> RobotSpec:
        if self.model is not None and self.urdf is not None:
            raise ValueError("give either 'model' or 'urdf', not both")
        return self

    @property
    def builtin(self) -> str | None:
        """The built-in model's name, or None when a URDF is given."""
        return None if self.urdf is not None else (self.model or "icub")


# --------------------------------------------------------------------------- controller


class JointLimitSettings(SpecModel):
    """Joint position limits with anticipation (paper eq. 3):
    ``q_min ≤ q + q̇ h + q̈ h²/2 ≤ q_max``."""

    enabled: bool = Field(
        default=defaults.JOINT_LIMITS, description="enforce joint position limits"
    )
    horizon: float = Field(
        default=defaults.JOINT_LIMIT_HORIZON, gt=0, description="anticipation horizon h (s)"
    )
    damping: Literal["critical", "paper"] = Field(
        default="paper",
        description="'critical': eq. 3 with the approach velocity's gain raised from 2/h "
        "to 2√2/h, so a joint comes to its limit critically damped, without overshoot "
        "or a braking jolt (no torque step); 'paper': eq. 3 as published (damping "
        "ratio 1/√2; a braking bound then stops the overshoot near the limit). "
        "'critical' removes reach.toml's torque step at the shoulder's limit; in the "
        "hierarchical walks, whose arms and torso ride their limits, it measured more "
        "torque steps (docs/figures/README.md, Fig. 4)",
    )
    acceleration_error_filter: float | None = Field(
        default=None,
        ge=0,
        description="time constant (s) of the estimate of how far each joint's realised "
        "acceleration fell short of the plan; given, eq. 3, eq. 4 and the braking bound "
        "act on the realised acceleration (the plan plus that estimate) instead of the "
        "plan, so that a model error the controller does not know (box_heavy's "
        "unmodelled kilogram) cannot carry a joint at speed into its limit; absent: "
        "the plan, as published (docs/simulation.md, box_heavy)",
    )


class VelocityLimitSettings(SpecModel):
    """Joint velocity limits (paper eq. 4): ``q̇_min ≤ q̇ + q̈ dt ≤ q̇_max``."""

    enabled: bool = Field(
        default=defaults.VELOCITY_LIMITS, description="enforce joint velocity limits"
    )


class Regularisation(SpecModel):
    """Weights of ``α_τ‖τ‖² + α_f‖f‖² + α_v‖v̇‖²`` in every QP (paper eq. 12; α_v:
    :class:`lqpscen.qp.ControllerSettings`)."""

    torque: float = Field(
        default=defaults.TORQUE_REGULARISATION, ge=0, description="α_τ (1/(N·m)²)"
    )
    force: float = Field(default=defaults.FORCE_REGULARISATION, ge=0, description="α_f (1/N²)")
    acceleration: float = Field(
        default=defaults.ACCELERATION_REGULARISATION,
        ge=0,
        description="α_v (s⁴/rad²) of α_v‖v̇‖²: the least curvature of every level's cost, "
        "which bounds how fast a level's solution moves with its data (1/(2α_v)) in the "
        "directions its tasks leave free",
    )


class SolverSettings(SpecModel):
    """The QP back-end; unknown settings are rejected."""

    name: Literal["piqp"] = Field(default="piqp", description="QP solver")
    backend: Literal["dense", "sparse"] = Field(
        default=defaults.SOLVER_BACKEND, description="PIQP dense or sparse"
    )
    eps_abs: float = Field(
        default=defaults.SOLVER_EPS_ABS, gt=0, description="absolute tolerance (-)"
    )
    eps_rel: float = Field(
        default=defaults.SOLVER_EPS_REL, gt=0, description="relative tolerance (-)"
    )
    max_iter: int = Field(
        default=defaults.SOLVER_MAX_ITER,
        ge=1,
        le=MAX_SOLVER_ITERATIONS,
        description="iteration limit (-)",
    )
    warm_start: bool = Field(
        default=defaults.SOLVER_WARM_START,
        description="start from the previous step's active set (an exact check; PIQP "
        "solves only when that set is no longer optimal)",
    )


class ControllerSpec(SpecModel):
    """The LQP controller (paper §3.3, §4)."""

    mode: Literal["weighted", "hierarchical"] = Field(
        default=defaults.CONTROL_MODE,
        description="'weighted': one QP, Σ αᵢδᵢ² (§4.1); 'hierarchical': one QP per level (§4.2)",
    )
    dt: float = Field(
        default=defaults.CONTROL_DT,
        ge=MIN_CONTROL_DT,
        le=MAX_CONTROL_DT,
        description="control period (s), a whole multiple of simulation.dt",
    )
    joint_limits: JointLimitSettings = Field(
        default_factory=JointLimitSettings, description="joint position limits (eq. 3)"
    )
    velocity_limits: VelocityLimitSettings = Field(
        default_factory=VelocityLimitSettings, description="joint velocity limits (eq. 4)"
    )
    regularisation: Regularisation = Field(
        default_factory=Regularisation, description="torque and force regularisation (eq. 12)"
    )
    solver: SolverSettings = Field(default_factory=SolverSettings, description="QP solver")


# --------------------------------------------------------------------------- simulation


class Ground(SpecModel):
    """A horizontal ground plane."""

    enabled: bool = Field(default=True, description="whether there is a ground")
    height: float = Field(default=0.0, description="ground height z (m)")
    friction: float = Field(default=0.8, gt=0, description="Coulomb friction coefficient (-)")


class SimulationSpec(SpecModel):
    """The physics simulation the controller drives."""

    engine: Literal["dart"] = Field(default="dart", description="simulator")
    dt: float = Field(
        default=0.001,
        gt=0,
        le=MAX_SIMULATION_DT,
        description="simulation step (s); controller.dt is a multiple. At least 1e-5 s "
        "unless LQPSCEN_MIN_SIM_DT lowers it, and scenario.duration / dt at most 2·10⁶ steps "
        "unless LQPSCEN_MAX_STEPS raises it (README)",
    )
    gravity: Vec3 = Field(
        default_factory=lambda: [0.0, 0.0, -9.81],
        description=f"gravity (m/s²), each component within ±{MAX_GRAVITY:g}",
    )

    @field_validator("gravity")
    @classmethod
    def _bounded_gravity(cls, g: list[float]) -> list[float]:
        # a gravity that large only makes the simulation diverge at the first step
        if any(abs(x) > MAX_GRAVITY for x in g):
            raise ValueError(
                f"each component of gravity must be within ±{MAX_GRAVITY:g} m/s², got {g}"
            )
        return g

    ground: Ground = Field(default_factory=Ground, description="ground plane")
    collision_detector: Literal["ode", "fcl"] = Field(
        default="ode",
        description=(
            "collision detector: 'ode' (every world shape against the robot's collision "
            "meshes and each other, docs/simulation.md) or 'fcl' (DART's default: "
            "reproduces runs made before 'ode' became the default, but a sphere passes "
            "through the robot's collision meshes)"
        ),
    )
    contact_error_allowance: float = Field(
        default=1e-4,
        ge=0,
        le=0.01,
        description="penetration (m) the simulator's contacts leave uncorrected: resting "
        "contacts then stay in the collision detector's contact set (with 0 a sole corner "
        "driven to zero depth drops out for a step and the foot tips; docs/simulation.md)",
    )
    contact_force_mixing: float = Field(
        default=5e-3,
        ge=1e-9,
        le=0.1,
        description="relative regularisation of each contact row of the simulator's LCP "
        "(DART's constraint-force mixing, -; DART's default 1e-5): loaded resting contacts "
        "sink into the contact_error_allowance layer instead of being lifted out of it by "
        "the position integration, so a stance foot keeps all its corners "
        "(docs/simulation.md)",
    )
    fall_height: float | None = Field(
        default=None,
        gt=0,
        description="the run fails when the floating base is lower than this above the "
        "ground (m); omitted: half the base's initial height",
    )
    model_error: ModelErrorSpec = Field(
        default_factory=ModelErrorSpec,
        description="how the simulated robot and objects differ from the controller's model "
        "(lqpscen.spec.realism)",
    )


# --------------------------------------------------------------------------- world


class Cylinder(SpecModel):
    """A cylinder along its local z axis."""

    radius: float = Field(gt=0, description="radius (m)")
    length: float = Field(gt=0, description="length along z (m)")


class Shape(SpecModel):
    """Exactly one of ``box``, ``sphere``, ``cylinder``."""

    box: Vec3 | None = Field(default=None, description="box side lengths [x, y, z] (m)")
    sphere: float | None = Field(default=None, gt=0, description="sphere radius (m)")
    cylinder: Cylinder | None = Field(default=None, description="cylinder")

    @model_validator(mode="after")
    def _exactly_one(self) -> Shape:
        given = [k for k in ("box", "sphere", "cylinder") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(
                "a shape is exactly one of 'box', 'sphere' or 'cylinder'"
                + (f", got {', '.join(given)}" if given else "")
            )
        if self.box is not None and min(self.box) <= 0:
            raise ValueError(f"box side lengths must be > 0 m, got {self.box}")
        return self

    @property
    def kind(self) -> str:
        """'box', 'sphere' or 'cylinder'."""
        return (
            "box" if self.box is not None else "sphere" if self.sphere is not None else "cylinder"
        )


class WorldObject(SpecModel):
    """A rigid object of the world: free (with a mass) or fixed (a table, a seat).

    Free objects have the uniform-density inertia of their shape."""

    name: Name = Field(description="object name, referred to as 'name' or 'name.point'")
    shape: Shape = Field(description="geometry (m)")
    mass: float | None = Field(default=None, gt=0, description="mass (kg); required unless fixed")
    fixed: bool = Field(default=False, description="welded to the world")
    pose: Pose = Field(description="initial pose of the object's centre (m, rad)")
    friction: float = Field(default=0.8, gt=0, description="Coulomb friction coefficient (-)")
    points: dict[str, Vec3] = Field(
        default_factory=dict,
        description="named points in the object's frame (m), e.g. handles: 'box.left_handle'",
    )

    @model_validator(mode="after")
    def _mass_or_fixed(self) -> WorldObject:
        if not self.fixed and self.mass is None:
            raise ValueError(f"object '{self.name}' needs a 'mass' (kg) or 'fixed = true'")
        return self


class World(SpecModel):
    """Objects besides the robot and the ground."""

    objects: list[WorldObject] = Field(default_factory=list, description="world objects")

    def object(self, name: str) -> WorldObject | None:
        """The object called ``name``, or None."""
        return next((o for o in self.objects if o.name == name), None)


# --------------------------------------------------------------------------- contacts


class Sole(SpecModel):
    """A rectangular sole in the body frame: ``length`` along the body's x axis, ``width``
    along its y, centred at ``offset``, in the plane normal to the body's z axis; its
    four corners are the contact points."""

    length: float = Field(gt=0, description="side along the body's x axis (m)")
    width: float = Field(gt=0, description="side along the body's y axis (m)")
    offset: Vec3 = Field(
        default_factory=lambda: [0.0, 0.0, 0.0], description="centre in the body frame (m)"
    )


class Contact(SpecModel):
    """Point contacts of a robot body with its surroundings (paper eqs. 5–6):
    each point has zero acceleration and a force in an n-facet linearised
    Coulomb cone around ``normal``."""

    body: str = Field(description="robot body (URDF link)")
    points: list[Vec3] | None = Field(
        default=None,
        min_length=1,
        max_length=MAX_CONTACT_POINTS,
        description="contact points in the body frame (m); omitted: the sole, else the "
        "robot profile's sole, else the body's collision geometry (box, sphere, cylinder, mesh)",
    )
    sole: Sole | None = Field(
        default=None, description="a rectangular sole whose corners are the contact points"
    )
    friction: float = Field(default=0.8, gt=0, description="Coulomb friction coefficient μ (-)")
    facets: int = Field(
        default=4, ge=3, le=MAX_FACETS, description="facets of the linearised friction cone (-)"
    )
    normal: Vec3 = Field(
        default_factory=lambda: [0.0, 0.0, 1.0],
        description="contact normal in the world frame (-), pointing into the robot",
    )
    active: bool = Field(default=True, description="active at t = 0")
    model: Literal["points", "wrench"] = Field(
        default="points",
        description="'points': a force per point in its pyramid (eqs. 5–6); 'wrench': one "
        "wrench in the surface's cone (≥ 3 coplanar points)",
    )
    damping: float = Field(
        default=CONTACT_DAMPING,
        ge=0,
        description="rate (1/s) at which a moving contact point is brought to rest: "
        "J v̇ + J̇ v = −damping · J v (0: eq. 5 as the paper has it)",
    )

    @model_validator(mode="after")
    def _points_or_sole(self) -> Contact:
        if self.points is not None and self.sole is not None:
            raise ValueError("give either 'points' or 'sole', not both")
        return self


# --------------------------------------------------------------------------- references


class Waypoint(SpecModel):
    """One point of a waypoint reference."""

    time: float = Field(ge=0, description="time since the reference started (s)")
    value: Any = Field(description="the reference value at that time (task units)")


_REF_TAG_BY_PREFIX = {
    "Fixed": "ref=fixed",
    "Trajectory": "ref=trajectory",
    "Waypoints": "ref=waypoints",
    "Attached": "ref=attached",
}


def _ref_tag(v: Any) -> str | None:
    # A reference is recognised by its keys, so users never write a 'type' key.
    if isinstance(v, BaseModel):
        name = type(v).__name__
        return next((t for p, t in _REF_TAG_BY_PREFIX.items() if name.startswith(p)), None)
    if not isinstance(v, dict):
        return None
    if "waypoints" in v:
        return "ref=waypoints"
    # ``start`` belongs to a trajectory only: one written without its duration is told so
    if "duration" in v or "profile" in v or "start" in v:
        return "ref=trajectory"
    if isinstance(v.get("target"), str):
        return "ref=attached"
    return "ref=fixed"


def _value_or_name_tag(v: Any) -> str:
    return "ref=name" if isinstance(v, str) else "ref=value"


def _zero3() -> list[float]:
    return [0.0, 0.0, 0.0]


#: Where an event's retarget starts a trajectory (the ``start`` of a position trajectory).
Start = Literal["measured", "reference"]


def _make_refs(
    value_type: Any, unit: str, suffix: str, attached: bool, continuable: bool = False
) -> tuple[Any, tuple[Any, ...]]:
    """Build the reference union for one value type (position, orientation, scalar, posture):
    ``Fixed<suffix>``, ``Trajectory<suffix>``, ``Waypoints<suffix>`` and, for points and
    frames, ``Attached<suffix>``; the union dispatches on the keys present. A
    ``continuable`` value type's trajectory has ``start``: where a retarget's move starts."""
    start: dict[str, Any] = {}
    if continuable:
        start["start"] = (
            Start,
            Field(
                default="measured",
                description="where an event's set_target starts the move: the task's "
                "measured value ('measured'), or the value, velocity and acceleration of the "
                "reference it replaces ('reference': the task error does not step, paper "
                "§4.3; min_jerk moves only). A task not active before the event, or at t = 0, "
                "starts from its measured value",
            ),
        )
    target_desc = f"target value ({unit})"
    fixed = create_model(
        f"Fixed{suffix}",
        __base__=SpecModel,
        __module__=__name__,
        __doc__=f"A constant target ({unit}).",
        target=(value_type, Field(description=target_desc)),
    )
    traj_target: Any = value_type
    if attached:
        traj_target = Annotated[
            Union[Annotated[value_type, Tag("ref=value")], Annotated[PointName, Tag("ref=name")]],  # noqa: UP007
            Discriminator(_value_or_name_tag),
        ]
    trajectory = create_model(
        f"Trajectory{suffix}",
        __base__=SpecModel,
        __module__=__name__,
        __doc__=f"From the value at activation to ``target`` over ``duration`` ({unit}); "
        "min_jerk: 10s³−15s⁴+6s⁵ (zero velocity and acceleration at both ends).",
        target=(
            traj_target,
            Field(description=target_desc + (", or a frame / object point" if attached else "")),
        ),
        duration=(float, Field(gt=0, description="time to reach the target (s)")),
        profile=(Profile, Field(default="min_jerk", description="time profile")),
        offset=(
            Vec3,
            Field(default_factory=_zero3, description="offset added to an attached target (m)"),
        ),
        **start,
    )
    waypoints = create_model(
        f"Waypoints{suffix}",
        __base__=SpecModel,
        __module__=__name__,
        __doc__=f"Interpolated through timed waypoints ({unit}); times count from activation.",
        waypoints=(
            list[Waypoint],
            Field(
                min_length=1, max_length=MAX_WAYPOINTS, description="waypoints, times increasing"
            ),
        ),
        profile=(Profile, Field(default="min_jerk", description="interpolation between waypoints")),
    )
    members: list[Any] = [
        Annotated[fixed, Tag("ref=fixed")],
        Annotated[trajectory, Tag("ref=trajectory")],
        Annotated[waypoints, Tag("ref=waypoints")],
    ]
    classes: tuple[Any, ...] = (fixed, trajectory, waypoints)
    if attached:
        att = create_model(
            f"Attached{suffix}",
            __base__=SpecModel,
            __module__=__name__,
            __doc__="Follows a robot frame or an object point, plus an offset in world axes (m).",
            target=(PointName, Field(description="frame, object or object point")),
            offset=(Vec3, Field(default_factory=_zero3, description="offset, world axes (m)")),
        )
        members.append(Annotated[att, Tag("ref=attached")])
        classes = (*classes, att)
    union = Annotated[Union[tuple(members)], Discriminator(_ref_tag)]  # type: ignore[valid-type]  # noqa: UP007
    return union, classes


PositionRef, _POS = _make_refs(Vec3, "m", "Position", attached=True, continuable=True)
OrientationRef, _ORI = _make_refs(Vec3, "roll-pitch-yaw, rad", "Orientation", attached=True)
JointRef, _JOINT = _make_refs(float, "rad", "Joint", attached=False)
PostureRef, _POSTURE = _make_refs(dict[str, float], "rad by joint name", "Posture", attached=False)
ScalarRef, _SCALAR = _make_refs(float, "the task's unit", "Scalar", attached=False)
(FixedPosition, TrajectoryPosition, WaypointsPosition, AttachedPosition) = _POS
(FixedOrientation, TrajectoryOrientation, WaypointsOrientation, AttachedOrientation) = _ORI
(FixedJoint, TrajectoryJoint, WaypointsJoint) = _JOINT
(FixedPosture, TrajectoryPosture, WaypointsPosture) = _POSTURE
(FixedScalar, TrajectoryScalar, WaypointsScalar) = _SCALAR

# --------------------------------------------------------------------------- tasks

#: The reference union of each value kind a task target may have
#: (:data:`lqpscen.spec.kinds.VALUE_KINDS`).
REFERENCE_UNIONS: dict[str, Any] = {
    "position": PositionRef,
    "orientation": OrientationRef,
    "joint": JointRef,
    "posture": PostureRef,
    "scalar": ScalarRef,
}


class TaskSpec(SpecModel):
    """Common to every task kind: the task controller of paper eq. 11,
    ``v̇des = v̇ref + Kp·err_p + Kd·err_d``, and the cost ``weight·‖v̇des − (J q̈ + J̇ q̇)‖²``.

    Each kind derives its language model from this class, adding its ``kind`` literal
    and its own keys, in its own module (:mod:`lqpscen.spec.kinds`)."""

    kind: str = Field(description="task kind")
    level: int = Field(
        default=0,
        ge=0,
        le=MAX_LEVEL,
        description="priority level, 0 = highest (hierarchical mode)",
    )
    weight: float = Field(default=1.0, ge=0, description="weight αᵢ within its level (-)")
    stiffness: float = Field(default=10.0, ge=0, description="Kp (1/s²)")
    damping: float | None = Field(
        default=None, ge=0, description="Kd (1/s); omitted: critical damping 2·√Kp"
    )
    active: bool = Field(default=True, description="active at t = 0")


class ConstraintSpec(SpecModel):
    """Common to every constraint kind of the ``[constraints]`` table: it holds in every
    QP (every level) while the run lasts. Each kind derives its model from this class
    in its own module (:class:`lqpscen.spec.kinds.ConstraintKind`)."""

    kind: str = Field(description="constraint kind")


# --------------------------------------------------------------------------- conditions


class DistanceCondition(SpecModel):
    """True while the distance between two points is below (or above) a threshold (m)."""

    distance: Annotated[list[PointName], Field(min_length=2, max_length=2)] = Field(
        description="two points: robot frames, objects or object points"
    )
    below: float | None = Field(default=None, gt=0, description="threshold (m)")
    above: float | None = Field(default=None, ge=0, description="threshold (m)")

    @model_validator(mode="after")
    def _one_bound(self) -> Self:
        if (self.below is None) == (self.above is None):
            raise ValueError("give exactly one of 'below' or 'above'")
        return self


class TaskErrorCondition(SpecModel):
    """True while a task's error norm is below a threshold (task units: m, rad)."""

    task_error: str = Field(description="task name")
    below: float = Field(gt=0, description="threshold (m or rad)")


class ContactForceCondition(SpecModel):
    """True while a contact's total normal force is above (or below) a threshold (N)."""

    contact_force: str = Field(description="contact name")
    above: float | None = Field(default=None, ge=0, description="threshold (N)")
    below: float | None = Field(default=None, gt=0, description="threshold (N)")

    @model_validator(mode="after")
    def _one_bound(self) -> Self:
        if (self.below is None) == (self.above is None):
            raise ValueError("give exactly one of 'below' or 'above'")
        return self


class AfterCondition(SpecModel):
    """True from a time on (s); combine with ``all`` to gate a condition."""

    after: float = Field(ge=0, description="time (s)")


class AllCondition(SpecModel):
    """True while every sub-condition is."""

    all: list[Condition] = Field(min_length=1, description="sub-conditions")


class AnyCondition(SpecModel):
    """True while at least one sub-condition is."""

    any: list[Condition] = Field(min_length=1, description="sub-conditions")


CONDITION_KEYS: tuple[str, ...] = ("distance", "task_error", "contact_force", "after", "all", "any")


def _cond_tag(v: Any) -> str | None:
    if isinstance(v, BaseModel):
        v = v.model_dump()
    if not isinstance(v, dict):
        return None
    for key in CONDITION_KEYS:
        if key in v:
            return f"cond={key}"
    return None


Condition = Annotated[
    Annotated[DistanceCondition, Tag("cond=distance")]
    | Annotated[TaskErrorCondition, Tag("cond=task_error")]
    | Annotated[ContactForceCondition, Tag("cond=contact_force")]
    | Annotated[AfterCondition, Tag("cond=after")]
    | Annotated[AllCondition, Tag("cond=all")]
    | Annotated[AnyCondition, Tag("cond=any")],
    Discriminator(_cond_tag),
]


AllCondition.model_rebuild()
AnyCondition.model_rebuild()

# --------------------------------------------------------------------------- actions


class Ramp(SpecModel):
    """Slide a scalar from its current value to ``to`` over ``over`` seconds (§4.3);
    ``over = 0`` is a step change."""

    to: float = Field(ge=0, description="final value (task units: weight -, stiffness 1/s²)")
    over: float = Field(default=0.0, ge=0, description="transition duration (s)")
    ease: Ease = Field(default="smoothstep", description="easing ('log' needs positive values)")


class Switch(SpecModel):
    """Activate or deactivate a task or a contact, optionally progressively: a task's
    weight (a contact's force-regularisation weight) is ramped over ``over`` seconds."""

    name: str = Field(description="task or contact name")
    over: float = Field(default=0.0, ge=0, description="transition duration (s)")
    ease: Ease = Field(default="smoothstep", description="easing")


def _switch_tag(v: Any) -> str:
    return "switch=name" if isinstance(v, str) else "switch=ramp"


SwitchItem = Annotated[
    Annotated[str, Tag("switch=name")] | Annotated[Switch, Tag("switch=ramp")],
    Discriminator(_switch_tag),
]


TargetChange = Annotated[
    dict[str, Any],
    Field(
        description="new references by target field of the task's kind (e.g. 'position', "
        "'orientation'), in the same forms as in the task: fixed, attached, trajectory, "
        "waypoints; checked against the kind"
    ),
]


class Grasp(SpecModel):
    """Close a kinematic loop between a hand frame and an object point (paper eq. 8);
    the simulator welds or pins them together."""

    hand: str = Field(description="robot frame that holds")
    point: PointName = Field(description="object point that is held ('box.left_handle')")
    joint: Literal["ball", "weld"] = Field(
        default="ball", description="'ball': 3 position rows (eq. 8); 'weld': 6 rows"
    )


class Push(SpecModel):
    """An external wrench on a robot body for a while: a push the controller does not
    know of. The force ``force`` (N) acts at ``point`` (m, in the body's frame) and the
    torque ``torque`` (N·m) about it, both expressed in ``frame`` ('world' axes, or the
    body's own axes, turning with it), scaled by the profile over ``duration`` (s):
    'constant' (impulse ``force · duration``, N·s) or 'half_sine' (``sin(π s)``,
    s = elapsed / duration: the peak is ``force``, the impulse ``2/π · force · duration``).
    The simulator applies it at every integration step from the control step the event
    fires on; the trace records it as ``push/<name>/*``."""

    name: Name | None = Field(
        default=None,
        description="label of the push (trace columns push/<name>/*); default: the event's "
        "label, with '_<index>' when the event holds several pushes",
    )
    body: str = Field(description="robot frame (a link or any frame attached to one) pushed")
    force: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0], description="force (N)")
    torque: Vec3 = Field(
        default_factory=lambda: [0.0, 0.0, 0.0], description="torque about the point (N·m)"
    )
    point: Vec3 = Field(
        default_factory=lambda: [0.0, 0.0, 0.0],
        description="application point in the body's frame (m); default: its origin",
    )
    frame: Literal["world", "body"] = Field(
        default="world", description="axes of force and torque: 'world' or the body's own"
    )
    duration: float = Field(gt=0, description="how long the wrench acts (s)")
    profile: Literal["constant", "half_sine"] = Field(
        default="constant", description="time profile of the wrench over its duration"
    )

    @model_validator(mode="after")
    def _some_wrench(self) -> Push:
        if not any(self.force) and not any(self.torque):
            raise ValueError("a push needs a non-zero 'force' (N) or 'torque' (N·m)")
        return self


class Event(SpecModel):
    """A trigger (``at`` a time, or ``when`` a condition first holds) and the actions it
    applies, once. Actions apply in this order: release, grasp, deactivate, activate,
    set_level, set_weight, set_stiffness, set_target, push."""

    name: Name | None = Field(default=None, description="label shown in the trace and summary")
    at: float | None = Field(default=None, ge=0, description="firing time (s)")
    when: Condition | None = Field(default=None, description="firing condition")  # type: ignore[valid-type]
    release: list[str] | None = Field(default=None, description="objects to let go of")
    grasp: list[Grasp] | None = Field(default=None, description="closures to add")
    deactivate: list[SwitchItem] | None = Field(
        default=None, description="tasks or contacts to deactivate"
    )  # type: ignore[valid-type]
    activate: list[SwitchItem] | None = Field(
        default=None, description="tasks or contacts to activate"
    )  # type: ignore[valid-type]
    set_level: dict[str, Annotated[int, Field(ge=0, le=MAX_LEVEL)]] | None = Field(
        default=None, description="new priority level by task"
    )
    set_weight: dict[str, Ramp] | None = Field(default=None, description="weight ramps by task")
    set_stiffness: dict[str, Ramp] | None = Field(
        default=None, description="stiffness ramps by task"
    )
    set_target: dict[str, TargetChange] | None = Field(
        default=None, description="new references by task"
    )
    push: list[Push] | None = Field(
        default=None, description="external wrenches on robot bodies, from this event on"
    )

    @model_validator(mode="after")
    def _trigger_and_action(self) -> Event:
        if (self.at is None) == (self.when is None):
            raise ValueError("an event needs exactly one trigger: 'at' (s) or 'when' (a condition)")
        if not any(getattr(self, k) for k in ACTION_KEYS):
            raise ValueError(f"an event needs at least one action: {', '.join(ACTION_KEYS)}")
        return self


ACTION_KEYS: tuple[str, ...] = (
    "release",
    "grasp",
    "deactivate",
    "activate",
    "set_level",
    "set_weight",
    "set_stiffness",
    "set_target",
    "push",
)

# --------------------------------------------------------------------------- root


class SourceInfo(BaseModel):
    """Where a scenario came from (kept for provenance in traces)."""

    path: str
    text: str
    format: Literal["toml", "yaml"]


class Scenario(SpecModel):
    """A whole scenario: robot, controller, simulation, world, contacts, tasks, events.

    The model is completed once every task kind is registered
    (:func:`lqpscen.spec.kinds.ensure_language`; the loader calls it)."""

    scenario: ScenarioInfo
    robot: RobotSpec = Field(default_factory=RobotSpec)  # type: ignore[arg-type]
    controller: ControllerSpec = Field(default_factory=ControllerSpec)  # type: ignore[arg-type]
    simulation: SimulationSpec = Field(default_factory=SimulationSpec)  # type: ignore[arg-type]
    world: World = Field(default_factory=World)  # type: ignore[arg-type]
    contacts: dict[Name, Contact] = Field(default_factory=dict, description="contacts by name")
    # the union of the registered kinds' specs, completed by lqpscen.spec.kinds.ensure_language
    tasks: dict[Name, TaskSpecUnion] = Field(  # type: ignore[name-defined]  # noqa: F821
        default_factory=dict, description="tasks by name"
    )
    # the union of the registered constraint kinds, completed like the tasks'
    constraints: dict[Name, ConstraintSpecUnion] = Field(  # type: ignore[name-defined]  # noqa: F821
        default_factory=dict, description="extra constraints of every QP by name"
    )
    events: list[Event] = Field(default_factory=list, description="events, in any order")
    seed: int = Field(
        default=DEFAULT_SEED, ge=0, description="seed of every random draw (noise) of the run"
    )
    sensing: SensingSpec = Field(
        default_factory=SensingSpec, description="noise, bias and delay of the measured state"
    )
    actuation: ActuationSpec = Field(
        default_factory=ActuationSpec, description="how the command becomes joint torques"
    )

    _source: SourceInfo | None = PrivateAttr(None)
    # The parsed document (data + positions), kept so semantic checks can locate errors.
    _document: Any = PrivateAttr(None)

    @property
    def source(self) -> SourceInfo | None:
        """The file path, raw text and format this scenario was loaded from."""
        return self._source
