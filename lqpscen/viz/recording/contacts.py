"""The contacts in the recording: their points, their forces, the support polygon.

world/contacts/<name>/points      Points3D per step (active contacts only)
world/contacts/<name>/sim_force   Arrows3D per step at the points' centroid: the
world/contacts/<name>/qp_force    simulator's and the QP's force (force_scale(trace) m per N:
                                  the robot's weight is WEIGHT_ARROW m long)
world/support_polygon             LineStrips3D per step: convex hull of the active
                                  points (all contacts), on the ground below them
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import rerun as rr
from numpy.typing import NDArray

from lqpscen.maths.hull import convex_hull_indices
from lqpscen.trace.columns import contact_points_of
from lqpscen.trace.reader import Trace
from lqpscen.viz.recording._rerun import force_scale, time_index

_SIM_COLOR = (230, 80, 40, 255)
_QP_COLOR = (40, 140, 230, 255)

#: The support polygon's vertex set is recomputed only when the active points
#: moved more than this since the last computation (m); in between, the same
#: vertices are drawn at their current positions. A display tolerance only.
HULL_REUSE = 1e-3


@dataclass
class Contacts:
    """Per-step points of the active contacts, by contact."""

    points: dict[str, NDArray[np.float64]]  # name → T×P×3
    active: dict[str, NDArray[np.bool_]]  # name → T


def contacts_of(trace: Trace) -> Contacts:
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
    return Contacts(points, active)


def ground_heights(contacts: Contacts, steps: int) -> NDArray[np.float64]:
    """Per step, the height of the lowest active contact point (m); 0 when none is active."""
    ground = np.zeros(steps)
    if contacts.points:
        z = np.full(steps, np.inf)
        for name, pts in contacts.points.items():
            zmin = np.where(contacts.active[name], pts[:, :, 2].min(axis=1), np.inf)
            z = np.minimum(z, zmin)
        ground = np.where(np.isfinite(z), z, 0.0)
    return ground


def log_contacts(
    rec: rr.RecordingStream,
    trace: Trace,
    prefix: str,
    contacts: Contacts,
    ground: NDArray[np.float64],
) -> None:
    """Each contact's points and forces, and the support polygon at height ``ground``."""
    index = time_index(trace)
    scale = force_scale(trace)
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
                columns=rr.Arrows3D.columns(origins=centroid[ok], vectors=scale * f[ok]).partition(
                    ok.astype(int)
                ),
            )
    _log_support_polygon(rec, prefix, contacts, ground, index)


def _log_support_polygon(
    rec: rr.RecordingStream,
    prefix: str,
    contacts: Contacts,
    ground: NDArray[np.float64],
    index: list[rr.TimeColumn],
) -> None:
    """The hull of all active points as a closed strip, at each step."""
    steps = len(ground)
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
