"""The QP back-end: the problem as a value (:class:`QP`), its settings, and the
PIQP solver that raises :class:`~lqpscen.errors.SolverError` on any failure."""

from lqpscen.solve.piqp_solver import Result, Solver, status_name
from lqpscen.solve.problem import QP
from lqpscen.solve.settings import BACKENDS, SolverSettings

__all__ = ["BACKENDS", "QP", "Result", "Solver", "SolverSettings", "status_name"]
