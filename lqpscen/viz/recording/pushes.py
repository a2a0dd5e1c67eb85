"""The pushes in the recording: an arrow per push while it acts, pointing into the body.

world/pushes/<name>    Arrows3D per step while the push acts: its force
                       (``push/<name>/force_*``, world), ending at its application
                       point (``push/<name>/point_*``), at the contact forces' scale
                       (:func:`~lqpscen.viz.recording._rerun.force_scale`)
"""

from __future__ import annotations

import numpy as np
import rerun as rr

from lqpscen.trace.columns import names_with
from lqpscen.trace.reader import Trace
from lqpscen.viz.recording._rerun import force_scale, time_index

_PUSH_COLOR = (255, 30, 120, 255)


def log_pushes(rec: rr.RecordingStream, trace: Trace, prefix: str) -> None:
    """Each push's force as an arrow into its point, on the steps it acts."""
    scale = force_scale(trace)
    for name in names_with(trace.columns, "push", "force_x"):
        f = np.stack([trace.array(f"push/{name}/force_{a}") for a in "xyz"], axis=1)
        p = np.stack([trace.array(f"push/{name}/point_{a}") for a in "xyz"], axis=1)
        on = (
            np.any(f != 0.0, axis=1)
            & np.all(np.isfinite(f), axis=1)
            & np.all(np.isfinite(p), axis=1)
        )
        path = f"{prefix}world/pushes/{name}"
        rec.log(path, rr.Arrows3D(vectors=[[0, 0, 0]], colors=_PUSH_COLOR), static=True)
        vectors = scale * f[on]
        rec.send_columns(
            path,
            indexes=time_index(trace),
            columns=rr.Arrows3D.columns(origins=p[on] - vectors, vectors=vectors).partition(
                on.astype(int)
            ),
        )
