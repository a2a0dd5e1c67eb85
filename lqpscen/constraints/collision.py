"""The ``collision`` constraint kind: listed pairs of bodies kept apart by a velocity
damper (Faverjon and Tournassoud, 1987).

Language (``[constraints.<name>]``, ``kind = "collision"``)::

    [constraints.avoid]
    kind = "collision"
    pairs = [["l_hand", "pole"], ["l_forearm", "pole"], ["l_hand", "chest"]]
    d_safe = 0.03          # m: the distance kept
    d_influence = 0.12     # m: the damper acts below it
    speed = 0.3            # ξ (m/s): the largest approach speed allowed at d_influence
    reaction = 0.02        # τ (s): the time the approach speed is corrected over
    shapes.l_hand = { sphere = 0.045, position = [-0.06, 0.0, 0.02] }   # optional

A pair is two robot bodies (self-collision) or a robot body and a fixed world object.
A body's geometry is its URDF collision geometry (boxes, spheres, cylinders; meshes
as their convex hulls) unless ``shapes`` declares a sphere or a capsule for it
(``capsule = { radius, length }``, along z of its ``position`` / ``rpy`` in the body
frame); an object's is its shape. Pairs the robot profile's SRDF disables
(``disable_collisions``) are left out. Distances ``d`` and witness points ``p_a`` on
A and ``p_b`` on B come from coal (hpp-fcl), with ``n = (p_a − p_b)/d``; then
``ḋ = nᵀ (J_a − J_b) v`` (J the witness points' Jacobians, zero on a world object),
and the damper is, below ``d_influence``::

    ḋ ≥ −ξ (d − d_s) / (d_i − d_s)

which keeps d ≥ d_s (the allowed approach speed vanishes at d_s). At the acceleration
level the QP's row asks the approach speed to reach the damper's bound within τ::

    nᵀ (J_a − J_b) v̇ + nᵀ (J̇_a v − J̇_b v) ≥ (−ξ (d − d_s)/(d_i − d_s) − ḋ) / τ

(one inequality row per pair, over v̇; the rotation of n is neglected, as usual). A
pair farther than d_influence has a void row (``−1 ≤ 0 x ≤ 1``) and costs one GJK
call. ``distances`` holds each pair's distance at the last fill, and
:meth:`Collision.distances_at` computes them at any state (for reports).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field, model_validator

from lqpscen.constraints.base import ConstraintTerm, Declaration, Step, TermRows, Workspace
from lqpscen.errors import CompileError, unknown_name
from lqpscen.maths.rotations import rpy_to_matrix
from lqpscen.spec.kinds import Checks, ConstraintKind, register_constraint_kind
from lqpscen.spec.models import ConstraintSpec, SpecModel, Vec3
from lqpscen.spec.source import Key

if TYPE_CHECKING:
    import pinocchio as pin

FloatArray = NDArray[np.float64]


class DeclaredShape(SpecModel):
    """A sphere or a capsule standing for a body's geometry (m, body frame)."""

    sphere: float | None = Field(None, gt=0, description="sphere radius (m)")
    capsule: dict[Literal["radius", "length"], float] | None = Field(
        None, description="capsule {radius, length} (m), its axis along z of the pose"
    )
    position: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0], description="centre (m)")
    rpy: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0], description="axes (rad)")

    @model_validator(mode="after")
    def _one(self) -> DeclaredShape:
        if (self.sphere is None) == (self.capsule is None):
            raise ValueError("a declared shape is exactly one of 'sphere' and 'capsule'")
        if self.capsule is not None and set(self.capsule) != {"radius", "length"}:
            raise ValueError("a capsule needs 'radius' and 'length' (m)")
        if self.capsule is not None and min(self.capsule.values()) <= 0:
            raise ValueError("a capsule's radius and length must be > 0 m")
        return self


