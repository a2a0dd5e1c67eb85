"""The world in the recording: objects, task frames, centre of mass, ZMP, closure forces,
and the contacts (:mod:`lqpscen.viz.recording.contacts`).

    world/objects/<name>         Transform3D per step; ``shape`` static, from metadata
    world/frames/<frame>         Points3D per step (frames the tasks control)
    world/com, world/zmp         Points3D per step (the ZMP on the ground)
    world/closures/<name>        Arrows3D per step: closure force at the frame named
                                 by the ``closures`` metadata (JSON ``{closure: frame}``)
    world/pushes/<name>          Arrows3D while a push acts (:mod:`lqpscen.viz.recording.pushes`)
"""

from __future__ import annotations

import json

import numpy as np
import rerun as rr

from lqpscen.trace.columns import names_with
from lqpscen.trace.reader import Trace
from lqpscen.viz.recording._rerun import force_scale, shape, time_index
from lqpscen.viz.recording.contacts import contacts_of, ground_heights, log_contacts
from lqpscen.viz.recording.pushes import log_pushes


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


def log_world(rec: rr.RecordingStream, trace: Trace, prefix: str) -> None:
    """Objects, frames, CoM, ZMP, closures and contacts of ``trace`` under ``<prefix>world/``."""
    steps = len(trace)
    index = time_index(trace)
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
            rec.log(f"{path}/shape", shape(*shapes[name], [160, 110, 60, 255]), static=True)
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
        _log_point(rec, f"{prefix}world/com", index, com, 0.015, (250, 200, 0))
    contacts = contacts_of(trace)
    ground = ground_heights(contacts, steps)
    if "zmp/x" in trace:
        zmp = np.stack([trace.array("zmp/x"), trace.array("zmp/y"), ground], axis=1)
        _log_point(rec, f"{prefix}world/zmp", index, zmp, 0.012, (220, 0, 220))
    _log_closures(rec, trace, prefix)
    log_pushes(rec, trace, prefix)
    if contacts.points:
        log_contacts(rec, trace, prefix, contacts, ground)


def _log_point(
    rec: rr.RecordingStream,
    path: str,
    index: list[rr.TimeColumn],
    positions: np.ndarray,
    radius: float,
    color: tuple[int, int, int],
) -> None:
    """One point per step at ``positions`` (steps × 3, m); its radius and colour static."""
    rec.log(path, rr.Points3D([[0, 0, 0]], radii=radius, colors=color), static=True)
    rec.send_columns(path, indexes=index, columns=rr.Points3D.columns(positions=positions))


def _log_closures(rec: rr.RecordingStream, trace: Trace, prefix: str) -> None:
    """Closure forces as arrows at the frame the ``closures`` metadata names for each
    (``{closure: frame}``, the frame's ``frame/<frame>/x|y|z`` columns giving the point)."""
    try:
        where = json.loads(trace.metadata.get("closures", "{}"))
    except json.JSONDecodeError:
        return
    if not isinstance(where, dict):
        return
    scale = force_scale(trace)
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
            indexes=time_index(trace),
            columns=rr.Arrows3D.columns(origins=p[ok], vectors=scale * f[ok]).partition(
                ok.astype(int)
            ),
        )
