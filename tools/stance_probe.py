"""Every simulator step of a stance foot in DART: its pose, its sole corners' depths and
velocities, its contacts and their forces, and where its height and yaw changes come from.

    uv run python tools/stance_probe.py [SCENARIO] --from T0 --to T1 [--foot l_foot]
        [--world NAME] [--every N] [--json]

The scenario runs as ``lqpscen run`` would (to ``T1``); from ``T0`` on, each DART step
(``World.step``) of the foot body ``--foot`` is recorded. ``--world`` applies one of
``tools/dart_contact_study.py``'s variants (a change of the DART world) to the run.

Per step ``k → k+1`` (positions ``q_k → q_{k+1}``, velocities ``v_k → v_{k+1}``; ``Δt``
the simulation step), for each corner ``c`` of the foot's collision box's bottom face
(world coordinates, the ground ``z = h``):

- ``depth_c = h − z_c(q_{k+1})`` (µm; > 0 penetrating);
- ``Δz_c = z_c(q_{k+1}) − z_c(q_k)``, split into the first-order part ``Δt · ż_c`` with
  ``ż_c`` the corner's vertical velocity at ``(q_k, v_{k+1})`` — the velocity DART's
  contact constraint acts on (``v_n ≥ 0`` at the positions the contacts were found at)
  — and the rest, ``Δz_c − Δt ż_c``: what DART's position integration adds beyond the
  constrained velocity (second order in ``Δt``);
- the same split for the foot's yaw (rotation about the vertical, mrad);
- the corner's horizontal velocity at ``(q_k, v_{k+1})`` (slip, mm/s);
- the foot's contacts from the step's collision result: count, each one's depth and
  normal / tangential force, and whether a tangential component is at DART's friction
  box ``|f_t,i| = μ f_n`` (DART caps each of its two tangent directions separately).

The foot's pose is recomputed from ``q_k`` and ``v_{k+1}`` on a clone of the robot
skeleton (``Skeleton.integratePositions``), which checks that nothing but the integration
of ``v_{k+1}`` moved it (``integration check``: the clone's ``q_{k+1}`` against DART's,
largest coordinate difference). It is 0 unless some contact is deeper than the error
allowance: DART's split impulse then adds its position correction, which the "rest"
above then includes.
Summary lines give, over the window, the rates (mean per second) of the foot's rise and
yaw, of their first-order and integration parts, and the steps where a corner left the
contact set.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from dart_contact_study import VARIANTS  # noqa: E402

from lqpscen import api  # noqa: E402
from lqpscen.sim import dart_contact, dartsim  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def sole_corners(body: Any) -> np.ndarray:
    """The four bottom corners (4, 3) of ``body``'s box collision shape, in the body's
    frame: the four lowest in the world at the body's current pose."""
    corners: list[np.ndarray] = []
    for i in range(body.getNumShapeNodes()):
        node = body.getShapeNode(i)
        shape = node.getShape()
        if not hasattr(shape, "getSize") or node.getCollisionAspect() is None:
            continue
        half = 0.5 * np.asarray(shape.getSize())
        tf = node.getRelativeTransform()
        rot, pos = np.asarray(tf.rotation()), np.asarray(tf.translation())
        corners.extend(
            pos + rot @ (half * np.array([sx, sy, sz]))
            for sx in (-1, 1)
            for sy in (-1, 1)
            for sz in (-1, 1)
        )
    if len(corners) != 8:
        raise SystemExit(
            f"{body.getName()}: expected one box collision shape, found {len(corners) // 8}"
        )
    local = np.array(corners)
    world_rot = np.asarray(body.getWorldTransform().rotation())
    return local[np.argsort((local @ world_rot.T)[:, 2])[:4]]


def _yaw(rotation: np.ndarray) -> float:
    return math.atan2(rotation[1, 0], rotation[0, 0])