class CollisionSpec(ConstraintSpec):
    """Listed body pairs kept ``d_safe`` apart (m) by a velocity damper acting below
    ``d_influence`` (m); distances from coal (hpp-fcl)."""

    kind: Literal["collision"] = Field(default="collision", description="constraint kind")
    pairs: list[Annotated[list[str], Field(min_length=2, max_length=2)]] = Field(
        min_length=1, max_length=200, description="[body, body or fixed world object] pairs"
    )
    d_safe: float = Field(default=0.02, ge=0, le=1.0, description="distance kept (m)")
    d_influence: float = Field(default=0.1, gt=0, le=2.0, description="damper acts below (m)")
    speed: float = Field(default=0.3, gt=0, le=10.0, description="ξ: approach speed at d_i (m/s)")
    reaction: float = Field(default=0.02, gt=0, le=1.0, description="τ: correction time (s)")
    shapes: dict[str, DeclaredShape] = Field(
        default_factory=dict, description="spheres or capsules replacing bodies' geometry"
    )

    @model_validator(mode="after")
    def _distances(self) -> CollisionSpec:
        if self.d_influence <= self.d_safe:
            raise ValueError(
                f"d_influence ({self.d_influence} m) must exceed d_safe ({self.d_safe} m)"
            )
        return self


#: one collidable: its robot frame (None for a world object) and its geometries, each
#: with its placement in that frame (or in the world)
Part = tuple[Any, "pin.SE3"]


class Body:
    """A robot body or a world object as coal geometries placed in its frame."""

    def __init__(self, name: str, frame: str | None, parts: Sequence[Part]) -> None:
        if not parts:
            raise CompileError(f"collision: '{name}' has no geometry to measure distances to")
        self.name, self.frame, self.parts = name, frame, list(parts)
        #: whether each part sits at its frame's origin (no product of placements)
        self.at_origin = [place.isIdentity() for _, place in self.parts]


def _shape_geometry(kind: str, size: Sequence[float]) -> Any:
    import coal

    if kind == "box":
        return coal.Box(*[float(x) for x in size])
    if kind == "sphere":
        return coal.Sphere(float(size[0]))
    if kind == "cylinder":
        return coal.Cylinder(float(size[0]), float(size[1]))
    if kind == "capsule":
        return coal.Capsule(float(size[0]), float(size[1]))
    raise CompileError(f"collision: unsupported shape '{kind}'")  # pragma: no cover


def _mesh_geometry(path: str, scale: Sequence[float]) -> Any:
    import coal

    bvh = coal.MeshLoader().load(path, np.asarray(scale, dtype=float))
    # the hull by qhull ("Qt": triangulated facets); buildConvexRepresentation keeps the
    # mesh's own triangles, on which GJK's warm-started hill-climbing support stops at a
    # local maximum: the distance then depended on the state measured before (70 or
    # 85 mm at one state of reach_around.toml's forearm)
    bvh.buildConvexHull(False, "Qt")
    return bvh.convex


def robot_body(robot: Any, name: str, declared: DeclaredShape | None) -> Body:
    """The geometry of robot body ``name``: the declared shape, else its URDF's."""
    if declared is not None:
        import pinocchio as pin  # lazily: validation imports the kinds, not Pinocchio

        place = pin.SE3(rpy_to_matrix(*declared.rpy), np.asarray(declared.position, dtype=float))
        if declared.sphere is not None:
            return Body(name, name, [(_shape_geometry("sphere", [declared.sphere]), place)])
        cap = declared.capsule or {}
        geom = _shape_geometry("capsule", [cap["radius"], cap["length"]])
        return Body(name, name, [(geom, place)])
    parts: list[Part] = []
    for shape in robot.collision_shapes(name):
        if shape.kind == "mesh":
            path = robot.packages.resolve(shape.mesh, robot.urdf_path)
            parts.append((_mesh_geometry(str(path), shape.size), shape.placement))
        else:
            parts.append((_shape_geometry(shape.kind, shape.size), shape.placement))
    return Body(name, name, parts)


def world_body(obj: Any) -> Body:
    """A fixed world object (``lqpscen.spec.models.WorldObject``) as a body."""
    shape = obj.shape
    if shape.kind == "box":
        geom = _shape_geometry("box", shape.box)
    elif shape.kind == "sphere":
        geom = _shape_geometry("sphere", [shape.sphere])
    else:
        geom = _shape_geometry("cylinder", [shape.cylinder.radius, shape.cylinder.length])
    import pinocchio as pin  # lazily: validation imports the kinds, not Pinocchio

    place = pin.SE3(rpy_to_matrix(*obj.pose.rpy), np.asarray(obj.pose.position, dtype=float))
    return Body(obj.name, None, [(geom, place)])


