"""The language of an imperfect world: model error, sensing and actuation.

Three sections describe how the simulated robot differs from the ideal one the
controller assumes (docs/robustness.md):

- ``[simulation.model_error]`` (:class:`ModelErrorSpec`): the simulated robot and
  objects differ from the controller's Pinocchio model — per-body payloads and CoM
  offsets, a global mass scale, the true ground and object frictions, joint viscous
  and Coulomb friction, an object's true mass. Applied to the simulator
  only; the controller never sees it.
- ``[sensing]`` (:class:`SensingSpec`): what the controller reads instead of the true
  state — Gaussian noise (standard deviation per quantity), a constant bias and a delay
  in control steps.
- ``[actuation]`` (:class:`ActuationSpec`): how the controller's command becomes joint
  torques in the simulator — ``torque`` (ideal by default; optionally delayed, low-pass
  filtered and noisy) or ``position`` (PD servos tracking the desired state integrated
  from the QP's accelerations).

Every random draw is seeded by the scenario's top-level ``seed``. The models check
structure, signs and ranges; names (bodies, joints, objects) and the gains a position
mode needs are checked against the robot in :mod:`lqpscen.spec.semantic`.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

#: The seed of every random draw when a scenario sets none (``seed``).
DEFAULT_SEED = 0


class _Strict(BaseModel):
    """Same configuration as :class:`lqpscen.spec.models.SpecModel` (strict, closed,
    finite numbers); repeated here because that module imports this one."""

    model_config = ConfigDict(
        extra="forbid", strict=True, allow_inf_nan=False, validate_default=False, defer_build=True
    )


Vec3 = list[float]


# --------------------------------------------------------------------------- model error


class BodyError(_Strict):
    """How one simulated body differs from the model: a payload and a CoM offset.

    The body's mass becomes ``m + added_mass`` and its centre of mass moves by
    ``com_offset`` (body frame); its rotational inertia about the CoM is scaled by the
    mass ratio (a uniformly denser body)."""

    added_mass: float = Field(default=0.0, ge=0, description="payload added to the body (kg)")
    com_offset: Vec3 = Field(
        default_factory=lambda: [0.0, 0.0, 0.0],
        min_length=3,
        max_length=3,
        description="shift of the body's centre of mass, in the body frame (m)",
    )


class JointFriction(_Strict):
    """Joint friction the controller does not model: ``τ_friction = −b q̇ − τ_c sign(q̇)``
    (DART's joint damping and its Coulomb friction constraint, which also holds a joint
    at rest below τ_c). Armature (rotor inertia) is not offered: dartpy 6.20 exposes
    no armature of a joint."""

    viscous: float = Field(default=0.0, ge=0, description="viscous friction b (N·m·s/rad)")
    coulomb: float = Field(default=0.0, ge=0, description="Coulomb friction τ_c (N·m)")


class ObjectError(_Strict):
    """A world object's true properties, where they differ from the scenario's belief."""

    mass: float | None = Field(default=None, gt=0, description="true mass (kg)")
    friction: float | None = Field(
        default=None, gt=0, description="true Coulomb friction coefficient (-)"
    )


class ModelErrorSpec(_Strict):
    """What the simulated world has that the controller's model has not."""

    mass_scale: float = Field(
        default=1.0, gt=0, description="every simulated robot body's mass and inertia × this (-)"
    )
    bodies: dict[str, BodyError] = Field(
        default_factory=dict, description="payload and CoM offset by robot body (URDF link)"
    )
    ground_friction: float | None = Field(
        default=None,
        gt=0,
        description="the simulated ground's friction coefficient (-); omitted: "
        "simulation.ground.friction",
    )
    joint_friction: JointFriction | None = Field(
        default=None, description="viscous and Coulomb friction of every actuated joint"
    )
    joints: dict[str, JointFriction] = Field(
        default_factory=dict,
        description="viscous and Coulomb friction by actuated joint (replaces joint_friction there)",
    )
    objects: dict[str, ObjectError] = Field(
        default_factory=dict, description="true mass and friction by world object"
    )

    @property
    def is_empty(self) -> bool:
        """True when the simulated world is the controller's model."""
        return self == ModelErrorSpec()


# --------------------------------------------------------------------------- sensing


