"""The collision constraint: coal's distances against closed forms, the damper row's
Jacobian against finite differences of the distance, the damper bound in a solved QP,
and the SRDF's disabled pairs left out."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.constraints.base import TermRows
from lqpscen.constraints.collision import Body, Collision, DeclaredShape, _build, robot_body
from lqpscen.errors import CompileError
from lqpscen.model import Robot, State
from lqpscen.spec.models import WorldObject

SPHERE = DeclaredShape(sphere=0.05, position=[0.07, 0.0, 0.04])


def _pole(x: float, y: float) -> Body:
    from lqpscen.constraints.collision import world_body

    obj = WorldObject.model_validate(
        {"name": "pole", "shape": {"cylinder": {"radius": 0.02, "length": 2.0}},
         "fixed": True, "pose": {"position": [x, y, 0.5]}}
    )  # fmt: skip
    return world_body(obj)


def _term(icub: Robot, pairs: list[tuple[Body, Body]], **kw: Any) -> Collision:
    args = {"d_safe": 0.02, "d_influence": 0.5, "speed": 0.3, "reaction": 0.02, **kw}
    return Collision("c", pairs, **args)


def _rows(term: Collision, nv: int) -> TermRows:
    m = len(term.pairs)
    return TermRows(
        np.zeros((0, nv)), np.zeros(0), np.zeros((m, nv)), np.zeros(m), np.zeros(m),
        np.zeros((nv, 0)), slice(0, 0),
    )  # fmt: skip


def test_distance_of_a_sphere_to_a_pole_is_the_closed_form(icub: Robot) -> None:
    state = icub.standing_state({})
    icub.update(state)
    M = icub.frame_pose("l_hand")
    centre = M.rotation @ np.array(SPHERE.position) + M.translation
    term = _term(icub, [(robot_body(icub, "l_hand", SPHERE), _pole(0.4, 0.3))])
    expected = np.hypot(centre[0] - 0.4, centre[1] - 0.3) - 0.02 - 0.05
    np.testing.assert_allclose(term.distances_at(icub), [expected], atol=1e-6)


def test_the_row_is_the_distance_rate(icub: Robot, random_state: Any) -> None:
    """G dq = d(q ⊕ dq) − d(q) to first order (two declared spheres: a smooth distance);
    within d_influence the row is a lower bound."""
    hand = robot_body(icub, "l_hand", SPHERE)
    head = robot_body(icub, "head", DeclaredShape(sphere=0.06))
    term = _term(icub, [(hand, head)], d_influence=5.0)
    for seed in (0, 1):
        s = random_state(icub, seed)
        icub.update(s)
        rows = _rows(term, icub.nv)
        step = SimpleNamespace(robot=icub, workspace=SimpleNamespace(nv=icub.nv))
        term.fill(step, rows)  # type: ignore[arg-type]
        d0 = term.distances[0]
        dq = np.random.default_rng(seed).normal(size=icub.nv)
        eps = 1e-6
        plus = State(pin.integrate(icub.model, s.q, dq * eps), s.v)
        minus = State(pin.integrate(icub.model, s.q, -dq * eps), s.v)
        icub.update(plus)
        dp = term.distances_at(icub)[0]
        icub.update(minus)
        dm = term.distances_at(icub)[0]
        np.testing.assert_allclose(rows.G[0] @ dq, (dp - dm) / (2 * eps), atol=1e-6)
        assert d0 < 5.0 and np.isfinite(rows.lower[0]) and np.isinf(rows.upper[0])


def test_a_pair_beyond_influence_has_a_void_row(icub: Robot) -> None:
    icub.update(icub.standing_state({}))
    term = _term(icub, [(robot_body(icub, "l_hand", SPHERE), _pole(3.0, 3.0))])
    rows = _rows(term, icub.nv)
    term.fill(SimpleNamespace(robot=icub, workspace=SimpleNamespace(nv=icub.nv)), rows)  # type: ignore[arg-type]
    assert not rows.G.any() and rows.lower[0] == -1.0 and rows.upper[0] == 1.0


def test_the_controller_keeps_the_damper(icub: Robot) -> None:
    """A hand task driving the hand into a pole at speed: the solved v̇ meets the row."""
    from lqpscen.constraints import ContactSpec
    from lqpscen.qp import Controller
    from lqpscen.tasks import ComTask, Fixed, FramePositionTask, PostureTask

    state = icub.standing_state({"l_knee": -0.5, "r_knee": -0.5, "l_hip_pitch": 0.25,
                                  "r_hip_pitch": 0.25, "l_ankle_pitch": -0.25,
                                  "r_ankle_pitch": -0.25})  # fmt: skip
    icub.update(state)
    p = icub.frame_pose("l_hand").translation
    term = _term(icub, [(robot_body(icub, "l_hand", SPHERE), _pole(p[0] - 0.25, p[1]))],
                 d_influence=0.4)  # fmt: skip
    feet = [ContactSpec(b, icub.contact_points(b).frame, icub.contact_points(b).points)
            for b in ("l_foot", "r_foot")]  # fmt: skip
    ctrl = Controller(icub, feet, terms=[term])
    hand = FramePositionTask("h", icub, Fixed(p - [0.5, 0, 0]), frame="l_hand", kp=400.0)
    com = ComTask("c", icub, Fixed(icub.com().copy()), kp=20.0)
    post = PostureTask("p", icub, Fixed(icub.joint_positions(state).copy()), kp=5.0)
    levels = [[(com.evaluate(icub, 0.0), 10.0), (hand.evaluate(icub, 0.0), 1.0),
               (post.evaluate(icub, 0.0), 0.01)]]  # fmt: skip
    sol = ctrl.solve(state, levels)
    free = Controller(icub, feet).solve(state, levels)
    rows = _rows(term, icub.nv)
    term.fill(SimpleNamespace(robot=icub, workspace=SimpleNamespace(nv=icub.nv)), rows)  # type: ignore[arg-type]
    assert rows.G[0] @ sol.vdot >= rows.lower[0] - 1e-6
    assert rows.G[0] @ free.vdot < rows.lower[0] - 1.0  # the task alone would violate it


def test_srdf_disabled_pairs_are_left_out(icub: Robot, monkeypatch: pytest.MonkeyPatch) -> None:
    from lqpscen.constraints.collision import CollisionSpec

    monkeypatch.setattr(
        icub, "srdf", SimpleNamespace(disabled_collisions=(("head", "l_hand", "Never"),))
    )
    spec = CollisionSpec.model_validate(
        {"kind": "collision", "pairs": [["l_hand", "head"], ["l_hand", "chest"]]}
    )
    ctx = SimpleNamespace(robot=icub, scenario=SimpleNamespace(world=SimpleNamespace(objects=[])))
    term = _build("c", spec, ctx)
    assert [(a.name, b.name) for a, b in term.pairs] == [("l_hand", "chest")]
    only = CollisionSpec.model_validate({"kind": "collision", "pairs": [["head", "l_hand"]]})
    with pytest.raises(CompileError, match="disabled by the SRDF"):
        _build("c", only, ctx)


def _hull_distance_2d(points: np.ndarray, centre: np.ndarray) -> float:
    """Distance (m) from ``centre`` to the convex hull of 2-D ``points`` (0 inside)."""
    from scipy.spatial import ConvexHull

    hull = points[ConvexHull(points).vertices]
    best = np.inf
    inside = True
    for a, b in zip(hull, np.roll(hull, -1, axis=0), strict=True):
        ab, ac = b - a, centre - a
        inside &= ab[0] * ac[1] - ab[1] * ac[0] >= 0.0  # counter-clockwise hull
        s = np.clip(ac @ ab / (ab @ ab), 0.0, 1.0)
        best = min(best, float(np.linalg.norm(ac - s * ab)))
    return 0.0 if inside else best


def test_a_mesh_is_its_convex_hull_whatever_was_measured_before(icub: Robot) -> None:
    """The forearm's mesh against a vertical pole that covers its height: the distance is
    the pole centre's distance to the hull of the mesh vertices projected on the ground,
    minus the radius, computed independently, at every pole position — in either order
    (a warm-started GJK on the mesh's own graph, not its hull, gave 70 or 85 mm at one
    state depending on the state before)."""
    state = icub.standing_state({})
    icub.update(state)
    import coal

    body = robot_body(icub, "l_forearm", None)
    (shape,) = icub.collision_shapes("l_forearm")
    mesh = coal.MeshLoader().load(
        str(icub.packages.resolve(shape.mesh, icub.urdf_path)), np.asarray(shape.size, dtype=float)
    )
    M = icub.frame_pose("l_forearm") * shape.placement
    verts = np.asarray(mesh.vertices()) @ M.rotation.T + M.translation  # the mesh's own
    lo, hi = verts[:, :2].min(axis=0), verts[:, :2].max(axis=0)
    mid = 0.5 * (lo + hi)
    radius = 0.5 * float(np.linalg.norm(hi - lo)) + 0.03  # a ring clear of the forearm
    angles = np.linspace(0.0, 2 * np.pi, 12, endpoint=False)
    positions = [mid + radius * np.array([np.cos(a), np.sin(a)]) for a in angles]
    expected = [_hull_distance_2d(verts[:, :2], p) - 0.02 for p in positions]
    terms = [_term(icub, [(body, _pole(*p))]) for p in positions]
    rng = np.random.default_rng(0)
    for order in (range(12), range(11, -1, -1), rng.permutation(12)):
        for i in order:
            d = terms[i].distances_at(icub)[0]
            assert expected[i] > 0.0  # the pole is clear of the forearm
            np.testing.assert_allclose(d, expected[i], atol=1e-6)
