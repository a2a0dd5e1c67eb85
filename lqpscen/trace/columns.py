"""The trace's column names, their units, and the metadata keys: the file format.

A trace is one Parquet file with one row per control step and only float64
columns. Names are stable; a column absent from a run (no objects, no walk) is
simply not there. Angles in rad, lengths in m, times in s, torques in N·m,
forces in N, durations of computations in ms. Its pages carry CRC checksums,
verified on read (files written before them load too). While a run goes, the
same columns and metadata stream to the run's journal, ``trace.journal``
(:mod:`lqpscen.trace.journal`), from which a killed run's trace is recovered.

Columns
=======

``time``                                  simulated time at the start of the step (s)
``q/<joint>``                             joint position (rad, or m for prismatic joints)
``v/<joint>``                             joint velocity (rad/s)
``tau/<joint>``                           commanded joint torque (N·m)
``base/x|y|z``                            floating base position in the world (m)
``base/qx|qy|qz|qw``                      floating base orientation, unit quaternion
                                          (a fixed base records the identity pose)
``com/x|y|z``                             centre of mass in the world (m)
``zmp/x|y``                               ZMP from the simulator's contact forces (m);
                                          NaN without load on the ground
``task/<name>/error``                     norm of the task's error (m, rad, or mixed);
                                          NaN when the task was not evaluated (inactive)
``task/<name>/weight``                    the task's weight at this step (1)
``task/<name>/level``                     the task's priority level (0 = highest)
``frame/<frame>/x|y|z``                   position of a frame a task controls (m)
``object/<name>/x|y|z|qx|qy|qz|qw``       pose of a free world object
``env_force/<object>/x|y|z``              the simulator's total contact force on a free
                                          object from every body but the robot (the
                                          ground, fixed objects, other free objects;
                                          N, world); 0 when it touches none of them
``contact/<name>/active``                 1.0 when the contact is active, else 0.0
``contact/<name>/fz``                     the simulator's total normal force on it (N)
``contact/<name>/p<i>/x|y|z``             position of its i-th point, i = 0, 1, ... (m)
``qp_force/<contact>/x|y|z``              total contact force of the QP solution (N, world);
                                          NaN on a step the QP was not solved
``sim_force/<contact>/x|y|z``             total contact force in the simulator (N, world)
``closure/<name>/x|y|z``                  total force of a loop closure (N, world)
``push/<name>/force_x|y|z``               an external push's force (N, world axes), its
                                          mean over the control step; 0 when inactive
``push/<name>/torque_x|y|z``              its torque (N·m, world axes), likewise
``push/<name>/point_x|y|z``               its application point (m, world), at every step
``solver/status``                         solver status code (see :data:`SOLVER_STATUS`)
``solver/iterations``                     solver iterations, summed over the levels (NaN
                                          on a step the QP was not solved)
``solver/solve_ms``                       wall time of the QP solves of the step (ms; idem)
``step_ms``                               wall time of the whole control step (ms)

Only in runs that configure them (:mod:`lqpscen.control.realism`, after ``step_ms``):

``sensed/q|v/<joint>``                    the joint state the controller read (``[sensing]``)
``sensed/base/x|y|z|qx|qy|qz|qw``         the floating base pose it read (``[sensing]``)
``applied_tau/<joint>``                   the torque the simulator applied, mean over the
                                          control period (non-ideal ``[actuation]``)
``desired/q/<joint>``                     the position servos' target at the period's start
                                          (``actuation.mode = "position"``)

Quaternions are ``(x, y, z, w)``, their sign chosen for continuity in time
(:meth:`lqpscen.trace.recorder.TraceRecorder.continuous`). Every row is built by
:class:`lqpscen.trace.recorder.TraceRecorder` from a
:class:`~lqpscen.trace.recorder.TraceSchema`, whose column order is the one above.

Metadata (Parquet schema metadata)
==================================

``lqpscen.trace``      format version (:data:`FORMAT_VERSION`); its presence marks a lqpscen trace
``lqpscen.metadata``   JSON object ``{str: str}``: the run's provenance and description;
                       keys written by :func:`lqpscen.trace.provenance.collect_provenance`
                       (``scenario_text``, ``scenario_sha256``, ``scenario_path``,
                       ``version/<dist>``, ``piqp_instruction_set``, ``cpu_flags``,
                       ``threads/<VAR>``, ``threadpoolctl``, ``platform``, ``python``)
                       and by the caller (``robot``, ``urdf``, ``joints`` as a JSON list,
                       ``dt``, ``robot_mass`` (kg, the model's total mass), optionally ``objects``: JSON ``{name: {"shape": "box",
                       "size": [sx, sy, sz]} | {"shape": "sphere", "radius": r} |
                       {"shape": "cylinder", "radius": r, "length": l}}`` and ``closures``:
                       JSON ``{closure: frame}`` (where its force is drawn) for the recording)
``lqpscen.events``     JSON list of the events that fired, ``{"time": s, "event": name,
                       "actions": [...]}``, in firing order (sparse, so not a column)

Solver status codes (``solver/status``): see :data:`SOLVER_STATUS`; 0 is solved,
negative codes are lqpscen's own (no solve this step, or last good torques held).
"""

from __future__ import annotations

import fnmatch
import re

FORMAT_VERSION = "1"

META_FORMAT = "lqpscen.trace"
META_METADATA = "lqpscen.metadata"
META_EVENTS = "lqpscen.events"

TIME = "time"

