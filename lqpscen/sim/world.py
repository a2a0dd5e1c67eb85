"""Plain values describing the simulated world: shapes, objects, settings, contacts.

No pydantic here: the compiler converts the scenario's validated models into these.
Units are SI throughout (m, kg, s, N). Quaternions are ``x y z w`` like Pinocchio's
(:mod:`lqpscen.maths.rotations`).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import overload

import numpy as np
from numpy.typing import NDArray

from lqpscen.errors import GeometryError, SimulationError
from lqpscen.maths.rotations import normalize_quat

Vector = NDArray[np.float64]


def _vec(value: object, size: int, what: str) -> Vector:
    """``value`` as a finite float vector of ``size`` entries, else a SimulationError."""
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.shape != (size,) or not np.all(np.isfinite(arr)):
        raise SimulationError(f"{what} must be {size} finite numbers, got {value!r}")
    return arr


@dataclass(frozen=True)
class Box:
    """A box centred on its body's origin, edges along the body axes; ``size`` = (x, y, z) in m."""

    size: Vector

    def __post_init__(self) -> None:
        size = _vec(self.size, 3, "box size")
        if np.any(size <= 0.0):
            raise SimulationError(f"box size must be positive, got {size.tolist()}")
        object.__setattr__(self, "size", size)

    def inertia(self, mass: float) -> Vector:
        """Rotational inertia (kg·m², 3×3) about the centre, uniform density:
        ``I_xx = m (y² + z²) / 12`` and cyclically."""
        x, y, z = self.size
        return np.diag([y * y + z * z, x * x + z * z, x * x + y * y]) * (mass / 12.0)


@dataclass(frozen=True)
class Sphere:
    """A sphere of ``radius`` (m) centred on its body's origin."""

    radius: float

    def __post_init__(self) -> None:
        if not np.isfinite(self.radius) or self.radius <= 0.0:
            raise SimulationError(f"sphere radius must be positive, got {self.radius!r}")

    def inertia(self, mass: float) -> Vector:
        """Rotational inertia (kg·m², 3×3) about the centre, solid sphere: ``I = 2 m r² / 5``."""
        return np.eye(3) * (0.4 * mass * self.radius**2)


@dataclass(frozen=True)
class Cylinder:
    """A solid cylinder of ``radius`` and ``length`` (m), axis along the body's z, centred."""

    radius: float
    length: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.radius) and self.radius > 0.0):
            raise SimulationError(f"cylinder radius must be positive, got {self.radius!r}")
        if not (np.isfinite(self.length) and self.length > 0.0):
            raise SimulationError(f"cylinder length must be positive, got {self.length!r}")

    def inertia(self, mass: float) -> Vector:
        """Rotational inertia (kg·m², 3×3) about the centre:
        ``I_xx = I_yy = m (3 r² + l²) / 12``, ``I_zz = m r² / 2``."""
        r2, l2 = self.radius**2, self.length**2
        side = mass * (3.0 * r2 + l2) / 12.0
        return np.diag([side, side, 0.5 * mass * r2])


Shape = Box | Sphere | Cylinder


@dataclass(frozen=True)
class WorldObject:
    """A rigid object of the world.

    ``mass`` in kg, or ``None`` for an object fixed to the world (a table, a seat).
    ``position`` (m, world) and ``quaternion`` (x y z w, normalised here) place the
    shape's centre. ``friction`` is the Coulomb coefficient of its surface (DART combines
    the two surfaces of a contact by taking the smaller), ``restitution`` in [0, 1].
    ``color`` is RGBA in [0, 1], for recordings only.
    """

    name: str
    shape: Shape
    mass: float | None
    position: Vector
    quaternion: Vector = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))
    friction: float = 1.0
    restitution: float = 0.0
    color: tuple[float, float, float, float] = (0.6, 0.6, 0.6, 1.0)

    def __post_init__(self) -> None:
        if not self.name:
            raise SimulationError("a world object needs a non-empty name")
        if not isinstance(self.shape, Box | Sphere | Cylinder):
            raise SimulationError(
                f"object '{self.name}': unknown shape {type(self.shape).__name__} "
                "(valid: Box, Sphere, Cylinder)"
            )
        if self.mass is not None and not (np.isfinite(self.mass) and self.mass > 0.0):
            raise SimulationError(
                f"object '{self.name}': mass must be positive or None (fixed), got {self.mass!r}"
            )
        object.__setattr__(
            self, "position", _vec(self.position, 3, f"object '{self.name}' position")
        )
        quat = _vec(self.quaternion, 4, f"object '{self.name}' quaternion")
        try:
            object.__setattr__(self, "quaternion", normalize_quat(quat))
        except GeometryError as exc:
            raise SimulationError(f"object '{self.name}': quaternion has zero norm") from exc
        if not (np.isfinite(self.friction) and self.friction >= 0.0):
            raise SimulationError(
                f"object '{self.name}': friction must be >= 0, got {self.friction!r}"
            )
        if not (np.isfinite(self.restitution) and 0.0 <= self.restitution <= 1.0):
            raise SimulationError(
                f"object '{self.name}': restitution must be in [0, 1], got {self.restitution!r}"
            )

    @property
    def fixed(self) -> bool:
        """True when the object is welded to the world."""
        return self.mass is None


