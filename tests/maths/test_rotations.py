"""Rotations: round trips, known rotations, a yaw of π, normalisation, the canonical
sign, the vectorised form against the scalar one, and Pinocchio as the reference."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.errors import GeometryError, LqpscenError
from lqpscen.maths.rotations import (
    matrices_to_quats,
    matrix_to_quat,
    normalize_quat,
    quat_to_matrix,
    quat_to_rotvec,
    rotation_z,
    rotvec_to_quat,
    rpy_to_matrix,
)


def _unit_quats(n: int, seed: int) -> np.ndarray:
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _branch_matrices() -> list[np.ndarray]:
    """Rotations near π about each axis (the x, y, z branches of Shepperd's method),
    exactly π about each axis, the identity, and ties between diagonal entries."""
    out = [pin.exp3(np.array(a) * (np.pi - 1e-3)) for a in np.eye(3)]
    out += [pin.exp3(np.array(a) * np.pi) for a in np.eye(3)]
    out += [np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])]
    out += [np.eye(3), rotation_z(np.pi / 2), rpy_to_matrix(np.pi / 2, 0.0, np.pi / 2)]
    return out


def _is_rotation(R: np.ndarray) -> None:
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)


# --- quaternion ↔ matrix ------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(3))
def test_quaternion_matrix_quaternion_round_trip(seed: int) -> None:
    for q in _unit_quats(100, seed):
        R = quat_to_matrix(q)
        _is_rotation(R)
        canonical = q if q[3] >= 0 else -q
        np.testing.assert_allclose(matrix_to_quat(R), canonical, atol=1e-15)


def test_matrix_quaternion_matrix_round_trip_on_every_branch() -> None:
    rng = np.random.default_rng(7)
    rotations = _branch_matrices() + [pin.exp3(rng.normal(size=3)) for _ in range(100)]
    for R in rotations:
        q = matrix_to_quat(R)
        assert q[3] >= 0.0
        assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-15)
        np.testing.assert_allclose(quat_to_matrix(q), R, atol=1e-15)


def test_quaternion_conventions_are_pinocchios() -> None:
    """(x, y, z, w) as Pinocchio's configuration and Eigen's coeffs(); the same matrix."""
    rng = np.random.default_rng(3)
    rotations = _branch_matrices() + [pin.exp3(rng.normal(size=3)) for _ in range(50)]
    for R in rotations:
        expected = pin.Quaternion(R).coeffs()
        expected = expected if expected[3] >= 0 else -expected
        np.testing.assert_allclose(matrix_to_quat(R), expected, atol=1e-15)
    for q in _unit_quats(50, 4):
        x, y, z, w = q
        np.testing.assert_allclose(
            quat_to_matrix(q), pin.Quaternion(w, x, y, z).toRotationMatrix(), atol=1e-15
        )


def test_known_rotations() -> None:
    s = math.sqrt(0.5)
    # a quarter turn about z takes x to y
    np.testing.assert_allclose(quat_to_matrix([0.0, 0.0, s, s]) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    # a quarter turn about x takes y to z; about y takes z to x
    np.testing.assert_allclose(quat_to_matrix([s, 0.0, 0.0, s]) @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(quat_to_matrix([0.0, s, 0.0, s]) @ [0, 0, 1], [1, 0, 0], atol=1e-15)
    np.testing.assert_array_equal(quat_to_matrix([0.0, 0.0, 0.0, 1.0]), np.eye(3))
    np.testing.assert_array_equal(matrix_to_quat(np.eye(3)), [0.0, 0.0, 0.0, 1.0])


def test_a_yaw_of_pi() -> None:
    flip = np.diag([-1.0, -1.0, 1.0])
    np.testing.assert_array_equal(quat_to_matrix([0.0, 0.0, 1.0, 0.0]), flip)
    np.testing.assert_array_equal(matrix_to_quat(flip), [0.0, 0.0, 1.0, 0.0])
    for R in (rpy_to_matrix(0.0, 0.0, math.pi), rotation_z(math.pi), rotation_z(-math.pi)):
        np.testing.assert_allclose(R, flip, atol=1e-15)
        q = matrix_to_quat(R)
        # w ≈ ±1e-16 is rounding: w ≥ 0 holds, and z = ±1 follows the sign w had
        assert q[3] >= 0.0
        np.testing.assert_allclose(np.abs(q), [0.0, 0.0, 1.0, 0.0], atol=1e-15)
        np.testing.assert_allclose(quat_to_matrix(q), R, atol=1e-15)
    np.testing.assert_allclose(rotvec_to_quat([0.0, 0.0, math.pi]), [0, 0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(quat_to_rotvec([0.0, 0.0, 1.0, 0.0]), [0, 0, math.pi], atol=1e-15)
    # the iCub's bundled scenarios turn the base by a yaw of π (its x axis points back)
    np.testing.assert_allclose(
        rpy_to_matrix(0.0, 0.0, 3.14159265) @ [1, 0, 0], [-1, 0, 0], atol=1e-8
    )


def test_normalisation() -> None:
    q = np.array([1.0, -2.0, 3.0, 4.0])
    unit = normalize_quat(q)
    assert np.linalg.norm(unit) == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(unit, q / math.sqrt(30.0), rtol=1e-15)
    # a quaternion of any norm is the rotation of its unit quaternion; ±q are the same
    np.testing.assert_allclose(quat_to_matrix(q), quat_to_matrix(unit), atol=1e-15)
    np.testing.assert_array_equal(quat_to_matrix(-q), quat_to_matrix(q))
    np.testing.assert_allclose(quat_to_rotvec(1e3 * q), quat_to_rotvec(unit), rtol=1e-14)
    np.testing.assert_array_equal(
        matrix_to_quat(quat_to_matrix(-unit)), matrix_to_quat(quat_to_matrix(unit))
    )


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: normalize_quat([0.0, 0.0, 0.0, 0.0]), "cannot be normalised"),
        (lambda: normalize_quat([0.0, 0.0, 0.0, 1e-10]), "cannot be normalised"),
        (lambda: normalize_quat([np.nan, 0.0, 0.0, 1.0]), "cannot be normalised"),
        (lambda: quat_to_matrix([0.0, 0.0, 0.0, 0.0]), "is not a rotation"),
        (lambda: quat_to_matrix([np.inf, 0.0, 0.0, 1.0]), "is not a rotation"),
        (lambda: quat_to_rotvec([0.0, 0.0, 0.0, 0.0]), "cannot be normalised"),
        (lambda: quat_to_matrix([0.0, 0.0, 1.0]), r"must have shape \(4,\), got \(3,\)"),
        (lambda: matrix_to_quat(np.eye(4)), r"must have shape \(3, 3\), got \(4, 4\)"),
        (lambda: matrices_to_quats(np.eye(3)), r"shape \(N, 3, 3\), got \(3, 3\)"),
        (lambda: rotvec_to_quat([0.0, 1.0]), r"must have shape \(3,\)"),
    ],
)
def test_bad_input_raises_geometry_error(call, message: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(GeometryError, match=message) as exc:
        call()
    assert isinstance(exc.value, LqpscenError) and isinstance(exc.value, ValueError)


# --- the vectorised form ------------------------------------------------------------------


def test_matrices_to_quats_gives_the_scalar_bits() -> None:
    rng = np.random.default_rng(11)
    rotations = np.array(_branch_matrices() + [pin.exp3(rng.normal(size=3)) for _ in range(300)])
    batch = matrices_to_quats(rotations)
    expected = np.array([matrix_to_quat(R) for R in rotations])
    np.testing.assert_array_equal(batch, expected)
    assert matrices_to_quats(np.zeros((0, 3, 3))).shape == (0, 4)


# --- roll-pitch-yaw -------------------------------------------------------------------------


def _elementary(axis: int, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    i, j = [k for k in range(3) if k != axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    if axis == 1:  # Ry: the sine terms swap sign (z × x = y)
        R[i, j], R[j, i] = s, -s
    return R


@pytest.mark.parametrize("seed", range(3))
def test_rpy_is_yaw_then_pitch_then_roll_about_fixed_axes(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for r, p, y in rng.uniform(-math.pi, math.pi, size=(50, 3)):
        R = rpy_to_matrix(r, p, y)
        _is_rotation(R)
        expected = _elementary(2, y) @ _elementary(1, p) @ _elementary(0, r)
        np.testing.assert_allclose(R, expected, atol=1e-15)
        np.testing.assert_allclose(R, pin.rpy.rpyToMatrix(r, p, y), atol=1e-15)
        np.testing.assert_allclose(rotation_z(y), rpy_to_matrix(0.0, 0.0, y), atol=0)


def test_rpy_known_rotations() -> None:
    half = math.pi / 2
    np.testing.assert_allclose(rpy_to_matrix(half, 0, 0) @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(rpy_to_matrix(0, half, 0) @ [0, 0, 1], [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(rpy_to_matrix(0, 0, half) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    np.testing.assert_array_equal(rpy_to_matrix(0.0, 0.0, 0.0), np.eye(3))


# --- rotation vectors ---------------------------------------------------------------------


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-9, 1e-7, 1e-3, 1.0, 3.0, np.pi - 1e-9])
def test_rotation_vector_conversions_match_log3_and_exp3(angle: float) -> None:
    rng = np.random.default_rng(int(angle * 1e3))
    axis = rng.normal(size=3)
    rotvec = axis / np.linalg.norm(axis) * angle
    quat = rotvec_to_quat(rotvec)
    assert quat[3] >= 0.0
    np.testing.assert_allclose(quat_to_matrix(quat), pin.exp3(rotvec), rtol=0, atol=1e-15)
    np.testing.assert_allclose(quat_to_rotvec(quat), rotvec, rtol=1e-14, atol=1e-20)
    # and against the matrix logarithm, away from π where log3 itself is accurate
    if angle < 3.0:
        np.testing.assert_allclose(quat_to_rotvec(quat), pin.log3(pin.exp3(rotvec)), atol=1e-14)
    # -q is the same rotation: the rotation vector must not change
    np.testing.assert_allclose(quat_to_rotvec(-quat), rotvec, rtol=1e-14, atol=1e-20)


def test_matrix_to_quat_is_pinocchio_s_to_the_last_bit_up_to_the_sign() -> None:
    """Both branches (positive trace, and each largest diagonal entry), on rotations and
    on slightly non-orthonormal matrices."""
    rng = np.random.default_rng(6)
    mats = []
    for _ in range(3000):
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        R = np.asarray(pin.Quaternion(quat[3], *quat[:3]).toRotationMatrix())
        mats += [R, R + rng.normal(size=(3, 3)) * 1e-9]
    mats += [pin.rpy.rpyToMatrix(0.0, 0.0, np.pi), pin.rpy.rpyToMatrix(np.pi, 0, 0), np.eye(3)]
    branches = set()
    for R in mats:
        q = pin.Quaternion(R)
        want = np.array([q.x, q.y, q.z, q.w])
        if want[3] < 0:
            want = -want
        assert matrix_to_quat(R).tobytes() == want.tobytes(), R
        branches.add(-1 if np.trace(R) > 0 else int(np.argmax(np.diag(R))))
    assert branches == {-1, 0, 1, 2}
