"""Writing a recording: everything of a trace logged under one prefix, into a file
written under a temporary name and renamed; two runs side by side with their differences.

Bulk data goes through ``send_columns`` (one call per entity for the whole run).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import rerun as rr

from lqpscen.trace.diff import DiffReport
from lqpscen.trace.reader import Trace
from lqpscen.trace.writer import atomic_replace_path
from lqpscen.viz.recording._rerun import time_index
from lqpscen.viz.recording.robot import log_robot
from lqpscen.viz.recording.series import log_events, log_series
from lqpscen.viz.recording.world import log_world


def log_trace(
    rec: rr.RecordingStream,
    trace: Trace,
    prefix: str = "",
    urdf_path: Path | None = None,
    package_dirs: Sequence[Path] = (),
    packages: Mapping[str, Path] | None = None,
) -> None:
    """Log everything of ``trace`` into the recording stream ``rec`` under ``prefix``."""
    rec.log(f"{prefix}world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    if urdf_path is not None:
        dirs = [Path(p) for p in package_dirs]
        log_robot(rec, trace, prefix, Path(urdf_path), dirs, packages)
    log_world(rec, trace, prefix)
    log_series(rec, trace, prefix)
    log_events(rec, trace, prefix)


#: Longest wait (s) for the recording's last bytes to reach the file (the environment
#: variable ``LQPSCEN_RECORDING_FLUSH_TIMEOUT`` overrides it, e.g. for tests).
FLUSH_TIMEOUT = float(os.environ.get("LQPSCEN_RECORDING_FLUSH_TIMEOUT", "10"))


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
        flushed = False
        try:
            # bounded: a stream that cannot write (a full disk) would otherwise wait forever
            self.rec.flush(timeout_sec=FLUSH_TIMEOUT)
            self.rec.disconnect()
            flushed = True
        finally:
            if exc_type is None and flushed:
                os.replace(self.tmp, self.path)
            else:  # never rename a recording that did not reach its file whole
                self.tmp.unlink(missing_ok=True)


def write_recording(
    trace: Trace,
    path: str | os.PathLike[str],
    urdf_path: str | os.PathLike[str] | None,
    package_dirs: Sequence[str | os.PathLike[str]] = (),
    packages: Mapping[str, Path] | None = None,
) -> Path:
    """Write the recording of ``trace`` to ``path`` (``.rrd``); entities in :mod:`lqpscen.viz.recording`.

    ``urdf_path`` is the robot's URDF (``None``: no robot meshes, everything else);
    ``packages`` (name → directory) and then ``package_dirs`` are where ``package://``
    URIs are looked for first (:mod:`lqpscen.viz.recording.urdf`).
    """
    out = Path(path)
    urdf = Path(urdf_path) if urdf_path else None
    with _AtomicRecording(out) as rec:
        log_trace(rec, trace, "", urdf, [Path(p) for p in package_dirs], packages)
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
                    indexes=time_index(a),
                    columns=rr.Scalars.columns(scalars=a.array(c.name) - b.array(c.name)),
                )
    return out
