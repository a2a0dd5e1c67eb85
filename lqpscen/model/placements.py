"""World positions of fixed sets of points on robot frames, read every step into one array.

A set is ``k`` points fixed in a frame ``f`` at offsets ``r_i`` (m, in the frame's
axes); its world positions (m) are

    p_i = o_f + R_f r_i,        computed row-wise as  o_f + r R_fᵀ

with ``(o_f, R_f)`` the frame's world placement at the robot's last
:meth:`~lqpscen.model.robot.Robot.update`. These are the products and sums of
:meth:`~lqpscen.model.robot.Robot.points_kinematics` (its ``positions``), so the
numbers are the same bit for bit; a set that is the frame's origin alone (one zero
offset) is ``o_f`` itself, as :meth:`~lqpscen.model.robot.Robot.frame_pose` gives it.

:class:`FramePoints` is built once for a list of sets (the loop's contact points and
the trace's frames) and :meth:`FramePoints.update` then writes all of them into one
preallocated ``(N, 3)`` array: one Pinocchio frame-placement update per distinct frame
and one product per set. The placement is read through views of Pinocchio's own
``data.oMf[frame]`` (its rotation and translation alias the data's memory, which the
update rewrites in place), so no placement object is copied or wrapped per step.
Pinocchio has no call that updates the placements of a chosen subset of frames at
once (``updateFramePlacements`` computes all of them: 427 for the iCub).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from lqpscen.errors import ModelError
from lqpscen.model.robot import Robot

FloatArray = NDArray[np.float64]


class FramePoints:
    """The world positions of ``sets`` — ``(frame, offsets (k, 3) m)`` each, k ≥ 1 —
    in one ``(N, 3)`` array (:attr:`positions`), the sets' rows one after the other in
    the order given. :attr:`starts` and :attr:`sizes` (per set) locate them."""

    def __init__(self, robot: Robot, sets: Sequence[tuple[str, ArrayLike]]) -> None:
        self.robot = robot
        offsets = [np.ascontiguousarray(np.asarray(o, dtype=np.float64)) for _, o in sets]
        for (frame, _), off in zip(sets, offsets, strict=True):
            if off.ndim != 2 or off.shape[0] < 1 or off.shape[1] != 3:
                raise ModelError(
                    f"points on frame '{frame}': offsets must be an array of shape (k, 3) "
                    f"with k >= 1, got {off.shape}"
                )
        self.sizes: NDArray[np.intp] = np.array([len(o) for o in offsets], dtype=np.intp)
        self.starts: NDArray[np.intp] = np.cumsum(self.sizes) - self.sizes
        self.positions: FloatArray = np.zeros((int(self.sizes.sum()), 3))
        # per distinct frame (its placement is updated once), the sets on it: the
        # offsets (None for the origin alone) and the rows of `positions` they fill
        jobs: dict[int, list[tuple[FloatArray | None, FloatArray]]] = {}
        for (frame, _), off, start in zip(sets, offsets, self.starts, strict=True):
            rows = self.positions[start : start + len(off)]
            origin = len(off) == 1 and not off.any()
            jobs.setdefault(robot.frame_id(frame), []).append((None if origin else off, rows))
        # with the views of each frame's placement in the data: o_f and R_fᵀ (the
        # placement object is kept with them, though the data owns the memory)
        self._jobs = []
        for fid, on_frame in jobs.items():
            placement = robot.data.oMf[fid]
            self._jobs.append(
                (fid, placement, placement.translation, placement.rotation.T, on_frame)
            )

    def update(self) -> FloatArray:
        """:attr:`positions` at the robot's last update (the array is reused: copy it
        to keep it)."""
        robot = self.robot
        robot._check_updated()
        model, data = robot.model, robot.data
        update = pin.updateFramePlacement
        for fid, _, origin, rotation_t, sets in self._jobs:
            update(model, data, fid)
            for offsets, rows in sets:
                if offsets is None:
                    rows[0] = origin
                else:
                    np.matmul(offsets, rotation_t, out=rows)
                    rows += origin
        return self.positions
