"""The sensor: delay, bias, noise statistics and seeding (lqpscen.control.sensing)."""

from __future__ import annotations

import numpy as np

from lqpscen.control.sensing import Sensor, sensed_columns
from lqpscen.maths.rotations import quat_to_matrix, quat_to_rotvec
from lqpscen.maths.seeding import stream
from lqpscen.model.state import State
from lqpscen.spec.realism import SensingSpec

JOINTS = ("a", "b", "c")


def _state(k: float) -> State:
    """A floating-base state whose every coordinate tells the step k."""
    q = np.concatenate([[k, 2 * k, 3 * k], [0.0, 0.0, 0.0, 1.0], [k, -k, 0.5 * k]])
    return State(q, np.full(9, k))


def test_a_delay_of_d_steps_reads_the_state_of_d_steps_ago_and_x0_before() -> None:
    sensor = Sensor(SensingSpec(delay=2), JOINTS, True, seed=0)
    seen = [sensor.sense(_state(float(k))).v[0] for k in range(6)]
    assert seen == [0.0, 0.0, 0.0, 1.0, 2.0, 3.0]


def test_bias_is_added_per_joint_and_the_true_state_is_left_alone() -> None:
    spec = SensingSpec.model_validate(
        {"bias": {"joint_position": 0.01, "joints": {"b": 0.02}, "base_position": [0, 0, 0.1]}}
    )
    true = _state(1.0)
    kept = true.copy()
    out = Sensor(spec, JOINTS, True, seed=0).sense(true)
    np.testing.assert_allclose(out.q[7:] - true.q[7:], [0.01, 0.03, 0.01], rtol=0, atol=1e-15)
    np.testing.assert_allclose(out.q[:3] - true.q[:3], [0, 0, 0.1], atol=1e-15)
    np.testing.assert_array_equal(true.q, kept.q)


def test_noise_has_the_standard_deviation_asked_and_a_unit_quaternion() -> None:
    spec = SensingSpec.model_validate(
        {"noise": {"joint_position": 0.01, "joint_velocity": 0.1, "base_orientation": 0.02}}
    )
    sensor = Sensor(spec, JOINTS, True, seed=3)
    true = _state(0.0)
    draws = [sensor.sense(true) for _ in range(4000)]
    dq = np.array([d.q[7:] for d in draws])
    dv = np.array([d.v for d in draws])
    rot = np.array([quat_to_rotvec(d.q[3:7]) for d in draws])  # from the identity
    # 4000 draws: the sample std is within 5 % of sigma with overwhelming probability
    np.testing.assert_allclose(dq.std(axis=0), 0.01, rtol=0.05)
    np.testing.assert_allclose(dv[:, 6:].std(axis=0), 0.1, rtol=0.05)
    np.testing.assert_allclose(rot.std(axis=0), 0.02, rtol=0.05)
    assert np.all(dv[:, :6] == 0.0)  # no base velocity noise asked
    norms = np.linalg.norm([d.q[3:7] for d in draws], axis=1)
    np.testing.assert_allclose(norms, 1.0, atol=1e-12)
    np.testing.assert_allclose(
        quat_to_matrix(draws[0].q[3:7]) @ quat_to_matrix(draws[0].q[3:7]).T, np.eye(3), atol=1e-12
    )


def test_the_same_seed_draws_the_same_noise_and_streams_are_independent() -> None:
    spec = SensingSpec.model_validate({"noise": {"joint_position": 0.01}})
    a = [Sensor(spec, JOINTS, False, seed=5).sense(State(np.zeros(3), np.zeros(3))).q for _ in "xy"]
    np.testing.assert_array_equal(a[0], a[1])
    other = Sensor(spec, JOINTS, False, seed=6).sense(State(np.zeros(3), np.zeros(3))).q
    assert not np.array_equal(a[0], other)
    assert stream(5, "sensing").random() != stream(5, "actuation").random()


def test_the_row_matches_the_columns() -> None:
    sensor = Sensor(SensingSpec(delay=1), JOINTS, True, seed=0)
    sensor.sense(_state(1.0))
    assert len(sensor.row()) == len(sensed_columns(JOINTS, True)) == 3 + 3 + 7
