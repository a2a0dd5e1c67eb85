"""What the controller answers at one step: the solution and a report per level."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from lqpscen.solve import QP

FloatArray = NDArray[np.float64]


class LevelReport(NamedTuple):
    """How one QP level went: ``status``, PIQP ``iterations``, ``solve_ms``
    (update + solve, wall), ``cost`` (the level's full objective, constant
    included), ``task_cost`` (its weighted task residuals only), QP sizes."""

    name: str
    status: str
    iterations: int
    solve_ms: float
    cost: float
    task_cost: float
    n: int
    n_eq: int
    n_in: int


@dataclass
class Solution:
    """The controller's answer at one state.

    ``vdot`` (nv,) rad/s² (base: m/s², rad/s²); ``tau`` (na,) N·m;
    ``contact_forces`` name → (k, 3) N, world axes, zeros for inactive contacts;
    ``contact_points`` name → (k, 3) world positions (m) of active contacts;
    ``closure_forces`` name → (3,) or (6,) (N, N·m), zeros for inactive ones;
    ``forces`` name → forces of the extra constraint terms that have force
    variables; ``generalised_forces`` (nv,) ``Σ Jᵀ f`` of all of them;
    ``levels`` per-level reports; ``qps`` the problems solved, in level order;
    ``x`` the last level's solution; ``assemble_ms`` assembly time (all levels,
    wall).
    """

    vdot: FloatArray
    tau: FloatArray
    contact_forces: dict[str, FloatArray]
    contact_points: dict[str, FloatArray]
    closure_forces: dict[str, FloatArray]
    generalised_forces: FloatArray
    levels: list[LevelReport]
    qps: list[QP]
    x: FloatArray
    assemble_ms: float
    forces: dict[str, FloatArray] = field(default_factory=dict)

    # summed once: the control loop reads them several times per step
    @cached_property
    def solve_ms(self) -> float:
        return float(sum(r.solve_ms for r in self.levels))

    @cached_property
    def iterations(self) -> int:
        return int(sum(r.iterations for r in self.levels))
