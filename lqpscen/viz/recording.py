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
    world/contacts/<name>/qp_force    (:data:`FORCE_SCALE` m per N)
    world/closures/<name>             Arrows3D per step: closure force at the frame named
                                      by the ``closures`` metadata (JSON ``{closure: frame}``)
    plots/tau/<joint>                 Scalars (N·m)
    plots/task/<name>/error|weight    Scalars
    plots/com/x|y|z, plots/zmp/x|y    Scalars (m)
    plots/contact/<name>/fz           Scalars (N)
    plots/solver/<name>               Scalars (status, iterations, solve_ms, step_ms)
    events                            TextLog at each fired event

Meshes: the URDF is parsed here (ElementTree) rather than through
``rr.log_file_from_path``, which resolves ``package://`` only through
``ROS_PACKAGE_PATH``, and rather than Pinocchio's geometry loader, which builds
collision structures for every mesh (2.6 s for the iCub) that a recording does
not need. ``package://<pkg>/<rest>`` is looked up as ``<dir>/<pkg>/<rest>`` and,
when ``<dir>`` is itself named ``<pkg>``, as ``<dir>/<rest>``, in the given
package directories and then in every ancestor of the URDF's directory (which
finds icub-models' meshes without configuration). Link poses come from
Pinocchio's forward kinematics of the URDF's kinematic model.

