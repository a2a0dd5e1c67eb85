"""Points on frames read in one pass (lqpscen.model.placements) against the single-frame
accessors, bit for bit, on seeded random states."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from lqpscen.errors import ModelError
from lqpscen.model import Robot, State
from lqpscen.model.placements import FramePoints


def test_positions_are_the_accessors_numbers(
    icub: Robot, random_state: Callable[[Robot, int], State]
) -> None:
    feet = icub.contact_points("l_foot")
    sets = [
        (feet.frame, feet.points),  # four corners
        ("r_hand", np.array([[0.01, -0.02, 0.03]])),  # one point off the origin
        ("chest", np.zeros((1, 3))),  # the frame's origin
        (feet.frame, feet.points[:2]),  # a frame met twice
    ]
    places = FramePoints(icub, sets)
    assert places.starts.tolist() == [0, 4, 5, 6] and places.sizes.tolist() == [4, 1, 1, 2]
    for seed in range(5):
        icub.update(random_state(icub, seed))
        positions = places.update()
        for (frame, offsets), start, size in zip(sets, places.starts, places.sizes, strict=True):
            expected = icub.points_kinematics(frame, offsets).positions
            assert positions[start : start + size].tobytes() == expected.tobytes()
        assert positions[5].tobytes() == icub.frame_pose("chest").translation.tobytes()


def test_offsets_must_be_points(icub: Robot) -> None:
    with pytest.raises(ModelError, match=r"points on frame 'chest'.*\(k, 3\).*got \(3,\)"):
        FramePoints(icub, [("chest", np.zeros(3))])
    with pytest.raises(ModelError, match="frame"):
        FramePoints(icub, [("no_such_frame", np.zeros((1, 3)))])


def test_no_sets_no_positions(icub: Robot) -> None:
    icub.update(icub.neutral())
    places = FramePoints(icub, [])
    assert places.update().shape == (0, 3) and places.starts.shape == (0,)
