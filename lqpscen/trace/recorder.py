"""Building trace rows: what a trace holds (:class:`TraceSchema`) and the one place
that turns a control step's values into a row (:class:`TraceRecorder`).

The schema names the joints, tasks, frames, free objects, contacts (with their
number of points) and loop closures of a run; its :attr:`TraceSchema.columns` are
the trace's columns in the order :mod:`lqpscen.trace.columns` documents: time,
joints (q, v, τ), base, CoM, ZMP, tasks, frames, objects (poses, then their forces
from the environment), contacts, closures, solver and step timing.

The recorder owns one preallocated row. :meth:`TraceRecorder.record` writes every
column of it from plain values (numbers and arrays, nothing of the model, the
program or the simulator), through views of the row precomputed per group, so a
step costs a handful of array copies whatever the number of tasks or frames;
:meth:`TraceRecorder.commit` adds the step's wall time and hands the row to the
:class:`~lqpscen.trace.writer.TraceWriter`. The two are separate because the
step's wall time is only known once the simulator has stepped, after the rest
of the row was measured.

A value the step does not have is NaN in the trace (see the columns' docstring):
a task not evaluated this step, the ZMP without ground contact, the QP's forces
and the solver's figures on a step without a solution. A fixed base records the
identity pose. Orientations are unit quaternions ``(x, y, z, w)`` whose sign the
recorder chooses for continuity (:meth:`TraceRecorder.continuous`).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lqpscen.errors import TraceError
from lqpscen.maths.rotations import matrix_to_quat
from lqpscen.trace import columns as C
from lqpscen.trace.writer import TraceWriter

FloatArray = NDArray[np.float64]

#: The base pose recorded for a fixed-base robot: at the origin, unrotated.
FIXED_BASE_POSE: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)


def _repeated(names: Sequence[str]) -> list[str]:
    return sorted(n for n, count in Counter(names).items() if count > 1)


@dataclass(frozen=True)
class TraceSchema:
    """What a trace holds; :attr:`columns` is its column list.

    ``joints`` the actuated joints (``q/``, ``v/``, ``tau/`` columns, in this order);
    ``tasks`` the tasks (error norm, weight, level each); ``frames`` the frames whose
    world positions are recorded; ``objects`` the free world objects (position and
    quaternion, and the simulator's contact force on each from the bodies other than
    the robot); ``contacts`` contact name → its number of points; ``closures`` the
    loop closures (force); ``pushes`` the external pushes (force, torque, point);
    ``extra`` further columns after all of those, filled by
    :meth:`TraceRecorder.record_extra` (the sensed state and the applied torques of
    :mod:`lqpscen.control.realism`, when a run has them). Names are recorded in the
    order given.
    """

    joints: tuple[str, ...]
    tasks: tuple[str, ...] = ()
    frames: tuple[str, ...] = ()
    objects: tuple[str, ...] = ()
    contacts: Mapping[str, int] = field(default_factory=dict)
    closures: tuple[str, ...] = ()
    pushes: tuple[str, ...] = ()
    extra: tuple[str, ...] = ()
    #: the column names, derived from the fields
    columns: tuple[str, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # accept any sequence (a list from a caller), keep immutable copies
        for name in ("joints", "tasks", "frames", "objects", "closures", "pushes", "extra"):
            values = tuple(getattr(self, name))
            repeated = _repeated(values)
            if repeated:
                raise TraceError(f"trace schema: {name} repeat: {', '.join(repeated)}")
            object.__setattr__(self, name, values)
        contacts = dict(self.contacts)
        bad = {n: k for n, k in contacts.items() if not isinstance(k, int) or k < 1}
        if bad:
            raise TraceError(
                f"trace schema: a contact has a positive whole number of points; got {bad}"
            )
        object.__setattr__(self, "contacts", contacts)
        cols = [C.TIME]
        cols += C.joint_columns("q", self.joints)
        cols += C.joint_columns("v", self.joints)
        cols += C.joint_columns("tau", self.joints)
        cols += C.base_columns() + C.com_columns() + C.zmp_columns()
        for t in self.tasks:
            cols += C.task_columns(t)
        for f in self.frames:
            cols += C.frame_columns(f)
        for o in self.objects:
            cols += C.object_columns(o)
        for o in self.objects:
            cols += C.env_force_columns(o)
        for n, k in contacts.items():
            cols += C.contact_columns(n, k)
        for n in self.closures:
            cols += C.closure_columns(n)
        for n in self.pushes:
            cols += C.push_columns(n)
        cols += C.solver_columns()
        cols += self.extra
        object.__setattr__(self, "columns", tuple(cols))


class TraceRecorder:
    """Fills one row per control step for ``schema`` and appends it to ``writer``.

    ``writer``'s columns must be ``schema.columns`` (build it from them). Per step,
    call :meth:`record` with the step's values, then :meth:`commit` with its wall
    time.
    """

    def __init__(self, schema: TraceSchema, writer: TraceWriter) -> None:
        if writer.columns != schema.columns:
            raise TraceError("the trace writer's columns are not the trace schema's")
        self.schema = schema
        self.writer = writer
        cols = schema.columns
        index = {c: i for i, c in enumerate(cols)}
        row = np.full(len(cols), np.nan)
        self._row = row

        def block(names: Sequence[str], group: Callable[[str], list[str]]) -> FloatArray:
            """The (n, width) view of the row holding ``group(name)`` for each name,
            checked against the column list: the groups are contiguous blocks."""
            width = len(group(""))
            if not names or not width:
                return row[:0].reshape(len(names), width)
            expected = [c for n in names for c in group(n)]
            start = index[expected[0]]
            if list(cols[start : start + len(expected)]) != expected:
                raise TraceError(f"trace schema: the columns {expected} are not one block")
            return row[start : start + len(expected)].reshape(len(names), width)

        joints = block(("q", "v", "tau"), lambda kind: C.joint_columns(kind, schema.joints))
        self._q, self._v, self._tau = joints
        self._base = block(("",), lambda _: C.base_columns())[0]
        self._base_p, self._base_q = self._base[:3], self._base[3:]
        self._com = block(("",), lambda _: C.com_columns())[0]
        self._zmp = block(("",), lambda _: C.zmp_columns())[0]
        self._tasks = block(schema.tasks, C.task_columns)  # error, weight, level
        self._frames = block(schema.frames, C.frame_columns)
        self._objects = block(schema.objects, C.object_columns)  # x y z qx qy qz qw
        self._env_force = block(schema.objects, C.env_force_columns)  # x y z
        self._closures = block(schema.closures, C.closure_columns)
        self._pushes = block(schema.pushes, C.push_columns)  # force, torque, point
        self._solver = block(("",), lambda _: C.solver_columns())[0]  # status, iter, ms, step
        self._extra = row[len(cols) - len(schema.extra) :]
        # contacts differ in their number of points: index arrays over the row
        contacts = schema.contacts.items()
        self._n_points = sum(schema.contacts.values())
        xyz = ("x", "y", "z")

        def at(names: list[str]) -> NDArray[np.intp]:
            return np.array([index[c] for c in names], dtype=np.intp)

        self._active_at = at([f"contact/{n}/active" for n, _ in contacts])
        self._fz_at = at([f"contact/{n}/fz" for n, _ in contacts])
        self._points_at = at(
            [f"contact/{n}/p{i}/{a}" for n, k in contacts for i in range(k) for a in xyz]
        )
        self._qp_force_at = at([f"qp_force/{n}/{a}" for n, _ in contacts for a in xyz])
        self._sim_force_at = at([f"sim_force/{n}/{a}" for n, _ in contacts for a in xyz])
        self._last_base: FloatArray | None = None
        self._last_objects: list[FloatArray | None] = [None] * len(schema.objects)
        self._pending = False

    @property
    def row(self) -> FloatArray:
        """The row as last recorded (read-only view; the recorder reuses it)."""
        view = self._row.view()
        view.flags.writeable = False
        return view

    def record(
        self,
        time: float,
        *,
        q: ArrayLike,
        v: ArrayLike,
        tau: ArrayLike,
        com: ArrayLike,
        base: tuple[ArrayLike, ArrayLike] | None = None,
        zmp: ArrayLike | None = None,
        task_error: ArrayLike | None = None,
        task_weight: ArrayLike | None = None,
        task_level: ArrayLike | None = None,
        frames: ArrayLike | None = None,
        objects: Sequence[tuple[ArrayLike, ArrayLike]] | None = None,
        env_force: ArrayLike | None = None,
        contact_active: ArrayLike | None = None,
        contact_fz: ArrayLike | None = None,
        contact_points: Sequence[ArrayLike] | FloatArray | None = None,
        qp_force: ArrayLike | None = None,
        sim_force: ArrayLike | None = None,
        closure_force: ArrayLike | None = None,
        push: ArrayLike | None = None,
        status: int,
        iterations: float | None = None,
        solve_ms: float | None = None,
    ) -> None:
        """Write every column of the row but ``step_ms`` (see :meth:`commit`).

        ``time`` (s); ``q``, ``v``, ``tau`` (na,) in schema joint order; ``com`` (3,);
        ``base`` ``(position (3,), quaternion (x, y, z, w))`` of a floating base or of
        a fixed one placed away from the origin, None for a fixed one at the origin
        (recorded as :data:`FIXED_BASE_POSE`); ``zmp`` (2,) or
        None (NaN). Per schema task (nt,): ``task_error`` the error's norm, NaN for a
        task not evaluated this step, ``task_weight``, ``task_level``. ``frames``
        (nf, 3) positions. ``objects``: per schema object ``(position (3,), rotation)``,
        the rotation a 3×3 matrix or a quaternion ``(x, y, z, w)``; ``env_force``
        (no, 3) the simulator's contact force on each from the non-robot bodies (N,
        world). Per contact, in
        schema order: ``contact_active`` (nc,) 1/0, ``contact_fz`` (nc,) the measured
        normal force, ``contact_points`` one (k, 3) array of world positions each
        (or all of them stacked in one (Σk, 3) array),
        ``qp_force`` (nc, 3) the QP's total force (NaN without a solution),
        ``sim_force`` (nc, 3) the simulator's. ``closure_force`` (ncl, 3). ``push``
        (np, 9): per push its force, torque and application point (world). The
        solver's ``status`` code (:data:`~lqpscen.trace.columns.SOLVER_STATUS`),
        ``iterations`` and ``solve_ms`` (None: NaN). A group left None is NaN.
        """
        self._pending = False  # a call that fails half-way leaves nothing to commit
        row = self._row
        row[0] = time
        self._q[:] = q
        self._v[:] = v
        self._tau[:] = tau
        if base is None:
            self._base[:] = FIXED_BASE_POSE
        else:
            self._base_p[:] = base[0]
            self._base_q[:] = self._continuous_base(np.asarray(base[1], dtype=np.float64))
        self._com[:] = com
        self._zmp[:] = np.nan if zmp is None else zmp
        tasks = self._tasks
        tasks[:, 0] = np.nan if task_error is None else task_error
        tasks[:, 1] = np.nan if task_weight is None else task_weight
        tasks[:, 2] = np.nan if task_level is None else task_level
        if frames is None or not len(self._frames):  # an empty list does not fit (0, 3)
            self._frames[:] = np.nan
        else:
            self._frames[:] = frames
        if objects is None:
            self._objects[:] = np.nan
        else:
            if len(objects) != len(self._last_objects):
                raise TraceError(
                    f"trace row: {len(objects)} object poses for "
                    f"{len(self._last_objects)} objects {list(self.schema.objects)}"
                )
            for i, (p, rot) in enumerate(objects):
                out = self._objects[i]
                out[:3] = p
                r = np.asarray(rot, dtype=np.float64)
                quat = matrix_to_quat(r) if r.shape == (3, 3) else r
                out[3:] = self._continuous_object(i, quat)
        if env_force is None or not len(self._env_force):
            self._env_force[:] = np.nan
        else:
            self._env_force[:] = env_force
        row[self._active_at] = np.nan if contact_active is None else contact_active
        row[self._fz_at] = np.nan if contact_fz is None else contact_fz
        if contact_points is None or not self._n_points:
            row[self._points_at] = np.nan
        elif isinstance(contact_points, np.ndarray):
            row[self._points_at] = contact_points.reshape(-1)
        else:
            row[self._points_at] = np.concatenate(contact_points, axis=None)
        row[self._qp_force_at] = np.nan if qp_force is None else np.ravel(qp_force)
        row[self._sim_force_at] = np.nan if sim_force is None else np.ravel(sim_force)
        if closure_force is None or not len(self._closures):
            self._closures[:] = np.nan
        else:
            self._closures[:] = closure_force
        if push is None or not len(self._pushes):
            self._pushes[:] = np.nan
        else:
            self._pushes[:] = push
        solver = self._solver
        solver[0] = status
        solver[1] = np.nan if iterations is None else iterations
        solver[2] = np.nan if solve_ms is None else solve_ms
        solver[3] = np.nan  # step_ms: see commit
        self._pending = True

    def record_extra(self, values: ArrayLike) -> None:
        """Write the schema's ``extra`` columns of the row recorded last (before
        :meth:`commit`; left as they are, they repeat the step before)."""
        self._extra[:] = values

    def commit(self, step_ms: float) -> None:
        """Set the step's wall time (ms) and append the recorded row to the writer."""
        if not self._pending:
            raise TraceError("TraceRecorder.commit without a recorded row (call record first)")
        self._solver[3] = step_ms
        self.writer.append(self._row)
        self._pending = False

    # ------------------------------------------------------------------ sign continuity
    @staticmethod
    def continuous(quat: FloatArray, last: FloatArray | None) -> FloatArray:
        """``quat`` or ``-quat`` (the same rotation), whichever continues ``last``, the
        one recorded before for the same body; the first (``last`` None) is chosen with
        its largest component > 0. A trace is then continuous in time and two runs
        that differ in the last bits (a yaw of π has w ≈ 0) record the same sign, so
        diffs compare rotations. Returns a new array."""
        if last is None:
            flip = quat[int(np.argmax(np.abs(quat)))] < 0
        else:
            flip = float(np.dot(quat, last)) < 0
        return -quat if flip else quat.copy()

    def _continuous_base(self, quat: FloatArray) -> FloatArray:
        out = self.continuous(quat, self._last_base)
        self._last_base = out
        return out

    def _continuous_object(self, i: int, quat: FloatArray) -> FloatArray:
        out = self.continuous(quat, self._last_objects[i])
        self._last_objects[i] = out
        return out