class Collision(ConstraintTerm[None]):
    """The velocity dampers of listed body pairs (module docstring)."""

    def __init__(
        self,
        name: str,
        pairs: Sequence[tuple[Body, Body]],
        *,
        d_safe: float,
        d_influence: float,
        speed: float,
        reaction: float,
    ) -> None:
        import coal

        super().__init__(name)
        if not d_influence > d_safe >= 0:
            raise CompileError(f"constraint '{name}': need d_influence > d_safe ≥ 0")
        self.pairs = list(pairs)
        self.d_safe, self.d_influence = float(d_safe), float(d_influence)
        self.speed, self.reaction = float(speed), float(reaction)
        self._request = coal.DistanceRequest()
        self._result = coal.DistanceResult()
        self._none = np.zeros(3)
        self._solvers = [
            [[coal.ComputeDistance(ga, gb) for gb, _ in b.parts] for ga, _ in a.parts]
            for a, b in self.pairs
        ]
        #: each pair's distance (m) at the last fill
        self.distances = np.full(len(self.pairs), np.inf)
        #: the one distance solver of a pair of single geometries, else None
        self._single = [s[0][0] if len(s) == 1 and len(s[0]) == 1 else None for s in self._solvers]

    def declare(self, state: None = None) -> Declaration:
        return Declaration(inequalities=len(self.pairs))

    def constants(self, workspace: Workspace, rows: TermRows) -> None:
        rows.lower[...] = -1.0
        rows.upper[...] = 1.0

    def _closest(
        self, k: int, transforms: Callable[[Body], list[Any]], witnesses: bool = True
    ) -> tuple[float, FloatArray, FloatArray]:
        """Pair k's distance and (if ``witnesses``) its witness points (world), over its
        geometries; ``transforms(body)`` gives each part's coal transform this step."""
        a, b = self.pairs[k]
        Ta, Tb = transforms(a), transforms(b)
        res, req, solvers = self._result, self._request, self._solvers[k]
        best, best_ij = np.inf, (0, 0)
        for i, ta in enumerate(Ta):
            for j, tb in enumerate(Tb):
                d = float(solvers[i][j](ta, tb, req, res))
                if d < best:
                    best, best_ij = d, (i, j)
        if not witnesses:
            return best, self._none, self._none
        if len(Ta) * len(Tb) > 1:  # the last call was not the closest pair: redo it
            i, j = best_ij
            solvers[i][j](Ta[i], Tb[j], req, res)
        return best, res.getNearestPoint1().copy(), res.getNearestPoint2().copy()

    def distances_at(self, robot: Any) -> FloatArray:
        """Every pair's distance (m) with the robot as last updated."""
        transforms = _transforms(_placements(robot))
        return np.array([self._closest(k, transforms, False)[0] for k in range(len(self.pairs))])

    def fill(self, step: Step, rows: TermRows, state: None = None) -> None:
        robot, nv = step.robot, step.workspace.nv
        G = rows.G
        place = _placements(robot)
        transforms = _transforms(place)
        # every row void first (three calls), then the pairs within d_influence
        G[:, :nv] = 0.0
        rows.lower[...] = -1.0
        rows.upper[...] = 1.0
        res, req, d_in = self._result, self._request, self.d_influence
        distances = self.distances
        for k, (a, b) in enumerate(self.pairs):
            single = self._single[k]
            if single is not None:  # one geometry each (the usual case): one GJK call
                d = float(single(transforms(a)[0], transforms(b)[0], req, res))
            else:
                d = self._closest(k, transforms, False)[0]
            distances[k] = d
            if d >= d_in:
                continue
            pa = self._result.getNearestPoint1().copy()  # the last GJK call was this pair's
            pb = self._result.getNearestPoint2().copy()
            if len(a.parts) * len(b.parts) > 1:
                d, pa, pb = self._closest(k, transforms)
            gap = pa - pb
            norm = float(np.linalg.norm(gap))
            n = gap / norm if norm > 1e-9 else self._result.normal * -1.0
            J = np.zeros((3, nv))
            acc = np.zeros(3)
            for body, p, sign in ((a, pa, 1.0), (b, pb, -1.0)):
                if body.frame is None:
                    continue
                M = place(body.frame)
                local = M.rotation.T @ (p - M.translation)
                J += sign * robot.point_jacobian(body.frame, local)
                acc += sign * robot.point_drift(body.frame, local)
            row = n @ J
            d_dot = float(row @ robot.v[:nv]) if hasattr(robot, "v") else 0.0
            bound = -self.speed * (d - self.d_safe) / (self.d_influence - self.d_safe)
            G[k, :nv] = row
            rows.lower[k] = (bound - d_dot) / self.reaction - float(n @ acc)
            rows.upper[k] = np.inf


