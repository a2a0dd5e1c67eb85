"""QP assembly: the weighted (eq. 12) and hierarchical (§4.2) LQP controller."""

from lqpscen.qp.controller import (
    MODES,
    Controller,
    ControllerSettings,
    LevelReport,
    Solution,
)

__all__ = ["MODES", "Controller", "ControllerSettings", "LevelReport", "Solution"]