Bulk data goes through ``send_columns`` (one call per entity for the whole
run); the file is written to a temporary name and renamed.
"""

from __future__ import annotations

import json
import os
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr
from numpy.typing import NDArray

from lqpscen.errors import ModelError, TraceError
from lqpscen.trace.columns import contact_points_of, names_with
from lqpscen.trace.diff import DiffReport
from lqpscen.trace.reader import Trace
from lqpscen.trace.writer import atomic_replace_path

#: Length of a force arrow per newton of force (m/N): the iCub's weight (~330 N) is 0.33 m.
FORCE_SCALE = 1e-3

TIMELINE = "sim_time"

_SIM_COLOR = (230, 80, 40, 255)
_QP_COLOR = (40, 140, 230, 255)


# --- URDF visuals -----------------------------------------------------------------


@dataclass(frozen=True)
class Visual:
    """One ``<visual>`` of a link: pose in the link frame, and a mesh file or a primitive."""

    link: str
    origin: NDArray[np.float64]  # 4×4 homogeneous transform, link frame → visual frame
    mesh: Path | None
    scale: tuple[float, ...]  # 3 factors
    primitive: tuple[str, tuple[float, ...]] | None  # box (size), cylinder (r, l), sphere (r,)
    color: tuple[float, ...] | None  # rgba in [0, 1]


def _floats(text: str | None, n: int, default: float) -> tuple[float, ...]:
    """``n`` floats from a URDF attribute, or ``default`` n times when absent or malformed."""
    if not text:
        return (default,) * n
    values = tuple(float(x) for x in text.split())
    return values if len(values) == n else (default,) * n


def _rpy_matrix(r: float, p: float, y: float) -> NDArray[np.float64]:
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    # URDF: R = Rz(yaw) · Ry(pitch) · Rx(roll)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def resolve_uri(uri: str, urdf_path: Path, package_dirs: Sequence[Path]) -> Path:
    """A mesh file of the URDF as a path (see the module docstring for the search order)."""
    if uri.startswith("file://"):
        path = Path(uri[len("file://") :])
        candidates = [path if path.is_absolute() else urdf_path.parent / path]
    elif uri.startswith("package://"):
        pkg, _, rest = uri[len("package://") :].partition("/")
        dirs = [*package_dirs, *urdf_path.resolve().parent.parents]
        candidates = []
        for d in dirs:
            candidates.append(Path(d) / pkg / rest)
            if Path(d).name == pkg:
                candidates.append(Path(d) / rest)
    else:
        candidates = [urdf_path.parent / uri]
    for c in candidates:
        if c.is_file():
            return c
    searched = ", ".join(str(d) for d in package_dirs) or "(none given)"
    raise ModelError(
        f"{urdf_path}: mesh '{uri}' not found (package directories: {searched}, and the "
        "URDF's ancestors)"
    )


def parse_visuals(urdf_path: Path, package_dirs: Sequence[Path] = ()) -> list[Visual]:
    """Every ``<visual>`` of every link of ``urdf_path``, meshes resolved to files."""
    try:
        root = ET.parse(urdf_path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ModelError(f"{urdf_path}: cannot read the URDF: {exc}") from exc
    materials: dict[str, tuple[float, ...]] = {}
    for material in root.findall("material"):
        rgba = material.find("color")
        if rgba is not None and material.get("name"):
            materials[str(material.get("name"))] = _floats(rgba.get("rgba"), 4, 1.0)
    out: list[Visual] = []
    for link in root.findall("link"):
        name = str(link.get("name"))
        for vis in link.findall("visual"):
            origin = np.eye(4)
            o = vis.find("origin")
            if o is not None:
                origin[:3, :3] = _rpy_matrix(*_floats(o.get("rpy"), 3, 0.0))
                origin[:3, 3] = _floats(o.get("xyz"), 3, 0.0)
            color: tuple[float, ...] | None = None
            mat = vis.find("material")
            if mat is not None:
                c = mat.find("color")
                if c is not None:
                    color = _floats(c.get("rgba"), 4, 1.0)
                elif mat.get("name") in materials:
                    color = materials[str(mat.get("name"))]
            geom = vis.find("geometry")
            if geom is None:
                continue
            mesh_el, box, cyl, sph = (
                geom.find("mesh"),
                geom.find("box"),
                geom.find("cylinder"),
                geom.find("sphere"),
            )
            mesh: Path | None = None
            scale: tuple[float, ...] = (1.0, 1.0, 1.0)
            primitive: tuple[str, tuple[float, ...]] | None = None
            if mesh_el is not None:
                mesh = resolve_uri(str(mesh_el.get("filename")), urdf_path, package_dirs)
                scale = _floats(mesh_el.get("scale"), 3, 1.0)
            elif box is not None:
                primitive = ("box", _floats(box.get("size"), 3, 0.0))
            elif cyl is not None:
                primitive = ("cylinder", (float(cyl.get("radius", 0)), float(cyl.get("length", 0))))
            elif sph is not None:
                primitive = ("sphere", (float(sph.get("radius", 0)),))
            else:
                continue
            out.append(Visual(name, origin, mesh, scale, primitive, color))
    return out


def quaternions_xyzw(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit quaternions (x, y, z, w) of rotation matrices ``R`` (N×3×3), vectorised.

    Shepperd's method: of the four candidate formulas, each matrix uses the one
    whose divisor (4·max(w², x², y², z²)) is largest, so none divides by ~0.
    (scipy's Rotation does the same but costs 1.4 s of import here.)
    """
    m = R
    tr = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    diag = np.stack([m[:, 0, 0], m[:, 1, 1], m[:, 2, 2], tr], axis=1)
    case = np.argmax(diag, axis=1)
    q = np.empty((len(m), 4))
    k = case == 3  # w largest
    s = np.sqrt(1.0 + tr[k]) * 2
    q[k] = np.stack(
        [
            (m[k, 2, 1] - m[k, 1, 2]) / s,
            (m[k, 0, 2] - m[k, 2, 0]) / s,
            (m[k, 1, 0] - m[k, 0, 1]) / s,
            0.25 * s,
        ],
        axis=1,
    )
    k = case == 0  # x largest
    s = np.sqrt(1.0 + m[k, 0, 0] - m[k, 1, 1] - m[k, 2, 2]) * 2
    q[k] = np.stack(
        [
            0.25 * s,
            (m[k, 0, 1] + m[k, 1, 0]) / s,
            (m[k, 0, 2] + m[k, 2, 0]) / s,
            (m[k, 2, 1] - m[k, 1, 2]) / s,
        ],
        axis=1,
    )
    k = case == 1  # y largest
    s = np.sqrt(1.0 + m[k, 1, 1] - m[k, 0, 0] - m[k, 2, 2]) * 2
    q[k] = np.stack(
        [
            (m[k, 0, 1] + m[k, 1, 0]) / s,
            0.25 * s,
            (m[k, 1, 2] + m[k, 2, 1]) / s,
            (m[k, 0, 2] - m[k, 2, 0]) / s,
        ],
        axis=1,
    )
    k = case == 2  # z largest
    s = np.sqrt(1.0 + m[k, 2, 2] - m[k, 0, 0] - m[k, 1, 1]) * 2
    q[k] = np.stack(
        [
            (m[k, 0, 2] + m[k, 2, 0]) / s,
            (m[k, 1, 2] + m[k, 2, 1]) / s,
            0.25 * s,
            (m[k, 1, 0] - m[k, 0, 1]) / s,
        ],
        axis=1,
    )
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q