class Probe:
    """Records every DART step of one foot inside ``[t0, t1]`` (module docstring)."""

    def __init__(self, sim: Any, foot: str, t0: float, t1: float) -> None:
        self.sim = sim
        self.t0, self.t1 = t0, t1
        self.skel = sim.robot_skeleton
        self.body = self.skel.getBodyNode(foot)
        if self.body is None:
            raise SystemExit(f"no robot body {foot!r}")
        self.corners = sole_corners(self.body)
        self.clone = self.skel.clone()
        self.clone.setGravity(self.skel.getGravity())
        self.cbody = self.clone.getBodyNode(foot)
        self.ground = sim._settings.ground_height
        self.friction = min(
            sim._settings.ground_friction,
            float(self.body.getShapeNode(0).getDynamicsAspect().getFrictionCoeff())
            if self.body.getShapeNode(0).getDynamicsAspect() is not None
            else 1.0,
        )
        self.rows: list[dict[str, Any]] = []

    def _world_corners(self, body: Any) -> np.ndarray:
        tf = body.getWorldTransform()
        return np.asarray(tf.translation()) + self.corners @ np.asarray(tf.rotation()).T

    def step(self) -> None:
        """One ``World.step`` with the foot recorded around it."""
        sim, world = self.sim, self.sim._world
        t = sim.time
        if not (self.t0 <= t + 1e-12 <= self.t1):
            world.step(False)
            return
        q0 = self.skel.getPositions().copy()
        v0 = self.skel.getVelocities().copy()
        tf0 = self.body.getWorldTransform()
        z0 = self._world_corners(self.body)[:, 2]
        yaw0 = _yaw(np.asarray(tf0.rotation()))
        # the unconstrained velocity: forward dynamics of the clone at (q_k, v_k, τ)
        clone = self.clone
        clone.setPositions(q0)
        clone.setVelocities(v0)
        clone.setForces(self.skel.getForces())
        clone.computeForwardDynamics()
        v_free = v0 + sim.time_step * clone.getAccelerations()
        clone.setVelocities(v_free)
        free_vel = np.array([self.cbody.getLinearVelocity(c) for c in self.corners])

        world.step(False)

        q1 = self.skel.getPositions().copy()
        v1 = self.skel.getVelocities().copy()
        tf1 = self.body.getWorldTransform()
        z1 = self._world_corners(self.body)[:, 2]
        yaw1 = _yaw(np.asarray(tf1.rotation()))
        # the constrained velocity at the positions the contacts were found at
        clone.setPositions(q0)
        clone.setVelocities(v1)
        vel = np.array([self.cbody.getLinearVelocity(c) for c in self.corners])
        omega = np.asarray(self.cbody.getAngularVelocity())
        clone.integratePositions(sim.time_step)
        integration_error = float(np.max(np.abs(clone.getPositions() - q1)))
        dt = sim.time_step
        contacts = []
        for s in sim.contacts():
            if s.body != self.body.getName():
                continue
            n = np.array([0.0, 0.0, 1.0])
            fn = float(s.force @ n)
            ft = s.force - fn * n
            contacts.append(
                {
                    "point": s.point.tolist(),
                    "depth_um": 1e6 * (self.ground - float(s.point[2])),
                    "fn": fn,
                    "ft": float(np.linalg.norm(ft)),
                    "ft_max_axis": float(np.max(np.abs(ft[:2]))),
                }
            )
        mu = self.friction
        self.rows.append(
            {
                "t": sim.time + dt,
                "foot_z_um": 1e6 * float(np.asarray(tf1.translation())[2]),
                "yaw_mrad": 1e3 * yaw1,
                "depth_um": (1e6 * (self.ground - z1)).tolist(),
                "dz_um": (1e6 * (z1 - z0)).tolist(),
                "dz_first_um": (1e6 * dt * vel[:, 2]).tolist(),
                "dz_rest_um": (1e6 * (z1 - z0 - dt * vel[:, 2])).tolist(),
                "dyaw_urad": 1e6 * (yaw1 - yaw0),
                "dyaw_first_urad": 1e6 * dt * float(omega[2]),
                "slip_mm_s": (1e3 * np.linalg.norm(vel[:, :2], axis=1)).tolist(),
                "vz_free_mm_s": (1e3 * free_vel[:, 2]).tolist(),
                "vz_mm_s": (1e3 * vel[:, 2]).tolist(),
                "n_contacts": len(contacts),
                "fn_total": sum(c["fn"] for c in contacts),
                "at_friction_box": sum(
                    c["ft_max_axis"] >= mu * c["fn"] * (1 - 1e-6) and c["fn"] > 1e-9
                    for c in contacts
                ),
                "contacts": contacts,
                "integration_check": integration_error,
                "v_change": float(np.max(np.abs(v1 - v0))),
            }
        )