#: ``solver/status`` code → meaning. 0..6 follow PIQP's status names; the
#: negative codes are set by the control loop, not by the solver.
SOLVER_STATUS: dict[int, str] = {
    0: "solved",
    1: "max_iter_reached",
    2: "primal_infeasible",
    3: "dual_infeasible",
    4: "numerics",
    5: "unsolved",
    6: "invalid_settings",
    -1: "not_solved_this_step",
    -2: "held_last_torques",
}

#: PIQP status attribute name → ``solver/status`` code.
PIQP_STATUS_CODE: dict[str, int] = {
    "PIQP_SOLVED": 0,
    "PIQP_MAX_ITER_REACHED": 1,
    "PIQP_PRIMAL_INFEASIBLE": 2,
    "PIQP_DUAL_INFEASIBLE": 3,
    "PIQP_NUMERICS": 4,
    "PIQP_UNSOLVED": 5,
    "PIQP_INVALID_SETTINGS": 6,
}

#: Columns that measure the computer, not the motion: never compared by diff
#: or golden checks, never stored in golden traces.
TIMING_COLUMNS: tuple[str, ...] = ("solver/solve_ms", "step_ms")

#: Channel groups of ``lqpscen diff``: name → glob patterns over column names.
GROUPS: dict[str, tuple[str, ...]] = {
    "tau": ("tau/*",),
    "q": ("q/*",),
    "v": ("v/*",),
    "base": ("base/*",),
    "com": ("com/*",),
    "zmp": ("zmp/*",),
    "forces": ("qp_force/*", "sim_force/*", "contact/*/fz", "closure/*", "env_force/*"),
    "push": ("push/*",),
    "task": ("task/*",),
    "frame": ("frame/*",),
    "object": ("object/*",),
    "contact": ("contact/*",),
    "solver": ("solver/status", "solver/iterations"),
}

_AXES = ("x", "y", "z")
_QUAT = ("qx", "qy", "qz", "qw")


def joint_columns(kind: str, joints: list[str] | tuple[str, ...]) -> list[str]:
    """``joint_columns("tau", ["a", "b"]) == ["tau/a", "tau/b"]`` (kind: q, v or tau)."""
    return [f"{kind}/{j}" for j in joints]


def base_columns() -> list[str]:
    return [f"base/{a}" for a in (*_AXES, *_QUAT)]


def com_columns() -> list[str]:
    return [f"com/{a}" for a in _AXES]


def zmp_columns() -> list[str]:
    return ["zmp/x", "zmp/y"]


def task_columns(name: str) -> list[str]:
    return [f"task/{name}/error", f"task/{name}/weight", f"task/{name}/level"]


def frame_columns(frame: str) -> list[str]:
    return [f"frame/{frame}/{a}" for a in _AXES]


def object_columns(name: str) -> list[str]:
    return [f"object/{name}/{a}" for a in (*_AXES, *_QUAT)]


def env_force_columns(name: str) -> list[str]:
    """The simulator's contact force on free object ``name`` from the non-robot bodies."""
    return [f"env_force/{name}/{a}" for a in _AXES]


def contact_columns(name: str, n_points: int) -> list[str]:
    """``active``, ``fz``, the points, then the QP and simulator force totals."""
    cols = [f"contact/{name}/active", f"contact/{name}/fz"]
    for i in range(n_points):
        cols += [f"contact/{name}/p{i}/{a}" for a in _AXES]
    cols += [f"qp_force/{name}/{a}" for a in _AXES]
    cols += [f"sim_force/{name}/{a}" for a in _AXES]
    return cols


def closure_columns(name: str) -> list[str]:
    return [f"closure/{name}/{a}" for a in _AXES]


def push_columns(name: str) -> list[str]:
    """A push's force, torque and application point (world)."""
    return [f"push/{name}/{q}_{a}" for q in ("force", "torque", "point") for a in _AXES]


def solver_columns() -> list[str]:
    return ["solver/status", "solver/iterations", "solver/solve_ms", "step_ms"]


def group_of(column: str) -> str:
    """The diff group a column belongs to (first match in :data:`GROUPS`), else its prefix."""
    for group, patterns in GROUPS.items():
        if any(fnmatch.fnmatchcase(column, p) for p in patterns):
            return group
    return column.split("/", 1)[0]


def joints_of(columns: list[str] | tuple[str, ...], kind: str = "q") -> list[str]:
    """Joint names in column order, from the ``<kind>/<joint>`` columns."""
    prefix = f"{kind}/"
    return [c[len(prefix) :] for c in columns if c.startswith(prefix)]


_POINT = re.compile(r"^contact/(?P<name>.+)/p(?P<i>\d+)/x$")


def contact_points_of(columns: list[str] | tuple[str, ...]) -> dict[str, list[int]]:
    """Contact name → indices of its points, from the ``contact/<name>/p<i>/x`` columns."""
    out: dict[str, list[int]] = {}
    for c in columns:
        m = _POINT.match(c)
        if m:
            out.setdefault(m["name"], []).append(int(m["i"]))
    return {k: sorted(v) for k, v in out.items()}


def names_with(columns: list[str] | tuple[str, ...], prefix: str, suffix: str) -> list[str]:
    """Names ``<n>`` of columns ``<prefix>/<n>/<suffix>`` (e.g. tasks, objects), in order."""
    head, tail = f"{prefix}/", f"/{suffix}"
    return [c[len(head) : -len(tail)] for c in columns if c.startswith(head) and c.endswith(tail)]
