"""Where the robot's links are at every step of a trace: Pinocchio's forward kinematics
of the URDF's kinematic model, at the trace's ``base/*`` and ``q/*`` columns."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from lqpscen.errors import ModelError, TraceError
from lqpscen.maths.rotations import matrices_to_quats
from lqpscen.trace.reader import Trace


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
    quat = matrices_to_quats(rot.reshape(-1, 3, 3)).reshape(steps, len(links), 4)
    return pos, quat