# --- forward kinematics -------------------------------------------------------------


def link_poses(
    trace: Trace, urdf_path: Path, links: Sequence[str]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """World positions (T×L×3) and quaternions xyzw (T×L×4) of ``links`` at every step.

    The base is free-floating when the trace has ``base/*`` columns, fixed otherwise;
    joints without a ``q/`` column stay at 0.
    """
    import pinocchio as pin

    floating = "base/x" in trace
    try:
        model = (
            pin.buildModelFromUrdf(str(urdf_path), pin.JointModelFreeFlyer())
            if floating
            else pin.buildModelFromUrdf(str(urdf_path))
        )
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f"{urdf_path}: Pinocchio cannot load it: {exc}") from exc
    data = model.createData()
    steps = len(trace)
    Q = np.tile(pin.neutral(model), (steps, 1))
    if floating:
        for k, axis in enumerate(("x", "y", "z", "qx", "qy", "qz", "qw")):
            Q[:, k] = trace.array(f"base/{axis}")
        norm = np.linalg.norm(Q[:, 3:7], axis=1, keepdims=True)
        Q[:, 3:7] = np.divide(
            Q[:, 3:7], norm, out=np.tile([0, 0, 0, 1.0], (steps, 1)), where=norm > 0
        )
    joints = trace.group("q")
    unknown = [j for j in joints if not model.existJointName(j)]
    if unknown:
        raise TraceError(
            f"the trace's joints {unknown[:5]} are not in {urdf_path} (a trace of another robot?)"
        )
    for name, values in joints.items():
        jid = model.getJointId(name)
        iq, nq = model.idx_qs[jid], model.nqs[jid]
        if nq == 1:
            Q[:, iq] = values
        elif nq == 2:  # continuous joint: (cos, sin)
            Q[:, iq], Q[:, iq + 1] = np.cos(values), np.sin(values)
    frame_ids = []
    for link in links:
        fid = model.getFrameId(link, pin.BODY)
        if fid >= model.nframes:
            raise ModelError(f"{urdf_path}: link '{link}' has no body frame in Pinocchio")
        frame_ids.append(fid)
    # One FK per step, then the body frames composed in numpy: faster than
    # framesForwardKinematics, which updates all (427 for the iCub) frames.
    parents = [model.frames[f].parentJoint for f in frame_ids]
    used = sorted(set(parents))
    col = {j: k for k, j in enumerate(used)}
    R = np.empty((steps, len(used), 3, 3))
    p = np.empty((steps, len(used), 3))
    for t in range(steps):
        pin.forwardKinematics(model, data, Q[t])
        for j, k in col.items():
            m = data.oMi[j]
            R[t, k] = m.rotation
            p[t, k] = m.translation
    Rf = np.stack([model.frames[f].placement.rotation for f in frame_ids])
    pf = np.stack([model.frames[f].placement.translation for f in frame_ids])
    idx = [col[j] for j in parents]
    Rj, pj = R[:, idx], p[:, idx]
    rot = np.einsum("tlij,ljk->tlik", Rj, Rf)
    pos = np.einsum("tlij,lj->tli", Rj, pf) + pj
    quat = quaternions_xyzw(rot.reshape(-1, 3, 3)).reshape(steps, len(links), 4)
    return pos, quat


# --- geometry helpers ----------------------------------------------------------------