def _placements(robot: Any) -> Callable[[str | None], pin.SE3]:
    """World placements of frames for one step, each computed once (None: the world)."""
    import pinocchio as pin  # lazily: validation imports the kinds, not Pinocchio

    cache: dict[str | None, pin.SE3] = {None: pin.SE3.Identity()}
    model, data = robot.model, robot.data

    def place(frame: str | None) -> pin.SE3:
        M = cache.get(frame)
        if M is None:
            M = cache[frame] = pin.updateFramePlacement(model, data, robot.frame_id(frame))
        return M

    return place


def _transforms(place: Callable[[str | None], pin.SE3]) -> Callable[[Body], list[Any]]:
    """Each body's parts as coal transforms for one step, each built once."""
    import coal

    cache: dict[int, list[Any]] = {}

    def transforms(body: Body) -> list[Any]:
        out = cache.get(id(body))
        if out is None:
            M = place(body.frame)
            out = []
            for (_, part), origin in zip(body.parts, body.at_origin, strict=True):
                T = M if origin else M * part
                out.append(coal.Transform3s(T.rotation, T.translation))
            cache[id(body)] = out
        return out

    return transforms


def _names(scenario: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    fixed = {o.name: o for o in scenario.world.objects if o.fixed}
    free = {o.name: o for o in scenario.world.objects if not o.fixed}
    return fixed, free


def _check(spec: CollisionSpec, key: Key, checks: Checks) -> None:
    fixed, free = _names(checks.scenario)
    for i, pair in enumerate(spec.pairs):
        if pair[0] == pair[1]:
            checks.err((*key, "pairs", i), f"a body paired with itself ('{pair[0]}')")
        for j, name in enumerate(pair):
            if name in free:
                checks.err(
                    (*key, "pairs", i, j),
                    f"'{name}' is a free object: only robot bodies and fixed objects "
                    f"({', '.join(fixed) or 'none'}) are supported",
                )
            elif name in fixed:
                if j == 0:
                    checks.err((*key, "pairs", i, 0), "the first of a pair is a robot body")
            else:
                checks.frame((*key, "pairs", i, j), name)
    for body in spec.shapes:
        checks.frame((*key, "shapes", body), body)


def _build(name: str, spec: CollisionSpec, ctx: Any) -> Collision:
    robot, scenario = ctx.robot, ctx.scenario
    fixed, _ = _names(scenario)
    disabled: set[tuple[str, str]] = set()
    srdf = getattr(robot, "srdf", None)
    if srdf is not None:
        disabled = {tuple(sorted((a, b))) for a, b, _ in srdf.disabled_collisions}  # type: ignore[misc]
    bodies: dict[str, Body] = {}

    def body(n: str) -> Body:
        if n not in bodies:
            if n in fixed:
                bodies[n] = world_body(fixed[n])
            elif n in robot.body_names:
                bodies[n] = robot_body(robot, n, spec.shapes.get(n))
            else:
                raise CompileError(
                    f"constraint '{name}': {unknown_name('body', n, robot.body_names)}"
                )
        return bodies[n]

    pairs = [(body(a), body(b)) for a, b in spec.pairs if tuple(sorted((a, b))) not in disabled]
    if not pairs:
        raise CompileError(f"constraint '{name}': every listed pair is disabled by the SRDF")
    return Collision(
        name,
        pairs,
        d_safe=spec.d_safe,
        d_influence=spec.d_influence,
        speed=spec.speed,
        reaction=spec.reaction,
    )


def pair_names(term: Collision) -> list[tuple[str, str]]:
    """The (body, body) names of the term's pairs (those the SRDF left)."""
    return [(a.name, b.name) for a, b in term.pairs]


KIND = register_constraint_kind(
    ConstraintKind(name="collision", spec=CollisionSpec, build=_build, check=_check)
)
