"""What the control loop measures for each step's observation and trace row, as arrays.

Every step the loop hands the program the measured normal force of each contact
(:class:`~lqpscen.tasks.Observation`) and the trace recorder
(:class:`~lqpscen.trace.recorder.TraceRecorder`) the contacts' forces and points, the
ZMP, the frames' positions and the tasks' figures. :class:`RowSources` computes them
from the simulator's :class:`~lqpscen.sim.world.ContactSet` and the model into
preallocated arrays, with a fixed number of vectorised operations per step whatever
the number of contact points, columns or frames:

- per contact of the program (trace order), the simulator's force on its body,
  ``f_sim = Σ_i f_i`` (N, world) over that body's contact points, summed in the
  simulator's order from zero; its z component is the contact's measured normal
  force (``contact/<name>/fz``, the observation's ``contact_fz``);
- per free world object (trace order), the simulator's force on it from every body
  but the robot, ``f_env = Σ_i ±f_i`` (N, world) over its contact points with the
  ground, fixed objects and other free objects (``env_force/<object>``): a point's
  force is on the side reported as its ``body`` (:class:`~lqpscen.sim.world.ContactSet`),
  which is the object itself (+) unless the other side is a free object too (−); its
  points with the robot, the hands that hold it included, are left out;
- the ZMP of the points touching the ground (the formula of
  :func:`lqpscen.walk.support.zmp_from_point_forces` on the plane ``z = ground
  height``), ``None`` without ground contact;
- the world positions (m) of every contact's points and of the trace's frames
  (:class:`lqpscen.model.placements.FramePoints`: one array, each contact's rows a
  view of it, which the failure checks also follow to tell a slide);
- per task the error's Euclidean norm, its weight and level; per contact the QP's
  total force ``Σ_i f_i`` (N, world) and whether it is active.

The numbers are those of the per-sample and per-frame code they replace, bit for bit:
the same sums in the same order, the same products (``tests/control/test_row.py``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lqpscen.compile.command import TaskStatus
from lqpscen.model import Robot
from lqpscen.model.placements import FramePoints
from lqpscen.sim.world import GROUND_NAME, ContactSet
from lqpscen.tasks import ContactCommand
from lqpscen.walk.support import zmp_of_arrays

FloatArray = NDArray[np.float64]


class RowSources:
    """The per-step arrays for the contacts ``contacts`` — name → ``(body, frame,
    offsets (k, 3) m)``, in trace order — and the trace's ``frames``, for a robot whose
    ground is the plane ``z = ground_height`` (m), ``n_tasks`` tasks and the free world
    ``objects`` (trace order)."""

    def __init__(
        self,
        robot: Robot,
        contacts: Mapping[str, tuple[str, str, ArrayLike]],
        frames: Sequence[str],
        ground_height: float,
        n_tasks: int,
        objects: Sequence[str] = (),
    ) -> None:
        self.names = tuple(contacts)
        self.objects = tuple(objects)
        bodies = [body for body, _, _ in contacts.values()]
        #: the distinct bodies, and the one each contact is on
        self._bodies = tuple(dict.fromkeys(bodies))
        self._body_of = np.array([self._bodies.index(b) for b in bodies], dtype=np.intp)
        self._ground_height = float(ground_height)
        self._places = FramePoints(
            robot,
            [(frame, offsets) for _, frame, offsets in contacts.values()]
            + [(f, np.zeros((1, 3))) for f in frames],
        )
        nc = len(self.names)
        n_points = int(self._places.sizes[:nc].sum())
        #: the contacts' points (n_points, 3) and the frames' origins (nf, 3), world (m)
        self.points: FloatArray = self._places.positions[:n_points]
        self.frames: FloatArray = self._places.positions[n_points:]
        #: each contact's rows of :attr:`points` (views, rewritten by :meth:`place`)
        self.points_of: dict[str, FloatArray] = {
            name: self.points[start : start + size]
            for name, start, size in zip(
                self.names, self._places.starts[:nc], self._places.sizes[:nc], strict=True
            )
        }
        # per body, the sum of its points' forces; row -1 collects the other bodies'
        self._sums = np.zeros((len(self._bodies) + 1, 3))
        #: per contact: the simulator's force on its body (N, world)
        self.sim_force: FloatArray = np.zeros((nc, 3))
        self._no_qp_force = np.full(3 * nc, np.nan)
        #: per task: error norm, weight, level
        self.tasks: FloatArray = np.zeros((n_tasks, 3))
        self._task_values = self.tasks.reshape(-1)
        #: per free object: the simulator's force on it from the non-robot bodies (N, world);
        #: row -1 collects the points of no object
        self._env_sums = np.zeros((len(self.objects) + 1, 3))
        self.env_force: FloatArray = self._env_sums[:-1]
        self._seen: tuple[str, ...] | None = None  # the ContactSet.names mapped last
        self._slot: NDArray[np.intp] = np.zeros(0, dtype=np.intp)
        self._ground = -1
        # per simulator name: its object's row of _env_sums (-1 for none), and the row a
        # point whose ``other`` it is goes to (-1 unless ``body`` is a free object too)
        self._object_slot: NDArray[np.intp] = np.zeros(0, dtype=np.intp)
        self._free: NDArray[np.bool_] = np.zeros(0, dtype=bool)

    def _map(self, names: tuple[str, ...]) -> None:
        """Map the simulator's body names to the bodies' rows (the others' row: -1)."""
        slot = {body: i for i, body in enumerate(self._bodies)}
        self._slot = np.array([slot.get(n, len(self._bodies)) for n in names], dtype=np.intp)
        self._ground = names.index(GROUND_NAME) if GROUND_NAME in names else -1
        objects = {name: i for i, name in enumerate(self.objects)}
        self._object_slot = np.array([objects.get(n, -1) for n in names], dtype=np.intp)
        self._free = self._object_slot >= 0
        self._seen = names

    def read(self, contacts: ContactSet) -> dict[str, float]:
        """Read the step's contact set into :attr:`sim_force`; returns the measured normal
        force of each contact (N) by name."""
        if contacts.names is not self._seen:
            self._map(contacts.names)
        sums = self._sums
        sums.fill(0.0)
        if len(contacts):
            # unbuffered, in the samples' order: the sums of a loop over the samples
            np.add.at(sums, self._slot[contacts.body], contacts.forces)
        np.take(sums, self._body_of, axis=0, out=self.sim_force)
        if self.objects:
            self._read_env(contacts)
        return dict(zip(self.names, self.sim_force[:, 2].tolist(), strict=True))

    def _read_env(self, contacts: ContactSet) -> None:
        """Each free object's force from the non-robot bodies (module docstring) into
        :attr:`env_force`."""
        env = self._env_sums
        env.fill(0.0)
        if not len(contacts):
            return
        slot = self._object_slot
        # the force is on ``body``: + for the object reported as body (never with the
        # robot: the robot is always the body of its points) ...
        np.add.at(env, slot[contacts.body], contacts.forces)
        # ... − for the object on the other side, when the body is a free object too
        other = np.where(self._free[contacts.body], slot[contacts.other], -1)
        np.subtract.at(env, other, contacts.forces)

    def zmp(self, contacts: ContactSet) -> FloatArray | None:
        """The ZMP (x, y; m) of the contact set's points on the ground, None without."""
        if contacts.names is not self._seen:
            self._map(contacts.names)
        ground = contacts.other == self._ground
        if not ground.any():
            return None
        return zmp_of_arrays(contacts.points[ground], contacts.forces[ground], self._ground_height)

    def place(self) -> FloatArray:
        """The contacts' points and the frames at the robot's last update (the array
        holding :attr:`points` then :attr:`frames`)."""
        return self._places.update()

    def read_tasks(self, tasks: Mapping[str, TaskStatus]) -> FloatArray:
        """Per task (trace order) its error norm (NaN when not evaluated), weight and
        level: :attr:`tasks`."""
        values: list[float] = []
        for task in tasks.values():
            term = task.term
            if term is None:
                values.append(math.nan)
            else:
                # np.linalg.norm's own formula for a vector, without its overhead
                e = term.error.ravel(order="K")
                values.append(math.sqrt(e.dot(e)))
            values.append(task.weight)
            values.append(task.level)
        self._task_values[:] = values
        return self.tasks

    def qp_forces(self, forces: Mapping[str, FloatArray] | None) -> FloatArray:
        """Each contact's total QP force ``Σ_i f_i`` (N, world), (3 nc,): NaN without a
        solution, or for a contact the solution has no force of."""
        if forces is None or not self.names:  # (no contact: nothing to concatenate)
            return self._no_qp_force
        nan = self._no_qp_force[:3]
        return np.concatenate(
            [forces[n].sum(axis=0) if n in forces else nan for n in self.names], axis=None
        )

    @staticmethod
    def active(commands: Mapping[str, ContactCommand]) -> list[float]:
        """Per contact command (trace order), 1 if active, else 0."""
        return [1.0 if cmd.active else 0.0 for cmd in commands.values()]