def convex_hull_indices(points: NDArray[np.float64]) -> list[int]:
    """Indices of the convex hull's vertices of 2-D points (N×2), counter-clockwise,
    collinear points dropped (Andrew's monotone chain, on Python floats: the sets
    are small and NumPy's per-call overhead would dominate)."""
    xy = [(float(x), float(y)) for x, y in points]
    order = sorted(range(len(xy)), key=lambda i: xy[i])
    unique: list[int] = []
    for i in order:
        if not unique or xy[unique[-1]] != xy[i]:
            unique.append(i)
    if len(unique) < 3:
        return unique

    def half(seq: list[int]) -> list[int]:
        out: list[int] = []
        for i in seq:
            qx, qy = xy[i]
            while len(out) >= 2:
                (ox, oy), (ax, ay) = xy[out[-2]], xy[out[-1]]
                if (ax - ox) * (qy - oy) - (ay - oy) * (qx - ox) > 0:
                    break
                out.pop()
            out.append(i)
        return out

    lower, upper = half(unique), half(unique[::-1])
    return lower[:-1] + upper[:-1]


def convex_hull_2d(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Vertices of the convex hull of 2-D points, counter-clockwise."""
    return np.asarray(points, dtype=np.float64)[convex_hull_indices(points)].reshape(-1, 2)


#: The support polygon's vertex set is recomputed only when the active points
#: moved more than this since the last computation (m); in between, the same
#: vertices are drawn at their current positions. A display tolerance only.
HULL_REUSE = 1e-3


@dataclass
class _Contacts:
    """Per-step points of the active contacts, by contact."""

    points: dict[str, NDArray[np.float64]]  # name → T×P×3
    active: dict[str, NDArray[np.bool_]]  # name → T


def _contacts(trace: Trace) -> _Contacts:
    points, active = {}, {}
    for name, idx in contact_points_of(trace.columns).items():
        pts = np.stack(
            [
                np.stack([trace.array(f"contact/{name}/p{i}/{a}") for a in "xyz"], axis=1)
                for i in idx
            ],
            axis=1,
        )
        points[name] = pts
        col = f"contact/{name}/active"
        flag = trace.array(col) > 0.5 if col in trace else np.ones(len(trace), dtype=bool)
        active[name] = flag & np.all(np.isfinite(pts), axis=(1, 2))
    return _Contacts(points, active)


# --- the recording ------------------------------------------------------------------


def _time(trace: Trace) -> list[rr.TimeColumn]:
    return [rr.TimeColumn(TIMELINE, duration=trace.time)]


def _log_series(rec: rr.RecordingStream, trace: Trace, prefix: str) -> None:
    """Scalars under ``<prefix>plots/...``."""
    series: dict[str, str] = {}
    for j in trace.group("tau"):
        series[f"plots/tau/{j}"] = f"tau/{j}"
    for t in names_with(trace.columns, "task", "error"):
        for k in ("error", "weight", "level"):
            if f"task/{t}/{k}" in trace:
                series[f"plots/task/{t}/{k}"] = f"task/{t}/{k}"
    for c in ("com/x", "com/y", "com/z", "zmp/x", "zmp/y"):
        if c in trace:
            series[f"plots/{c}"] = c
    for name in names_with(trace.columns, "contact", "fz"):
        series[f"plots/contact/{name}/fz"] = f"contact/{name}/fz"
    for c in trace.columns:
        if c.startswith(("solver/", "closure/")) or c == "step_ms":
            series[f"plots/{c if '/' in c else 'solver/' + c}"] = c
    for entity, column in series.items():
        rec.send_columns(
            prefix + entity,
            indexes=_time(trace),
            columns=rr.Scalars.columns(scalars=trace.array(column)),
        )


def _log_robot(
    rec: rr.RecordingStream,
    trace: Trace,
    prefix: str,
    urdf_path: Path,
    package_dirs: Sequence[Path],
) -> None:
    visuals = parse_visuals(urdf_path, package_dirs)
    links = sorted({v.link for v in visuals})
    if not links:
        return
    pos, quat = link_poses(trace, urdf_path, links)
    count: dict[str, int] = {}
    for v in visuals:
        i = count.get(v.link, 0)
        count[v.link] = i + 1
        path = f"{prefix}world/robot/{v.link}/visual_{i}"
        rec.log(
            path,
            rr.Transform3D(translation=v.origin[:3, 3], mat3x3=v.origin[:3, :3], scale=v.scale),
            static=True,
        )
        color = [int(255 * c) for c in v.color] if v.color else None
        if v.mesh is not None:
            rec.log(path, rr.Asset3D(path=v.mesh, albedo_factor=color), static=True)
        elif v.primitive is not None:
            rec.log(path, _shape(*v.primitive, color), static=True)
    for k, link in enumerate(links):
        rec.send_columns(
            f"{prefix}world/robot/{link}",
            indexes=_time(trace),
            columns=rr.Transform3D.columns(translation=pos[:, k], quaternion=quat[:, k]),
        )


def _shape(kind: str, dims: tuple[float, ...], color: list[int] | None) -> rr.AsComponents:
    """A box (``dims`` = size), cylinder (radius, length along z) or sphere (radius)."""
    if kind == "box":
        return rr.Boxes3D(sizes=[dims], colors=color)
    if kind == "cylinder":
        return rr.Cylinders3D(radii=dims[0], lengths=dims[1], colors=color)
    return rr.Ellipsoids3D(radii=[dims[0]], colors=color)


def _object_shapes(trace: Trace) -> dict[str, tuple[str, tuple[float, ...]]]:
    """Object name → (kind, dims) from the ``objects`` metadata; malformed entries skipped."""
    try:
        raw = json.loads(trace.metadata.get("objects", "{}"))
    except json.JSONDecodeError:
        return {}
    out: dict[str, tuple[str, tuple[float, ...]]] = {}
    for name, spec in (raw if isinstance(raw, dict) else {}).items():
        try:
            kind = spec["shape"]
            if kind == "box":
                dims = tuple(float(x) for x in spec["size"])
            elif kind == "sphere":
                dims = (float(spec["radius"]),)
            elif kind == "cylinder":
                dims = (float(spec["radius"]), float(spec["length"]))
            else:
                continue
        except (KeyError, TypeError, ValueError):
            continue
        out[str(name)] = (kind, dims)
    return out


def _log_world(rec: rr.RecordingStream, trace: Trace, prefix: str) -> None:
    steps = len(trace)
    index = _time(trace)
    shapes = _object_shapes(trace)
    for name in names_with(trace.columns, "object", "qw"):
        cols = [trace.array(f"object/{name}/{a}") for a in ("x", "y", "z", "qx", "qy", "qz", "qw")]
        path = f"{prefix}world/objects/{name}"
        rec.send_columns(
            path,
            indexes=index,
            columns=rr.Transform3D.columns(
                translation=np.stack(cols[:3], axis=1), quaternion=np.stack(cols[3:], axis=1)
            ),
        )
        if name in shapes:
            rec.log(f"{path}/shape", _shape(*shapes[name], [160, 110, 60, 255]), static=True)
        else:
            rec.log(f"{path}/shape", rr.TransformAxes3D(axis_length=0.1), static=True)
    for frame in names_with(trace.columns, "frame", "x"):
        xyz = np.stack([trace.array(f"frame/{frame}/{a}") for a in "xyz"], axis=1)
        rec.send_columns(
            f"{prefix}world/frames/{frame}",
            indexes=index,
            columns=rr.Points3D.columns(positions=xyz),
        )
    if "com/x" in trace:
        com = np.stack([trace.array(f"com/{a}") for a in "xyz"], axis=1)
        rec.log(
            f"{prefix}world/com",
            rr.Points3D([[0, 0, 0]], radii=0.015, colors=(250, 200, 0)),
            static=True,
        )
        rec.send_columns(
            f"{prefix}world/com", indexes=index, columns=rr.Points3D.columns(positions=com)
        )
    contacts = _contacts(trace)
    ground = np.zeros(steps)
    if contacts.points:
        z = np.full(steps, np.inf)
        for name, pts in contacts.points.items():
            zmin = np.where(contacts.active[name], pts[:, :, 2].min(axis=1), np.inf)
            z = np.minimum(z, zmin)
        ground = np.where(np.isfinite(z), z, 0.0)
    if "zmp/x" in trace:
        zmp = np.stack([trace.array("zmp/x"), trace.array("zmp/y"), ground], axis=1)
        rec.log(
            f"{prefix}world/zmp",
            rr.Points3D([[0, 0, 0]], radii=0.012, colors=(220, 0, 220)),
            static=True,
        )
        rec.send_columns(
            f"{prefix}world/zmp", indexes=index, columns=rr.Points3D.columns(positions=zmp)
        )
    _log_closures(rec, trace, prefix)
    if not contacts.points:
        return
    for name, pts in contacts.points.items():
        act = contacts.active[name]
        lengths = np.where(act, pts.shape[1], 0)
        rec.send_columns(
            f"{prefix}world/contacts/{name}/points",
            indexes=index,
            columns=rr.Points3D.columns(positions=pts[act].reshape(-1, 3)).partition(lengths),
        )
        centroid = None
        if act.any():
            # steps where the contact is inactive are all-NaN rows: NaN, no warning
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                centroid = np.nanmean(np.where(act[:, None, None], pts, np.nan), axis=1)
        for kind, color in (("sim_force", _SIM_COLOR), ("qp_force", _QP_COLOR)):
            if centroid is None or f"{kind}/{name}/x" not in trace:
                continue
            f = np.stack([trace.array(f"{kind}/{name}/{a}") for a in "xyz"], axis=1)
            ok = act & np.all(np.isfinite(f), axis=1)
            rec.log(
                f"{prefix}world/contacts/{name}/{kind}",
                rr.Arrows3D(vectors=[[0, 0, 0]], colors=color),
                static=True,
            )
            rec.send_columns(
                f"{prefix}world/contacts/{name}/{kind}",
                indexes=index,
                columns=rr.Arrows3D.columns(
                    origins=centroid[ok], vectors=FORCE_SCALE * f[ok]
                ).partition(ok.astype(int)),
            )
    # Support polygon: hull of all active points, closed strip, at each step.
    strips: list[NDArray[np.float64]] = []
    lengths = np.zeros(steps, dtype=int)
    names = list(contacts.points)
    last_key: tuple[bool, ...] | None = None
    last_pts: NDArray[np.float64] | None = None
    hull: list[int] = []
    for t in range(steps):
        key = tuple(bool(contacts.active[n][t]) for n in names)
        if not any(key):
            continue
        allp = np.concatenate(
            [contacts.points[n][t] for n, on in zip(names, key, strict=True) if on]
        )
        if (
            key != last_key
            or last_pts is None
            or np.max(np.abs(allp[:, :2] - last_pts)) > HULL_REUSE
        ):
            hull = convex_hull_indices(allp[:, :2])
            last_key, last_pts = key, allp[:, :2]
        if len(hull) < 2:
            continue
        ring = np.column_stack([allp[hull, :2], np.full(len(hull), ground[t])])
        strips.append(np.vstack([ring, ring[:1]]))
        lengths[t] = 1
    if strips:
        rec.log(
            f"{prefix}world/support_polygon", rr.LineStrips3D([], colors=(0, 180, 90)), static=True
        )
        rec.send_columns(
            f"{prefix}world/support_polygon",
            indexes=index,
            columns=rr.LineStrips3D.columns(strips=strips).partition(lengths),
        )


def _log_closures(rec: rr.RecordingStream, trace: Trace, prefix: str) -> None:
    """Closure forces as arrows at the frame the ``closures`` metadata names for each
    (``{closure: frame}``, the frame's ``frame/<frame>/x|y|z`` columns giving the point)."""
    try:
        where = json.loads(trace.metadata.get("closures", "{}"))
    except json.JSONDecodeError:
        return
    if not isinstance(where, dict):
        return
    for name, frame in where.items():
        force_cols = [f"closure/{name}/{a}" for a in "xyz"]
        point_cols = [f"frame/{frame}/{a}" for a in "xyz"]
        if not all(c in trace for c in force_cols + point_cols):
            continue
        f = np.stack([trace.array(c) for c in force_cols], axis=1)
        p = np.stack([trace.array(c) for c in point_cols], axis=1)
        ok = np.all(np.isfinite(f), axis=1) & np.all(np.isfinite(p), axis=1)
        path = f"{prefix}world/closures/{name}"
        rec.log(path, rr.Arrows3D(vectors=[[0, 0, 0]], colors=(120, 60, 200)), static=True)
        rec.send_columns(
            path,
            indexes=_time(trace),
            columns=rr.Arrows3D.columns(origins=p[ok], vectors=FORCE_SCALE * f[ok]).partition(
                ok.astype(int)
            ),
        )


def _log_events(rec: rr.RecordingStream, trace: Trace, prefix: str) -> None:
    for e in trace.events:
        rec.set_time(TIMELINE, duration=float(e["time"]))
        text = f"{e.get('event', '')}: {json.dumps(e.get('actions', []))}"
        rec.log(f"{prefix}events", rr.TextLog(text, level="INFO"))
    rec.reset_time()


def log_trace(
    rec: rr.RecordingStream,
    trace: Trace,
    prefix: str = "",
    urdf_path: Path | None = None,
    package_dirs: Sequence[Path] = (),
) -> None:
    """Log everything of ``trace`` into the recording stream ``rec`` under ``prefix``."""
    rec.log(f"{prefix}world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    if urdf_path is not None:
        _log_robot(rec, trace, prefix, Path(urdf_path), [Path(p) for p in package_dirs])
    _log_world(rec, trace, prefix)
    _log_series(rec, trace, prefix)
    _log_events(rec, trace, prefix)


class _AtomicRecording:
    """A recording stream saving into a temporary file, renamed to ``path`` on success.

    ``save`` is called before anything is logged so that the stream writes into
    the file as it goes instead of buffering the whole run in memory.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.tmp = atomic_replace_path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.rec = rr.RecordingStream("lqpscen", recording_id=path.stem, send_properties=False)

    def __enter__(self) -> rr.RecordingStream:
        self.rec.save(self.tmp)
        return self.rec

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        try:
            self.rec.flush()
            self.rec.disconnect()
        finally:
            if exc_type is None:
                os.replace(self.tmp, self.path)
            else:
                self.tmp.unlink(missing_ok=True)


def write_recording(
    trace: Trace,
    path: str | os.PathLike[str],
    urdf_path: str | os.PathLike[str] | None,
    package_dirs: Sequence[str | os.PathLike[str]] = (),
) -> Path:
    """Write the recording of ``trace`` to ``path`` (``.rrd``); see the module docstring.

    ``urdf_path`` is the robot's URDF (``None``: no robot meshes, everything else);
    ``package_dirs`` where ``package://`` URIs are looked for first.
    """
    out = Path(path)
    urdf = Path(urdf_path) if urdf_path else None
    with _AtomicRecording(out) as rec:
        log_trace(rec, trace, "", urdf, [Path(p) for p in package_dirs])
    return out


def write_diff_recording(
    a: Trace,
    b: Trace,
    report: DiffReport,
    path: str | os.PathLike[str],
    urdf_path: str | os.PathLike[str] | None = None,
    package_dirs: Sequence[str | os.PathLike[str]] = (),
    offset: float = 1.0,
    worst: int = 10,
) -> Path:
    """Both runs in one recording: ``a/...`` and ``b/...`` (B's world shifted by
    ``offset`` m along y, so the robots stand side by side), and ``diff/<channel>``
    = A − B for the ``worst`` channels of ``report``. The URDF defaults to the
    traces' ``urdf`` metadata when that file exists."""
    if urdf_path is None:
        guess = a.metadata.get("urdf") or b.metadata.get("urdf")
        urdf_path = guess if guess and Path(guess).is_file() else None
    out = Path(path)
    dirs = [Path(p) for p in package_dirs]
    urdf = Path(urdf_path) if urdf_path else None
    with _AtomicRecording(out) as rec:
        log_trace(rec, a, "a/", urdf, dirs)
        rec.log("b/world", rr.Transform3D(translation=[0.0, offset, 0.0]), static=True)
        log_trace(rec, b, "b/", urdf, dirs)
        if len(a) == len(b):
            for c in report.channels[:worst]:
                rec.send_columns(
                    f"diff/{c.name}",
                    indexes=_time(a),
                    columns=rr.Scalars.columns(scalars=a.array(c.name) - b.array(c.name)),
                )
    return out
