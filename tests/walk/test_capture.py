"""The capture-point bounds (lqpscen/walk/capture.py) against a hand computation and
against the LIPM integrated numerically."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lqpscen.errors import GeometryError
from lqpscen.walk.capture import (
    capture_point,
    edge_distance,
    finite_push_bound,
    omega,
    push_bound,
)

# a 0.15 × 0.2 m support rectangle, vertices in no particular order
POLYGON = np.array([[0.1, 0.1], [-0.05, -0.1], [0.1, -0.1], [-0.05, 0.1]])
COM = (0.01, 0.0, 0.52)  # m, 0.5 m above a ground at 0.02 m


def test_bound_by_hand() -> None:
    # ω = √(9.81 / 0.5) = 4.4294 1/s; lateral: d = 0.1 m → I = m ω d = 30 · 4.4294 · 0.1 = 13.2883
    w = math.sqrt(9.81 / 0.5)
    lateral = push_bound(30.0, COM, 0.02, POLYGON, [0.0, 2.0])
    assert lateral.omega == pytest.approx(w, rel=1e-9)
    assert lateral.distance == pytest.approx(0.1)
    assert lateral.impulse == pytest.approx(30.0 * w * 0.1, rel=1e-8)
    frontal = push_bound(30.0, COM, 0.02, POLYGON, [1.0, 0.0])
    assert frontal.distance == pytest.approx(0.09)
    assert frontal.impulse == pytest.approx(30.0 * w * 0.09, rel=1e-8)
    backwards = push_bound(30.0, COM, 0.02, POLYGON, [-1.0, 0.0])
    assert backwards.distance == pytest.approx(0.06)
    # moving at 0.1 m/s to the left: ξ is 0.1 / ω = 0.022576 m left of the CoM
    moving = push_bound(30.0, COM, 0.02, POLYGON, [0.0, 1.0], com_velocity=[0.0, 0.1])
    assert moving.distance == pytest.approx(0.1 - 0.1 / w, rel=1e-8)
    fast = push_bound(30.0, COM, 0.02, POLYGON, [0.0, 1.0], com_velocity=[0.0, 0.5])
    assert fast.distance == 0.0 and fast.impulse == 0.0  # ξ beyond the edge already
    # diagonal: the edge x = 0.1 comes first, at 0.09 · √2
    assert edge_distance(COM, POLYGON, [1.0, 1.0]) == pytest.approx(0.09 * math.sqrt(2))


def test_capture_point_is_the_lipm_divergent_component() -> None:
    """ξ̇ = ω (ξ − p) along a trajectory of c̈ = ω² (c − p), by finite differences."""
    w, p = omega(0.5), np.array([0.02, -0.01])
    c, v, dt = np.array([0.0, 0.0]), np.array([0.1, 0.05]), 1e-5
    xi0 = capture_point(c, v, w)
    a = w**2 * (c - p)
    c1, v1 = c + v * dt + 0.5 * a * dt**2, v + a * dt
    rate = (capture_point(c1, v1, w) - xi0) / dt
    # forward difference: its truncation ½ ξ̈ dt = ½ ω² (ξ − p) dt is below 1e-5 here
    np.testing.assert_allclose(rate, w * (xi0 - p), atol=1e-5)


def test_finite_push_bound_puts_the_capture_point_on_the_edge() -> None:
    """Integrate the LIPM with the ZMP on the edge under the constant push of the bound:
    at its end the capture point is on the edge; 1 % more and it is beyond."""
    m, w, d, T = 30.0, omega(0.5), 0.1, 0.1
    bound = finite_push_bound(m * w * d, w, T)
    assert bound / (m * w * d) == pytest.approx(w * T / (1 - math.exp(-w * T)))

    def xi_at_end(impulse: float, steps: int = 20000) -> float:
        c, v, h = 0.0, 0.0, T / steps
        force = impulse / T
        for _ in range(steps):  # semi-implicit Euler, the edge at x = d
            v += (w**2 * (c - d) + force / m) * h
            c += v * h
        return c + v / w

    assert xi_at_end(bound) == pytest.approx(d, abs=2e-5)
    assert xi_at_end(1.01 * bound) > d + 1e-4
    assert finite_push_bound(5.0, w, 0.0) == 5.0


def test_bad_geometry_is_refused() -> None:
    with pytest.raises(GeometryError, match="outside"):
        edge_distance([0.5, 0.0], POLYGON, [1.0, 0.0])
    with pytest.raises(GeometryError, match="no area"):
        edge_distance([0.0, 0.0], [[0.0, 0.0], [1.0, 0.0]], [1.0, 0.0])
    with pytest.raises(GeometryError, match="horizontal"):
        edge_distance([0.0, 0.0], POLYGON, [0.0, 0.0])
    with pytest.raises(GeometryError, match="positive"):
        omega(0.0)