class SensedNoise(_Strict):
    """Standard deviation of the zero-mean Gaussian noise on each measured quantity;
    the base's orientation noise is a rotation vector of that standard deviation per
    axis, applied in the base frame."""

    joint_position: float = Field(default=0.0, ge=0, description="std of q (rad)")
    joint_velocity: float = Field(default=0.0, ge=0, description="std of q̇ (rad/s)")
    base_position: float = Field(default=0.0, ge=0, description="std per axis (m)")
    base_orientation: float = Field(default=0.0, ge=0, description="std per axis (rad)")
    base_linear_velocity: float = Field(default=0.0, ge=0, description="std per axis (m/s)")
    base_angular_velocity: float = Field(default=0.0, ge=0, description="std per axis (rad/s)")


class SensedBias(_Strict):
    """A constant offset added to each measured quantity (every joint, every axis)."""

    joint_position: float = Field(default=0.0, description="added to every q (rad)")
    joint_velocity: float = Field(default=0.0, description="added to every q̇ (rad/s)")
    base_position: Vec3 = Field(
        default_factory=lambda: [0.0, 0.0, 0.0],
        min_length=3,
        max_length=3,
        description="added to the base position, world axes (m)",
    )
    joints: dict[str, float] = Field(
        default_factory=dict, description="added to q by joint, on top of joint_position (rad)"
    )


class SensingSpec(_Strict):
    """What the controller reads: the true state, delayed, biased and noisy.

    At control step k the controller sees ``x̃_k = x_{k−d} + b + n_k`` with
    ``n_k ~ N(0, σ²)`` drawn per quantity and step; before step d it sees the initial
    state (plus bias and noise)."""

    noise: SensedNoise = Field(default_factory=SensedNoise, description="noise std")
    bias: SensedBias = Field(default_factory=SensedBias, description="constant offsets")
    delay: int = Field(default=0, ge=0, description="delay d of the measurements (control steps)")


# --------------------------------------------------------------------------- actuation


class Gains(_Strict):
    """Gains of one joint's position servo ``τ = kp (q_des − q) + kd (q̇_des − q̇)``."""

    kp: float = Field(gt=0, description="stiffness (N·m/rad)")
    kd: float = Field(ge=0, description="damping (N·m·s/rad)")


class ActuationSpec(_Strict):
    """How the controller's command reaches the simulated joints (docs/robustness.md).

    ``torque``: the QP's τ, delayed by ``delay`` control steps, through a first-order
    low-pass of cut-off ``bandwidth``, plus Gaussian noise of std ``noise``.
    ``position``: PD servos in the simulator track ``q_des``, ``q̇_des`` integrated from
    the QP's joint accelerations; the delay, bandwidth and noise apply to their torques
    likewise. Every mode saturates the applied torque at the robot's limits."""

    mode: Literal["torque", "position"] = Field(
        default="torque", description="'torque' (ideal by default) or 'position' servos"
    )
    delay: int = Field(default=0, ge=0, description="delay of the command (control steps)")
    bandwidth: float | None = Field(
        default=None, gt=0, description="first-order torque bandwidth (Hz); omitted: ideal"
    )
    noise: float = Field(default=0.0, ge=0, description="std of the torque noise (N·m)")
    kp: float | None = Field(
        default=None, gt=0, description="position mode: stiffness of every joint (N·m/rad)"
    )
    kd: float | None = Field(
        default=None, ge=0, description="position mode: damping of every joint (N·m·s/rad)"
    )
    gains: dict[str, Gains] = Field(
        default_factory=dict, description="position mode: gains by joint (replace kp, kd there)"
    )
    feedback: Literal["open_loop", "measured"] = Field(
        default="open_loop",
        description="position mode: the state the controller reads — 'open_loop' (its own "
        "desired state, integrated from its accelerations, base included: how "
        "position-controlled humanoids run whole-body QPs; nothing is measured) or "
        "'measured' (the sensed state; docs/robustness.md: stable with feedforward only)",
    )
    feedforward: bool = Field(
        default=False,
        description="position mode: add the QP's torques to the servos' (default: pure PD, "
        "as position-controlled robots are driven)",
    )

    @property
    def is_ideal(self) -> bool:
        """True for today's ideal torque actuation (the torques applied as solved)."""
        return (
            self.mode == "torque"
            and self.delay == 0
            and self.bandwidth is None
            and (self.noise == 0.0)
        )
