"""QP assembly: the weighted (eq. 12) and hierarchical (§4.2) LQP controller.

:mod:`.controller` the controller; :mod:`.layout` the QP's layout from the
constraint terms; :mod:`.assembly` a level's cost and the weighted QP;
:mod:`.cascade` the strict hierarchy; :mod:`.settings` and :mod:`.solution`
its input settings and its answer.
"""

from lqpscen.qp.controller import Controller
from lqpscen.qp.settings import MODES, ControllerSettings
from lqpscen.qp.solution import LevelReport, Solution

__all__ = ["MODES", "Controller", "ControllerSettings", "LevelReport", "Solution"]
