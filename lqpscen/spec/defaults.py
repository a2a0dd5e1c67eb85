"""Defaults of the controller, defined once.

The language's ``[controller]`` table (:class:`lqpscen.spec.models.ControllerSpec`)
and the library's settings (``lqpscen.qp.ControllerSettings``,
``lqpscen.solve.SolverSettings``) both read them, so a scenario that leaves a
key out and a program that builds the controller directly get the same
controller.
"""

from __future__ import annotations

from typing import Final, Literal

#: 'hierarchical': one QP per level, strict priorities (paper §4.2); 'weighted': one QP (§4.1)
CONTROL_MODE: Final[Literal["weighted", "hierarchical"]] = "hierarchical"
#: control period (s)
CONTROL_DT: Final = 0.002
#: joint position limits (eq. 3) enforced, and their anticipation horizon h (s)
JOINT_LIMITS: Final = True
JOINT_LIMIT_HORIZON: Final = 0.15
#: joint velocity limits (eq. 4) enforced
VELOCITY_LIMITS: Final = True
#: α_τ of α_τ‖τ‖² (1/(N·m)²) and α_f of α_f‖f‖² (1/N²), in every QP (eq. 12)
TORQUE_REGULARISATION: Final = 1e-4
FORCE_REGULARISATION: Final = 1e-5
#: α_v of α_v‖v̇‖² (s⁴/rad²), in every QP: the least curvature of a level's cost
ACCELERATION_REGULARISATION: Final = 1e-6

#: the QP solver (PIQP): back-end, tolerances, iteration limit, active-set warm start
SOLVER_BACKEND: Final[Literal["dense", "sparse"]] = "dense"
SOLVER_EPS_ABS: Final = 1e-8
SOLVER_EPS_REL: Final = 1e-9
SOLVER_MAX_ITER: Final = 250
SOLVER_WARM_START: Final = True
