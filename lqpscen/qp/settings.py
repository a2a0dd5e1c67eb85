"""The controller's settings; the defaults the scenario language also has come
from :mod:`lqpscen.spec.defaults`, so both agree by construction."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from lqpscen.errors import CompileError, unknown_name
from lqpscen.solve import SolverSettings
from lqpscen.spec import defaults

MODES: tuple[str, ...] = ("weighted", "hierarchical")


@dataclass(frozen=True)
class ControllerSettings:
    """``mode`` weighted | hierarchical; ``dt`` control period (s); ``horizon``
    h of eq. 3 (s); ``joint_limits`` / ``velocity_limits`` / ``torque_limits``
    switch eqs. 3 / 4 / 2; ``torque_regularisation`` ατ (1/(N·m)² in units of
    the task costs) and ``force_regularisation`` αf (1/N²);
    ``acceleration_regularisation`` αv (s⁴/rad²) adds αv‖v̇‖²: ατ‖τ‖² alone
    barely sees the accelerations of light distal joints (‖S M v̇‖ with inertias
    of 10⁻³ kg·m²), which leaves the Hessian with eigenvalues near 10⁻¹⁰ in
    levels without a posture task and costs PIQP many iterations; a tiny αv
    bounds them away from zero without changing what the tasks achieve. It also
    bounds how fast a level's solution moves with its data: the solution of a
    strictly convex QP is Lipschitz in its linear term c with constant
    1/λ_min(P) ≤ 1/(2αv), so where a level's tasks leave joints free the default
    lets one control step's change of c move them by up to 5·10⁵ Δc, and as
    joint-limit bounds (eq. 3) enter and leave the active set the torques step by
    several N·m in one control step (docs/simulation.md, "balance_momentum");
    the scenario's ``controller.regularisation.acceleration`` sets it.
    ``braking_time`` (s): the joints' braking deceleration for the viability
    bound that keeps eq. 3 from overshooting is ``v_max / braking_time``
    (default: the horizon h; see
    :class:`~lqpscen.constraints.joint_limits.JointPositionLimits`).
    ``joint_limit_damping``: ``"critical"`` (eq. 3 with the approach critically
    damped) or ``"paper"`` (eq. 3 as published), same class.
    ``acceleration_error_filter`` (s): with a time constant (≥ 0), eqs. 3–4 bound the
    realised acceleration, the plan plus the low-passed acceleration error of the last
    steps (:class:`~lqpscen.constraints.joint_limits.AccelerationError`); None: the
    planned one, as published.
    ``solver`` the PIQP settings, shared by every level.

    The defaults of mode, dt, h, the switches of eqs. 3–4 and ατ, αf are the
    scenario language's (:mod:`lqpscen.spec.defaults`)."""

    mode: Literal["weighted", "hierarchical"] = defaults.CONTROL_MODE
    dt: float = defaults.CONTROL_DT
    horizon: float = defaults.JOINT_LIMIT_HORIZON
    joint_limits: bool = defaults.JOINT_LIMITS
    velocity_limits: bool = defaults.VELOCITY_LIMITS
    torque_limits: bool = True
    torque_regularisation: float = defaults.TORQUE_REGULARISATION
    force_regularisation: float = defaults.FORCE_REGULARISATION
    acceleration_regularisation: float = defaults.ACCELERATION_REGULARISATION
    braking_time: float | None = None
    joint_limit_damping: str = "paper"
    acceleration_error_filter: float | None = None
    solver: SolverSettings = field(default_factory=SolverSettings)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise CompileError(
                f"{unknown_name('controller mode', str(self.mode), MODES)}; "
                f"valid modes: {', '.join(MODES)}"
            )
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise CompileError(f"control period dt must be positive, got {self.dt!r} s")
        for key in (
            "torque_regularisation",
            "force_regularisation",
            "acceleration_regularisation",
        ):
            value = getattr(self, key)
            if not (np.isfinite(value) and value >= 0):
                raise CompileError(f"{key} must be a finite number ≥ 0, got {value!r}")
