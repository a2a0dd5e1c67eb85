"""Walking: footstep plans, ZMP reference, ZMP preview control, swing feet, support —
and the ``walk`` task kind, the behaviour that wires them in
(:mod:`lqpscen.walk.behaviour`): the CoM task's desired acceleration comes from
:class:`PreviewController` each step, swing feet become frame tasks tracking
:class:`SwingTrajectory` references, and contacts switch on the plan's timeline
(:meth:`FootstepPlan.contact_switches`, :meth:`FootstepPlan.load_share`).

The planning modules are pure numpy/scipy.
"""

from lqpscen.walk.footsteps import (
    ContactSwitch,
    Footstep,
    FootstepPlan,
    Phase,
    SwingPhase,
    zmp_reference,
)
from lqpscen.walk.pose import FEET, Foot, FootPose, other_foot
from lqpscen.walk.preview import (
    CartTableModel,
    CartTableState,
    PreviewController,
    PreviewGains,
    PreviewStep,
    PreviewTracker,
    preview_gains,
)
from lqpscen.walk.support import (
    Footprint,
    convex_hull,
    signed_distance,
    zmp_from_point_forces,
    zmp_from_wrench,
)
from lqpscen.walk.swing import SwingSample, SwingTrajectory

__all__ = [
    "FEET",
    "CartTableModel",
    "CartTableState",
    "ContactSwitch",
    "Foot",
    "FootPose",
    "Footprint",
    "Footstep",
    "FootstepPlan",
    "Phase",
    "PreviewController",
    "PreviewGains",
    "PreviewStep",
    "PreviewTracker",
    "SwingPhase",
    "SwingSample",
    "SwingTrajectory",
    "convex_hull",
    "other_foot",
    "preview_gains",
    "signed_distance",
    "zmp_from_point_forces",
    "zmp_from_wrench",
    "zmp_reference",
]

# the walk kind registers itself (lqpscen.spec.kinds) when imported
from lqpscen.walk import behaviour as behaviour  # noqa: E402