#: Penetration (m) DART leaves uncorrected in resting contacts, so that they stay in
#: the collision detector's contact set (measured in docs/simulation.md).
DEFAULT_CONTACT_ERROR_ALLOWANCE = 1e-4

#: DART's constraint-force mixing of its contacts (relative, -): loaded resting contacts
#: sink into the allowance layer faster than the position integration lifts them out
#: (measured in docs/simulation.md). DART's own default is 1e-5.
DEFAULT_CONTACT_FORCE_MIXING = 5e-3
#: DART clamps a smaller constraint-force mixing to 1e-9; a larger one than 0.1 makes
#: every contact a soft spring (docs/simulation.md).
MIN_CONTACT_FORCE_MIXING = 1e-9
MAX_CONTACT_FORCE_MIXING = 0.1

COLLISION_DETECTORS: dict[str, str] = {
    "ode": "ODE's colliders (DART's OdeCollisionDetector): correct for every world shape "
    "(box, sphere, cylinder) against the robot's collision meshes and against each other; "
    "the default",
    "fcl": "FCL (DART's default FCLCollisionDetector, the simulator's detector before ODE): "
    "its sole contacts reproduce earlier runs, but a sphere passes through the robot's "
    "collision meshes",
}
"""The collision detectors a simulation can use, each with what it is right for
(docs/simulation.md has the measurements behind these lines)."""


@dataclass(frozen=True)
class SimSettings:
    """Simulation settings.

    ``time_step`` (s) is the integration step; the control period must be a whole
    multiple of it. ``gravity`` (m/s², world). ``ground`` adds a fixed ground whose top
    surface is the plane ``z = ground_height`` (m), with Coulomb ``ground_friction``.
    ``collision_detector`` is one of :data:`COLLISION_DETECTORS`.
    ``contact_error_allowance`` (m) is the penetration DART's contacts leave uncorrected
    (:mod:`lqpscen.sim.dart_contact`; a process-wide DART setting, applied when a
    simulator is built), and ``contact_force_mixing`` (-) the relative regularisation of
    each contact row of DART's LCP, which lets a loaded resting contact sink into that
    allowance (the same kind of setting).
    """

    time_step: float = 0.001
    gravity: Vector = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    ground_height: float = 0.0
    ground_friction: float = 1.0
    ground: bool = True
    collision_detector: str = "ode"
    contact_error_allowance: float = DEFAULT_CONTACT_ERROR_ALLOWANCE
    contact_force_mixing: float = DEFAULT_CONTACT_FORCE_MIXING

    def __post_init__(self) -> None:
        if self.collision_detector not in COLLISION_DETECTORS:
            raise SimulationError(
                f"unknown collision detector {self.collision_detector!r} "
                f"(valid: {', '.join(COLLISION_DETECTORS)})"
            )
        if not (np.isfinite(self.time_step) and self.time_step > 0.0):
            raise SimulationError(f"time_step must be positive, got {self.time_step!r}")
        object.__setattr__(self, "gravity", _vec(self.gravity, 3, "gravity"))
        if not np.isfinite(self.ground_height):
            raise SimulationError(f"ground_height must be finite, got {self.ground_height!r}")
        if not (np.isfinite(self.ground_friction) and self.ground_friction >= 0.0):
            raise SimulationError(f"ground_friction must be >= 0, got {self.ground_friction!r}")
        if not (np.isfinite(self.contact_error_allowance) and self.contact_error_allowance >= 0):
            raise SimulationError(
                f"contact_error_allowance must be >= 0, got {self.contact_error_allowance!r}"
            )
        cfm = self.contact_force_mixing
        if not (np.isfinite(cfm) and MIN_CONTACT_FORCE_MIXING <= cfm <= MAX_CONTACT_FORCE_MIXING):
            raise SimulationError(
                f"contact_force_mixing must be within [{MIN_CONTACT_FORCE_MIXING:g}, "
                f"{MAX_CONTACT_FORCE_MIXING:g}], got {cfm!r}"
            )


