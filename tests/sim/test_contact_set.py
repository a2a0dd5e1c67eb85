"""The contact set (lqpscen.sim.world.ContactSet): arrays read once, and the samples."""

from __future__ import annotations

import numpy as np
import pytest

from lqpscen.errors import SimulationError
from lqpscen.sim.world import ContactSample, ContactSet

SAMPLES = [
    ContactSample("l_foot", "ground", np.array([0.1, 0.2, 0.0]), np.array([1.0, -2.0, 30.0])),
    ContactSample("box", "table", np.array([0.5, 0.0, 0.7]), np.array([0.0, 0.0, 9.81])),
    ContactSample("l_foot", "ground", np.array([0.3, 0.2, 0.0]), np.array([-1.0, 2.0, 31.0])),
]


def test_samples_in_and_out_are_the_same_in_order() -> None:
    contacts = ContactSet.from_samples(SAMPLES)
    assert contacts.names == ("l_foot", "ground", "box", "table")
    assert contacts.body.tolist() == [0, 2, 0] and contacts.other.tolist() == [1, 3, 1]
    np.testing.assert_array_equal(contacts.points, [s.point for s in SAMPLES])
    np.testing.assert_array_equal(contacts.forces, [s.force for s in SAMPLES])
    assert len(contacts) == 3
    for got, want in zip(contacts, SAMPLES, strict=True):
        assert (got.body, got.other) == (want.body, want.other)
        np.testing.assert_array_equal(got.point, want.point)
        np.testing.assert_array_equal(got.force, want.force)
    assert contacts[-1].point[0] == 0.3
    assert [s.body for s in contacts[1:]] == ["box", "l_foot"]
    with pytest.raises(IndexError):
        contacts[3]
    # a sample's arrays are copies: changing one leaves the set as it was
    contacts[0].force[2] = -1.0
    assert contacts.forces[0, 2] == 30.0
    assert contacts.name_ids(["ground", "r_foot", "box"]).tolist() == [1, -1, 2]


def test_an_empty_set_and_one_of_mismatched_arrays() -> None:
    empty = ContactSet.from_samples([])
    assert len(empty) == 0 and list(empty) == [] and empty.points.shape == (0, 3)
    ids = np.zeros(2, dtype=np.intp)
    with pytest.raises(SimulationError, match=r"points \(3, 3\) and forces \(2, 3\)"):
        ContactSet(("a",), ids, ids, np.zeros((3, 3)), np.zeros((2, 3)))
