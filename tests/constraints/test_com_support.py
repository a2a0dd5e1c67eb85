"""The com_support constraint: the CoM anticipated over h stays in the support polygon
of the active contacts shrunk by the margin, and only the active contacts count."""

from __future__ import annotations

import numpy as np

from lqpscen.constraints import ContactSpec
from lqpscen.constraints.com_support import ComSupport
from lqpscen.maths.hull import convex_hull
from lqpscen.model import Robot
from lqpscen.qp import Controller
from lqpscen.tasks import ComTask, Fixed, PostureTask

H, MARGIN = 0.15, 0.02


def _inside(point: np.ndarray, polygon: np.ndarray, margin: float) -> float:
    """Signed distance of ``point`` inside the CCW ``polygon`` (> 0 inside), minus margin."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    normals = np.stack((edges[:, 1], -edges[:, 0]), axis=1)
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    return float(np.min(np.einsum("ij,ij->i", normals, polygon) - normals @ point) - margin)


def _solve(robot: Robot, contacts: list[ContactSpec], terms: list, states=None):
    state = robot.standing_state({"l_knee": -0.5, "r_knee": -0.5, "l_hip_pitch": 0.25,
                                   "r_hip_pitch": 0.25, "l_ankle_pitch": -0.25,
                                   "r_ankle_pitch": -0.25})  # fmt: skip
    robot.update(state)
    c0 = robot.com().copy()
    com = ComTask("com", robot, Fixed(c0 + [0.4, 0.1, 0.0]), kp=200.0)  # far out
    posture = PostureTask("p", robot, Fixed(robot.joint_positions(state).copy()), kp=10.0)
    ctrl = Controller(robot, contacts, terms=terms)
    levels = [[(com.evaluate(robot, 0.0), 1.0), (posture.evaluate(robot, 0.0), 0.01)]]
    sol = ctrl.solve(state, levels, states)
    predicted = (
        robot.com()[:2]
        + H * robot.com_velocity()[:2]
        + 0.5 * H * H * (robot.com_jacobian()[:2] @ sol.vdot + robot.com_drift()[:2])
    )
    return sol, predicted


def _contacts(robot: Robot) -> list[ContactSpec]:
    out = []
    for body in ("l_foot", "r_foot"):
        cps = robot.contact_points(body)
        out.append(ContactSpec(body, cps.frame, cps.points))
    return out


def test_the_com_stays_in_the_shrunk_polygon(icub: Robot) -> None:
    contacts = _contacts(icub)
    free, p_free = _solve(icub, contacts, [])
    term = ComSupport("support", contacts, margin=MARGIN, horizon=H)
    held, p_held = _solve(icub, contacts, [term])
    points = np.concatenate(
        [c.points @ icub.frame_pose(c.frame).rotation.T + icub.frame_pose(c.frame).translation
         for c in contacts]
    )  # fmt: skip
    polygon = convex_hull(points)
    np.testing.assert_allclose(term.polygon, polygon)
    assert _inside(p_free, polygon, MARGIN) < -0.01  # unconstrained, the task takes it out
    assert _inside(p_held, polygon, MARGIN) > -1e-6  # on or inside the shrunk edge
    assert _inside(p_held, polygon, MARGIN) < 1e-3  # pressed against it by the task
    assert held.levels[0].status == "solved"


def test_only_active_contacts_make_the_polygon(icub: Robot) -> None:
    """The points are those of the contacts whose force block is in the layout."""
    from types import SimpleNamespace

    contacts = _contacts(icub)
    term = ComSupport("support", contacts, margin=MARGIN, horizon=H)
    icub.update(icub.standing_state({}))
    left = contacts[0]
    pose = icub.frame_pose(left.frame)
    only_left = SimpleNamespace(blocks={"vdot": slice(0, icub.nv), "f/l_foot": slice(0, 12)})
    np.testing.assert_allclose(
        term.support_points(icub, only_left),  # type: ignore[arg-type]
        left.points @ pose.rotation.T + pose.translation,
    )
    none = SimpleNamespace(blocks={"vdot": slice(0, icub.nv)})
    assert term.support_points(icub, none).shape == (0, 3)  # type: ignore[arg-type]
