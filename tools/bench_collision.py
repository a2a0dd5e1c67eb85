"""Which collision detector is right for the iCub and its world, and what each costs.

For each of DART's collision detectors (ODE, FCL, DART's own, Bullet):

- **drop**: a fixed-base iCub (held by gravity compensation + joint PD) with a 3 kg
  sphere (r 4 cm), box (8 cm) or cylinder (r 4 cm, 8 cm long, axis vertical) dropped
  from 2 cm above its left forearm, left shoulder or head. ``stopped`` means the object
  never sank more than 5 mm into the body's collision meshes: the depth is measured
  independently of the detectors, as the highest triangle of the URDF's collision meshes
  straight under the object's centre minus the object's lowest point (the objects may
  then roll or slide off a round shoulder — that is not a failure). Also: the most
  contact points between the object and the robot in a step, and the cost of a step
  while they touch and while the object falls freely.
- **stand**: the floating-base iCub standing on the ground (8 sole corners) under a
  static controller for 0.6 s; the sole contacts of every step compared with FCL's
  (the detector of the golden traces): same count at every step, largest difference of
  a contact point and of a contact force, largest difference of the state; the cost of
  a step.

    uv run python tools/bench_collision.py [--detectors ode,fcl,dart,bullet]
        [--shapes sphere,box,cylinder] [--targets forearm,shoulder,head] [--json]

Prints a table (or one JSON document). Times are wall clock per simulator step (one
``world.step`` of 1 ms); ``p10`` beside the median because on a shared machine the low
percentile is the figure without preemption. Not a test: figures depend on the machine.
docs/simulation.md records a run of it.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import struct  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import dartpy as dart  # noqa: E402
import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

from lqpscen.api import validate  # noqa: E402
from lqpscen.errors import SimulationError  # noqa: E402
from lqpscen.model import Robot, State  # noqa: E402
from lqpscen.sim import Box, Cylinder, DartSimulator, SimSettings, Sphere, WorldObject  # noqa: E402

# Detectors the simulator offers are chosen through SimSettings; the others are swapped
# into the constraint solver after reset, for measurement only.
OFFERED = ("ode", "fcl")
OTHERS = {
    "dart": dart.collision.DARTCollisionDetector,
    "bullet": dart.collision.BulletCollisionDetector,
}
ARMS = {  # rad: the left forearm horizontal, pointing forward
    "l_shoulder_pitch": 0.0,
    "l_shoulder_roll": 0.35,
    "l_elbow": 1.5708,
    "r_shoulder_pitch": -0.4,
    "r_shoulder_roll": 0.4,
    "r_elbow": 0.7,
}
#: scenarios/stand.toml's standing posture (knees and hips bent, arms out)
STANDING = validate(
    Path(__file__).resolve().parents[1] / "scenarios" / "stand.toml"
).robot.initial_posture
TARGETS = {"forearm": "l_forearm", "shoulder": "l_shoulder_3", "head": "head"}
HALF = 0.04  # m, half height of every object
SHAPES = {
    "sphere": Sphere(HALF),
    "box": Box([2 * HALF, 2 * HALF, 2 * HALF]),
    "cylinder": Cylinder(HALF, 2 * HALF),
}
MASS = 3.0  # kg
LIFT = 1.0  # m, height of the fixed base's root
DROP = 0.02  # m, gap between the object and the body's top at release
SINK_LIMIT = 0.005  # m


# ---------------------------------------------------------------- collision meshes
_stl: dict[str, np.ndarray] = {}


def _read_stl(path: str) -> np.ndarray:
    """Triangles (n, 3, 3) of a binary STL file."""
    if path not in _stl:
        data = Path(path).read_bytes()
        count = struct.unpack("<I", data[80:84])[0]
        record = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
        _stl[path] = np.frombuffer(data, dtype=record, count=count, offset=84)["v"].astype(float)
    return _stl[path]


def robot_triangles(skel: Any) -> np.ndarray:
    """Every triangle of the robot's collision meshes, in the world (boxes are left out:
    the iCub's only boxes are its soles)."""
    out = []
    for body in skel.getBodyNodes():
        for i in range(body.getNumShapeNodes()):
            node = body.getShapeNode(i)
            shape = node.getShape()
            if isinstance(shape, dart.dynamics.MeshShape):
                transform = node.getWorldTransform()
                local = _read_stl(shape.getMeshPath()) * np.asarray(shape.getScale())
                out.append(local @ np.asarray(transform.rotation()).T + transform.translation())
    return np.concatenate(out)


def top_under(triangles: np.ndarray, x: float, y: float) -> float:
    """Height of the highest triangle crossing the vertical line through (x, y); -inf if none."""
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    e1, e2, w = b[:, :2] - a[:, :2], c[:, :2] - a[:, :2], np.array([x, y]) - a[:, :2]
    det = e1[:, 0] * e2[:, 1] - e2[:, 0] * e1[:, 1]
    ok = np.abs(det) > 1e-15
    det = np.where(ok, det, 1.0)
    u = (w[:, 0] * e2[:, 1] - e2[:, 0] * w[:, 1]) / det
    v = (e1[:, 0] * w[:, 1] - w[:, 0] * e1[:, 1]) / det
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1)
    if not hit.any():
        return -np.inf
    z = a[:, 2] + u * (b[:, 2] - a[:, 2]) + v * (c[:, 2] - a[:, 2])
    return float(z[hit].max())


