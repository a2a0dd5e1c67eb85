"""Solver settings: a small dataclass, built from a mapping that may only name
known settings (unknown names are rejected with the valid ones listed). The
defaults the language also has are defined once, in :mod:`lqpscen.spec.defaults`."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from typing import Any, Literal

from lqpscen.errors import CompileError, unknown_name
from lqpscen.spec import defaults

Backend = Literal["dense", "sparse"]
BACKENDS: tuple[str, ...] = ("dense", "sparse")


@dataclass(frozen=True)
class SolverSettings:
    """Settings of the PIQP back-end.

    ``backend``: ``"dense"`` (Cholesky of the reduced KKT matrix; best for the
    whole-body QPs of ~60 variables, whose Hessian is dense through M) or
    ``"sparse"`` (sparse LDLᵀ). ``eps_abs``/``eps_rel``: absolute and relative
    residual tolerances (dimensionless, in the problem's own units).
    ``max_iter``: interior-point iterations before ``max_iter_reached``.
    ``preconditioner_iter``: Ruiz equilibration passes; ``preconditioner_reuse``:
    keep the equilibration of the first problem across in-place updates (the
    structure of consecutive control steps barely changes, so this is safe and
    saves time). ``check_duality_gap``: also require a small duality gap.
    ``screening``: first solve the problem as an equality-constrained QP with
    the constraints active at the previous solution held as equalities (one
    linear KKT solve), then with none; when that point satisfies the KKT
    conditions of the full QP (feasible, multipliers of the right sign, within
    ``eps_abs``) it is the optimum and PIQP is skipped; otherwise PIQP solves
    the problem. Exact, and much faster whenever the active set does not change
    between control steps (see :mod:`lqpscen.solve.piqp_solver`).
    ``iterative_refinement``: refine every KKT solve (PIQP's
    ``iterative_refinement_always_enabled``). Measured: without it the sparse
    back-end stalls at ``max_iter_reached`` on some cascade levels (Hessian
    condition number ~10⁶) that the dense one solves; with it both solve them.
    """

    backend: Backend = defaults.SOLVER_BACKEND
    eps_abs: float = defaults.SOLVER_EPS_ABS
    eps_rel: float = defaults.SOLVER_EPS_REL
    max_iter: int = defaults.SOLVER_MAX_ITER
    preconditioner_iter: int = 10
    preconditioner_reuse: bool = False
    check_duality_gap: bool = True
    verbose: bool = False
    screening: bool = defaults.SOLVER_WARM_START
    iterative_refinement: bool = True

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> SolverSettings:
        """Settings from a mapping (e.g. the scenario's ``controller.solver``
        table without its ``name``); unknown keys raise :class:`CompileError`."""
        return cls().updated(**dict(values))

    def updated(self, **values: Any) -> SolverSettings:
        """A copy with some settings changed; unknown names and bad values raise
        :class:`CompileError` naming the valid choices."""
        known = self.names()
        for key in values:
            if key not in known:
                raise CompileError(
                    f"{unknown_name('solver setting', key, known)}; "
                    f"valid settings: {', '.join(known)}"
                )
        return replace(self, **values)

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise CompileError(
                f"{unknown_name('solver backend', str(self.backend), BACKENDS)}; "
                f"valid backends: {', '.join(BACKENDS)}"
            )
        for key in ("eps_abs", "eps_rel"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
                raise CompileError(
                    f"solver setting '{key}' must be a positive number, got {value!r}"
                )
        for key in ("max_iter", "preconditioner_iter"):
            value = getattr(self, key)
            if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                raise CompileError(
                    f"solver setting '{key}' must be a non-negative integer, got {value!r}"
                )
        for key in (
            "preconditioner_reuse",
            "check_duality_gap",
            "verbose",
            "screening",
            "iterative_refinement",
        ):
            if not isinstance(getattr(self, key), bool):
                raise CompileError(
                    f"solver setting '{key}' must be true or false, got {getattr(self, key)!r}"
                )
