"""A rerun recording (``.rrd``) of a run, derived from its trace only, written headless.

Entity tree (``sim_time`` timeline, seconds)::

    world/robot/<link>                Transform3D per step (world pose of the link's body
                                      frame, from forward kinematics of q/* and base/*)
    world/robot/<link>/visual_<i>     static: visual origin and mesh scale, Asset3D (mesh)
                                      or a primitive (box, cylinder, sphere)
    world/objects/<name>              Transform3D per step; static shape from metadata
    world/frames/<frame>              Points3D per step (frames the tasks control)
    world/com, world/zmp              Points3D per step (ZMP drawn on the ground)
    world/support_polygon             LineStrips3D per step: convex hull of active contact points
    world/contacts/<name>/points      Points3D per step (active contacts only)
    world/contacts/<name>/sim_force   Arrows3D per step at the points' centroid
    world/contacts/<name>/qp_force    (:func:`force_scale` m per N: the robot's weight,
                                      from the ``robot_mass`` metadata, is
                                      :data:`WEIGHT_ARROW` m long)
    world/closures/<name>             Arrows3D per step: closure force at the frame named
                                      by the ``closures`` metadata (JSON ``{closure: frame}``)
    world/pushes/<name>               Arrows3D while a push acts: its force, ending at its point
    plots/tau/<joint>                 Scalars (N·m)
    plots/task/<name>/error|weight    Scalars
    plots/com/x|y|z, plots/zmp/x|y    Scalars (m)
    plots/contact/<name>/fz           Scalars (N)
    plots/push/<name>/force_x|y|z     Scalars (N, world)
    plots/solver/<name>               Scalars (status, iterations, solve_ms, step_ms)
    events                            TextLog at each fired event

One module per idea: :mod:`~lqpscen.viz.recording.urdf` (visuals and meshes of the
URDF), :mod:`~lqpscen.viz.recording.kinematics` (link poses from the trace),
:mod:`~lqpscen.viz.recording.robot`, :mod:`~lqpscen.viz.recording.world`,
:mod:`~lqpscen.viz.recording.contacts`, :mod:`~lqpscen.viz.recording.pushes` and
:mod:`~lqpscen.viz.recording.series`
(the entities above), :mod:`~lqpscen.viz.recording.write` (the file).
"""

from lqpscen.viz.recording._rerun import FORCE_SCALE, TIMELINE, WEIGHT_ARROW, force_scale
from lqpscen.viz.recording.write import log_trace, write_diff_recording, write_recording

__all__ = [
    "FORCE_SCALE",
    "TIMELINE",
    "WEIGHT_ARROW",
    "force_scale",
    "log_trace",
    "write_diff_recording",
    "write_recording",
]