# ---------------------------------------------------------------- simulators
def _use(sim: DartSimulator, detector: str) -> None:
    if detector in OTHERS:
        sim.world.getConstraintSolver().setCollisionDetector(OTHERS[detector]())


def _settings(detector: str, **kw: Any) -> SimSettings:
    return SimSettings(collision_detector=detector if detector in OFFERED else "ode", **kw)


class Drop:
    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.q0 = robot.state_from_posture(ARMS).q
        self.g0 = pin.computeGeneralizedGravity(robot.model, robot.data, self.q0).copy()
        self.placement = dart.math.Isometry3()
        self.placement.set_translation([0.0, 0.0, LIFT])
        probe = self._sim([], "ode")
        self.triangles = robot_triangles(probe.robot_skeleton)
        self.centres = {}
        for name, link in TARGETS.items():
            node = probe.robot_skeleton.getBodyNode(link).getShapeNode(0)
            box = node.getShape().getBoundingBox()
            transform = node.getWorldTransform()
            centre = 0.5 * (np.asarray(box.getMin()) + np.asarray(box.getMax()))
            self.centres[name] = np.asarray(transform.rotation()) @ centre + transform.translation()
        probe.close()

    def _sim(self, objects: list[WorldObject], detector: str) -> DartSimulator:
        sim = DartSimulator(
            self.robot.urdf_path,
            floating_base=False,
            objects=objects,
            settings=_settings(detector, ground=False),
            joint_names=self.robot.joint_names,
        )
        sim.robot_skeleton.getRootJoint().setTransformFromParentBodyNode(self.placement)
        sim.reset(State(self.q0, np.zeros(self.robot.nv)))
        _use(sim, detector)
        return sim

    def run(self, detector: str, shape: str, target: str, steps: int = 300) -> dict[str, Any]:
        x, y, _ = self.centres[target]
        offsets = np.linspace(-HALF, HALF, 7)
        top = max(top_under(self.triangles, x + dx, y + dy) for dx in offsets for dy in offsets)
        obj = WorldObject("thing", SHAPES[shape], MASS, [x, y, top + HALF + DROP])
        try:
            sim = self._sim([obj], detector)
        except SimulationError as exc:
            return {"error": str(exc)}
        sink, most, touching, free, first = 0.0, 0, [], [], None
        kp, kd = 300.0, 3.0
        for k in range(steps):
            state = sim.state()
            sim.set_torques(self.g0 + kp * (self.q0 - state.q) - kd * state.v)
            t0 = time.perf_counter()
            sim.step(1)
            elapsed = time.perf_counter() - t0
            on_robot = [c for c in sim.contacts() if c.other == "thing"]
            (touching if on_robot else free).append(elapsed)
            most = max(most, len(on_robot))
            if on_robot and first is None:
                first = k
            if k % 5 == 4 or k == steps - 1:
                p = sim.object_pose("thing")[0]
                surface = top_under(robot_triangles(sim.robot_skeleton), p[0], p[1])
                if np.isfinite(surface):
                    sink = max(sink, surface - (p[2] - HALF))
        final = sim.object_pose("thing")[0]
        load = -sum(float(c.force[2]) for c in sim.contacts() if c.other == "thing")
        sim.close()
        return {
            "stopped": bool(sink < SINK_LIMIT),
            "max_sink_mm": 1e3 * sink,
            "max_contacts": most,
            "first_contact_ms": first,
            "final_height_above_top_mm": 1e3 * (final[2] - HALF - top),
            "load_on_robot_N": load,
            "step_ms_touching": _ms(touching),
            "step_ms_free": _ms(free),
        }


def _ms(times: list[float]) -> dict[str, float] | None:
    if not times:
        return None
    t = 1e3 * np.asarray(times)
    return {"median": float(np.median(t)), "p10": float(np.percentile(t, 10))}