def run(scenario: Path, foot: str, t0: float, t1: float, world: str | None) -> list[dict[str, Any]]:
    change = VARIANTS[world][0] if world is not None else None
    if world is not None and VARIANTS[world][1] is not None:
        raise SystemExit(
            f"variant {world!r} changes the scenario text; only world changes are probed"
        )
    probes: list[Probe] = []
    original_init, original_step = dartsim.DartSimulator.__init__, dartsim.DartSimulator.step

    def init(self: Any, *args: Any, **kwargs: Any) -> None:
        original_init(self, *args, **kwargs)
        if change is not None:
            change(self._world)
        probes.append(Probe(self, foot, t0, t1))

    def step(self: Any, n: int = 1) -> None:
        if self._pushes:
            raise SystemExit("the probe does not handle pushes")
        probe = next(p for p in probes if p.sim is self)
        for _ in range(int(n)):
            probe.step()
            self._steps += 1

    dartsim.DartSimulator.__init__ = init  # type: ignore[method-assign]
    dartsim.DartSimulator.step = step  # type: ignore[method-assign]
    try:
        with tempfile.TemporaryDirectory() as tmp:
            api.run(scenario, Path(tmp) / "run", duration=t1)
    finally:
        dartsim.DartSimulator.__init__ = original_init  # type: ignore[method-assign]
        dartsim.DartSimulator.step = original_step  # type: ignore[method-assign]
        dart_contact.reset()
    return probes[-1].rows


def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Rates over the window (per second of simulation), and the steps where the foot's
    contact count fell."""
    if not rows:
        return {}
    span = rows[-1]["t"] - rows[0]["t"] + (rows[1]["t"] - rows[0]["t"] if len(rows) > 1 else 0.0)
    dz = np.array([r["dz_um"] for r in rows])
    first = np.array([r["dz_first_um"] for r in rows])
    rest = np.array([r["dz_rest_um"] for r in rows])
    drops = [
        (round(b["t"], 4), a["n_contacts"], b["n_contacts"])
        for a, b in zip(rows, rows[1:], strict=False)
        if b["n_contacts"] < a["n_contacts"]
    ]
    return {
        "span_s": span,
        "rise_um_s": float(dz.mean(axis=1).sum() / span),
        "rise_first_order_um_s": float(first.mean(axis=1).sum() / span),
        "rise_integration_um_s": float(rest.mean(axis=1).sum() / span),
        "corner_rise_integration_um_s": (rest.sum(axis=0) / span).tolist(),
        "yaw_mrad_s": float(sum(r["dyaw_urad"] for r in rows) / span * 1e-3),
        "yaw_first_order_mrad_s": float(sum(r["dyaw_first_urad"] for r in rows) / span * 1e-3),
        "largest_slip_mm_s": float(max(max(r["slip_mm_s"]) for r in rows)),
        "steps_at_friction_box": sum(r["at_friction_box"] > 0 for r in rows),
        "integration_check": float(max(r["integration_check"] for r in rows)),
        "contact_count_drops": drops,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", type=Path, nargs="?", default=ROOT / "scenarios/walk_flat.toml")
    parser.add_argument("--from", dest="t0", type=float, required=True)
    parser.add_argument("--to", dest="t1", type=float, required=True)
    parser.add_argument("--foot", default="l_foot")
    parser.add_argument("--world", choices=[k for k, v in VARIANTS.items() if v[1] is None])
    parser.add_argument("--every", type=int, default=1, help="print every N-th step")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    rows = run(args.scenario.resolve(), args.foot, args.t0, args.t1, args.world)
    if args.json:
        print(json.dumps({"rows": rows, "summary": summary(rows)}, indent=1))
        return 0
    print(
        "t (s)    n  fn (N)  depth c0..c3 (µm)            Δz rest c0..c3 (µm)          "
        "slip max (mm/s)  yaw (mrad)  Δyaw / first (µrad)  box"
    )
    for i, r in enumerate(rows):
        if i % args.every and not (i and r["n_contacts"] < rows[i - 1]["n_contacts"]):
            continue
        depth = " ".join(f"{d:6.2f}" for d in r["depth_um"])
        rest = " ".join(f"{d:+6.3f}" for d in r["dz_rest_um"])
        print(
            f"{r['t']:.4f} {r['n_contacts']:2d} {r['fn_total']:7.1f}  {depth}  {rest}  "
            f"{max(r['slip_mm_s']):7.3f}  {r['yaw_mrad']:9.4f}  "
            f"{r['dyaw_urad']:+7.3f} / {r['dyaw_first_urad']:+7.3f}  {r['at_friction_box']}"
        )
    for key, value in summary(rows).items():
        print(f"{key}: {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
