"""The constraint-term interface: declarations, the bound intersection helper."""

from __future__ import annotations

import numpy as np

from lqpscen.constraints import NOTHING, Declaration, tighten


def test_nothing_declares_nothing() -> None:
    assert Declaration(0, 0, 0, "", False, False, False) == NOTHING
    assert Declaration(equalities=3) != NOTHING


def test_tighten_intersects_in_place_for_slices_and_index_arrays() -> None:
    for index in (slice(1, 3), np.array([2, 0])):
        lower = np.array([-np.inf, 0.5, -1.0, -np.inf])
        upper = np.array([np.inf, 0.6, 1.0, np.inf])
        tighten(lower, upper, index, np.array([0.0, -2.0]), np.array([0.55, 0.5]))
        if isinstance(index, slice):
            np.testing.assert_array_equal(lower, [-np.inf, 0.5, -1.0, -np.inf])
            np.testing.assert_array_equal(upper, [np.inf, 0.55, 0.5, np.inf])
        else:
            np.testing.assert_array_equal(lower, [-2.0, 0.5, 0.0, -np.inf])
            np.testing.assert_array_equal(upper, [0.5, 0.6, 0.55, np.inf])