GROUND_NAME = "ground"
"""The name the ground goes by in :class:`ContactSample` (``other``) and in error messages."""


@dataclass(frozen=True)
class ContactSample:
    """One contact point reported by the simulator after a step.

    ``body`` is a robot link name or a world object name; ``other`` the body touched
    (an object or ``"ground"``; robot self-contacts are not simulated). The side reported
    as ``body`` is the robot when involved, else a free object rather than a fixed one,
    and never the ground. ``point`` (m) and ``force`` (N) are in world coordinates; ``force`` is the
    contact force acting on ``body`` (normal and friction parts), so on ``other`` it is
    ``-force``.
    """

    body: str
    other: str
    point: Vector
    force: Vector


_NO_POINTS: Vector = np.zeros((0, 3))
_NO_IDS: NDArray[np.intp] = np.zeros(0, dtype=np.intp)


class ContactSet(Sequence[ContactSample]):
    """The contact points of one simulator step, read once into arrays.

    ``points`` (n, 3, m) and ``forces`` (n, 3, N, the force on ``body``) in world
    coordinates, one row per simulator contact point in the simulator's order;
    ``body`` and ``other`` (n,) index ``names``, the names of the bodies (robot links,
    world objects, :data:`GROUND_NAME`). As a sequence it is the
    :class:`ContactSample` of each point (``body``, ``other`` and fresh copies of its
    point and force), so code that reads samples one by one reads the same values.

    A simulator may hand every step the same ``names`` tuple, only ever extended: a
    reader that maps names to its own indices can then redo it only when ``names``
    is another object (:meth:`name_ids`).
    """

    __slots__ = ("body", "forces", "names", "other", "points")

    def __init__(
        self,
        names: tuple[str, ...],
        body: NDArray[np.intp],
        other: NDArray[np.intp],
        points: Vector,
        forces: Vector,
    ) -> None:
        n = body.shape[0]
        if other.shape != (n,) or points.shape != (n, 3) or forces.shape != (n, 3):
            raise SimulationError(
                f"contact set: body {body.shape}, other {other.shape}, points {points.shape} "
                f"and forces {forces.shape} must describe the same n points as (n,), (n,), "
                "(n, 3), (n, 3)"
            )
        self.names = names
        self.body = body
        self.other = other
        self.points = points
        self.forces = forces

    @classmethod
    def empty(cls, names: tuple[str, ...] = ()) -> ContactSet:
        """The set of no contact (``names`` the bodies it may index, none used)."""
        return cls(names, _NO_IDS, _NO_IDS, _NO_POINTS, _NO_POINTS)

    @classmethod
    def from_samples(cls, samples: Iterable[ContactSample]) -> ContactSet:
        """The set holding ``samples`` in their order (names in order of appearance)."""
        listed = list(samples)
        if not listed:
            return cls.empty()
        ids: dict[str, int] = {}
        for s in listed:
            ids.setdefault(s.body, len(ids))
            ids.setdefault(s.other, len(ids))
        return cls(
            tuple(ids),
            np.array([ids[s.body] for s in listed], dtype=np.intp),
            np.array([ids[s.other] for s in listed], dtype=np.intp),
            np.array([np.asarray(s.point, dtype=np.float64).reshape(3) for s in listed]),
            np.array([np.asarray(s.force, dtype=np.float64).reshape(3) for s in listed]),
        )

    def name_ids(self, wanted: Sequence[str]) -> NDArray[np.intp]:
        """The index in :attr:`names` of each of ``wanted``, -1 for a name not there."""
        ids = {name: i for i, name in enumerate(self.names)}
        return np.array([ids.get(name, -1) for name in wanted], dtype=np.intp)

    def __len__(self) -> int:
        return int(self.body.shape[0])

    @overload
    def __getitem__(self, index: int) -> ContactSample: ...

    @overload
    def __getitem__(self, index: slice) -> list[ContactSample]: ...

    def __getitem__(self, index: int | slice) -> ContactSample | list[ContactSample]:
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(len(self)))]
        i = range(len(self))[index]  # negative indices; an IndexError out of range
        names = self.names
        return ContactSample(
            names[self.body[i]], names[self.other[i]], self.points[i].copy(), self.forces[i].copy()
        )

    def __iter__(self) -> Iterator[ContactSample]:
        for i in range(len(self)):
            yield self[i]

    def __repr__(self) -> str:
        return f"ContactSet({list(self)!r})"
