"""The robot in the recording: each link's visuals, static, under a transform per step.

``world/robot/<link>`` carries the link's world pose (its body frame) at every step;
``world/robot/<link>/visual_<i>`` the visual's origin and mesh scale, and the mesh
(Asset3D) or the primitive (box, cylinder, sphere), logged once.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import rerun as rr

from lqpscen.trace.reader import Trace
from lqpscen.viz.recording._rerun import shape, time_index
from lqpscen.viz.recording.kinematics import link_poses
from lqpscen.viz.recording.urdf import parse_visuals


def log_robot(
    rec: rr.RecordingStream,
    trace: Trace,
    prefix: str,
    urdf_path: Path,
    package_dirs: Sequence[Path],
    packages: Mapping[str, Path] | None = None,
) -> None:
    visuals = parse_visuals(urdf_path, package_dirs, packages)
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
            rec.log(path, shape(*v.primitive, color), static=True)
    for k, link in enumerate(links):
        rec.send_columns(
            f"{prefix}world/robot/{link}",
            indexes=time_index(trace),
            columns=rr.Transform3D.columns(translation=pos[:, k], quaternion=quat[:, k]),
        )