def _static_torques(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Joint torques of static equilibrium on the sole corners (least-norm forces)."""
    model, data = robot.model, robot.data
    g = pin.computeGeneralizedGravity(model, data, q).copy()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    rows = []
    for body in ("l_foot", "r_foot"):
        cps = robot.contact_points(body)
        fid = model.getFrameId(cps.frame)
        jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        rotation = data.oMf[fid].rotation
        rows.extend(jac[:3] - pin.skew(rotation @ p) @ jac[3:] for p in cps.points)
    jc = np.vstack(rows)
    f = np.linalg.lstsq(jc[:, :6].T, g[:6], rcond=None)[0]
    return np.asarray(g[6:] - jc[:, 6:].T @ f)


def stand(robot: Robot, detector: str, steps: int = 600) -> dict[str, Any]:
    start = robot.standing_state(STANDING, ground_height=0.0)
    tau0, joints0 = _static_torques(robot, start.q), start.q[7:].copy()
    sim = DartSimulator(
        robot.urdf_path,
        floating_base=True,
        settings=_settings(detector, ground_friction=0.7),
        joint_names=robot.joint_names,
    )
    sim.reset(start)
    _use(sim, detector)
    times, record = [], []
    for _ in range(steps):
        state = sim.state()
        sim.set_torques(tau0 + 300.0 * (joints0 - state.q[7:]) - 3.0 * state.v[6:])
        t0 = time.perf_counter()
        sim.step(1)
        times.append(time.perf_counter() - t0)
        contacts = sim.contacts()
        points = np.array([c.point for c in contacts]).reshape(-1, 3)
        forces = np.array([c.force for c in contacts]).reshape(-1, 3)
        final = sim.state()
        record.append((points, forces, np.concatenate([final.q, final.v])))
    sim.close()
    return {"times": times, "record": record}


def _matched(a: tuple[Any, ...], b: tuple[Any, ...]) -> tuple[float, float]:
    """Largest distance from a contact point of ``a`` to the nearest of ``b``, and largest
    difference of the forces at points so matched (the sole corners are 7 cm apart)."""
    distance = np.linalg.norm(a[0][:, None, :] - b[0][None, :, :], axis=2)
    nearest = distance.argmin(axis=1)
    return float(distance.min(axis=1).max()), float(np.abs(a[1] - b[1][nearest]).max())


def compare_soles(run: dict[str, Any], reference: dict[str, Any]) -> dict[str, Any]:
    """Step by step against the reference: the steps whose contact count differs, and over
    the others the largest difference of a contact point and of a contact force, and the
    largest state difference over all steps."""
    pairs = list(zip(run["record"], reference["record"], strict=True))
    matched = [_matched(a, b) for a, b in pairs if len(a[0]) == len(b[0]) and len(a[0])]
    return {
        "counts": sorted({len(a[0]) for a, _ in pairs}),
        "steps": len(pairs),
        "steps_with_another_count": sum(len(a[0]) != len(b[0]) for a, b in pairs),
        "max_point_difference_um": 1e6 * max((m[0] for m in matched), default=0.0),
        "max_force_difference_N": max((m[1] for m in matched), default=0.0),
        "max_state_difference": max(float(np.abs(a[2] - b[2]).max()) for a, b in pairs),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--detectors", default="ode,fcl,dart,bullet")
    parser.add_argument("--shapes", default=",".join(SHAPES))
    parser.add_argument("--targets", default=",".join(TARGETS))
    parser.add_argument("--no-stand", action="store_true", help="skip the standing runs")
    parser.add_argument("--no-drop", action="store_true", help="skip the drops")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    detectors = args.detectors.split(",")
    unknown = [d for d in detectors if d not in OFFERED and d not in OTHERS]
    if unknown:
        parser.error(f"unknown detector(s) {unknown} (valid: {', '.join([*OFFERED, *OTHERS])})")
    report: dict[str, Any] = {"drop": {}, "stand": {}}
    if not args.no_drop:
        drop = Drop(Robot.icub(floating_base=False))
        for detector in detectors:
            for shape in args.shapes.split(","):
                for target in args.targets.split(","):
                    result = drop.run(detector, shape, target)
                    report["drop"][f"{detector} {shape} {target}"] = result
                    if not args.json:
                        print(_drop_line(detector, shape, target, result), flush=True)
    if not args.no_stand:
        robot = Robot.icub()
        reference = stand(robot, "fcl")
        for detector in detectors:
            run = reference if detector == "fcl" else stand(robot, detector)
            result = {"step_ms": _ms(run["times"]), **compare_soles(run, reference)}
            report["stand"][detector] = result
            if not args.json:
                print(_stand_line(detector, result), flush=True)
    if args.json:
        json.dump(report, sys.stdout, indent=1)
        print()
    return 0


def _fmt(ms: dict[str, float] | None) -> str:
    return "-" if ms is None else f"{ms['median']:.3f} (p10 {ms['p10']:.3f})"


def _drop_line(detector: str, shape: str, target: str, r: dict[str, Any]) -> str:
    head = f"drop  {detector:6s} {shape:8s} {target:8s}"
    if "error" in r:
        return f"{head} ERROR {r['error']}"
    return (
        f"{head} {'stopped' if r['stopped'] else 'PASSED THROUGH'}: sank {r['max_sink_mm']:.1f} mm, "
        f"<= {r['max_contacts']} contacts, load at end {r['load_on_robot_N']:.1f} N, "
        f"ms/step touching {_fmt(r['step_ms_touching'])} free {_fmt(r['step_ms_free'])}"
    )


def _stand_line(detector: str, r: dict[str, Any]) -> str:
    return (
        f"stand {detector:6s} ms/step {_fmt(r['step_ms'])}; contacts per step {r['counts']}; "
        f"vs FCL: count differs in {r['steps_with_another_count']} of {r['steps']} steps, "
        f"points <= {r['max_point_difference_um']:.3g} um, forces <= "
        f"{r['max_force_difference_N']:.3g} N, state <= {r['max_state_difference']:.3g}"
    )


if __name__ == "__main__":
    raise SystemExit(main())
