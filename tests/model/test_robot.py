"""Names, limits, contact geometry and initial states of the Robot."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from lqpscen.errors import ModelError
from lqpscen.model import ICUB_LIMITS, LimitOverride, Robot, icub_urdf_path


def _urdf_limit(joint: str) -> tuple[float, float]:
    root = ET.parse(icub_urdf_path()).getroot()
    for j in root.findall("joint"):
        if j.get("name") == joint:
            lim = j.find("limit")
            assert lim is not None
            return float(lim.get("effort", "nan")), float(lim.get("velocity", "nan"))
    raise KeyError(joint)


def test_layout_of_the_free_floating_and_fixed_icub(icub: Robot, icub_fixed: Robot) -> None:
    assert (icub.nq, icub.nv, icub.na, icub.n_base) == (39, 38, 32, 6)
    assert (icub_fixed.nq, icub_fixed.nv, icub_fixed.na, icub_fixed.n_base) == (32, 32, 32, 0)
    assert icub.joint_names == icub_fixed.joint_names
    for i, name in enumerate(icub.joint_names):
        jid = icub.model.getJointId(name)
        assert icub.model.joints[jid].idx_v == 6 + i
    np.testing.assert_array_equal(icub.S[:, 6:], np.eye(32))
    np.testing.assert_array_equal(icub.S[:, :6], 0.0)
    assert {"l_sole", "r_sole", "l_hand", "r_hand", "chest", "head", "root_link"} <= set(
        icub.frame_names
    )
    assert {"l_foot", "r_foot"} <= set(icub.bodies_with_collision) <= set(icub.body_names)


def test_limits_merge_urdf_then_profile_then_overrides() -> None:
    robot = Robot.icub(
        limit_overrides={
            "torso_pitch": LimitOverride(tau_max=12.0),
            "l_knee": LimitOverride(q_max=-0.1),
        }
    )
    lim = robot.limits
    i = robot.joint_index
    # legs: URDF values
    effort, velocity = _urdf_limit("l_hip_pitch")
    assert lim.tau_max[i("l_hip_pitch")] == effort and lim.v_max[i("l_hip_pitch")] == velocity
    # upper body: the URDF's placeholder replaced by the built-in profile
    assert _urdf_limit("l_elbow")[0] == 50000.0
    assert lim.tau_max[i("l_elbow")] == ICUB_LIMITS["l_elbow"].tau_max
    # the scenario's override on top, other fields of the same joint untouched
    assert lim.tau_max[i("torso_pitch")] == 12.0
    assert lim.v_max[i("torso_pitch")] == ICUB_LIMITS["torso_pitch"].v_max
    assert lim.q_max[i("l_knee")] == -0.1
    assert lim.q_min[i("l_knee")] == robot.model.lowerPositionLimit[7 + i("l_knee")]
    # every joint of the built-in iCub has finite position limits and realistic bounds
    assert np.all(np.isfinite(lim.q_min)) and np.all(np.isfinite(lim.q_max))
    assert np.all(lim.q_min < lim.q_max)
    assert lim.tau_max.max() <= 60.0 and lim.v_max.max() <= 10.0
    assert lim.of("l_knee") == LimitOverride(
        lim.q_min[i("l_knee")], -0.1, lim.v_max[i("l_knee")], lim.tau_max[i("l_knee")]
    )
    # from_urdf alone keeps the URDF's placeholders
    raw = Robot.from_urdf(icub_urdf_path())
    assert raw.limits.tau_max[raw.joint_index("l_elbow")] == 50000.0


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ({"l_elbw": LimitOverride(tau_max=1.0)}, "unknown joint 'l_elbw' (did you mean 'l_elbow'"),
        ({"l_elbow": LimitOverride(tau_max=-1.0)}, "tau_max of joint 'l_elbow' must be > 0"),
        ({"l_elbow": LimitOverride(v_max=0.0)}, "v_max of joint 'l_elbow' must be > 0"),
        (
            {"l_elbow": LimitOverride(q_min=1.0, q_max=0.5)},
            "joint 'l_elbow' has q_min 1 >= q_max 0.5",
        ),
        ({"l_elbow": LimitOverride(q_max=float("nan"))}, "q_max of joint 'l_elbow' is not finite"),
    ],
)
def test_bad_limit_overrides_raise(override: dict[str, LimitOverride], message: str) -> None:
    with pytest.raises(ModelError) as err:
        Robot.icub(limit_overrides=override)
    assert message in str(err.value)


def test_unknown_names_raise_with_did_you_mean(icub: Robot) -> None:
    with pytest.raises(ModelError, match=r"unknown frame 'l_hnd' \(did you mean 'l_hand'"):
        icub.frame_id("l_hnd")
    with pytest.raises(ModelError, match=r"unknown joint 'l_kne' \(did you mean 'l_knee'"):
        icub.joint_index("l_kne")
    with pytest.raises(ModelError, match=r"unknown body 'l_fot' \(did you mean 'l_foot'"):
        icub.contact_points("l_fot")
    with pytest.raises(ModelError, match="URDF file not found"):
        Robot.from_urdf("/nonexistent/robot.urdf")


def test_contact_points_of_the_foot_are_its_sole_box(icub: Robot) -> None:
    cps = icub.contact_points("l_foot")
    assert cps.body == "l_foot" and cps.frame == "l_foot" and cps.points.shape == (4, 3)
    s = icub.neutral()
    icub.update(s)
    M = icub.frame_pose(cps.frame)
    world = cps.points @ M.rotation.T + M.translation
    sole = icub.frame_pose("l_sole").translation
    below = sole[2] - world[:, 2]
    assert np.ptp(below) < 1e-9  # the four corners are level at the neutral posture
    # the URDF puts the sole's collision box about 1 cm below the l_sole frame: contact
    # points come from that geometry, where the simulator touches, not from l_sole
    assert 0.008 < below[0] < 0.012
    extent = np.sort(np.ptp(world[:, :2], axis=0))
    np.testing.assert_allclose(extent, [0.072, 0.16], atol=1e-9)
    # the bottom face of the 1 mm box: half a millimetre below the box centre (URDF z = 0.014)
    np.testing.assert_allclose(np.abs(cps.points[:, 2]), 0.0145, atol=1e-12)


def test_contact_points_refused_without_geometry(icub: Robot) -> None:
    with pytest.raises(
        ModelError, match=r"body 'l_sole' has no collision geometry.*l_foot, r_hip_1"
    ):
        icub.contact_points("l_sole")
    with pytest.raises(ModelError, match=r"unknown body 'l_fot' \(did you mean 'l_foot'"):
        icub.contact_points("l_fot")


def test_state_from_posture(icub: Robot) -> None:
    s = icub.state_from_posture(
        {"l_knee": -0.6, "torso_pitch": 0.2}, [0.1, 0.2, 0.6], [0, 0, 0, 2.0]
    )
    assert s.q[7 + icub.joint_index("l_knee")] == -0.6
    assert s.q[7 + icub.joint_index("torso_pitch")] == 0.2
    np.testing.assert_array_equal(s.q[:3], [0.1, 0.2, 0.6])
    np.testing.assert_array_equal(s.q[3:7], [0, 0, 0, 1.0])
    np.testing.assert_array_equal(s.v, 0.0)
    with pytest.raises(ModelError, match="outside its limits"):
        icub.state_from_posture({"l_knee": 0.5})
    with pytest.raises(ModelError, match="unknown joint"):
        icub.state_from_posture({"knee": 0.5})


@pytest.mark.parametrize("hip", [0.0, 0.3])
def test_standing_state_puts_flat_soles_on_the_ground(icub: Robot, hip: float) -> None:
    """With hip 0.3 and knee −0.6 and ankles at 0 the soles would tilt by 0.3 rad with an upright
    base: the base must be pitched so they lie flat, the lowest point at the ground height."""
    posture = {"l_hip_pitch": hip, "r_hip_pitch": hip, "l_knee": -2 * hip, "r_knee": -2 * hip}
    s = icub.standing_state(posture, ground_height=0.05)
    icub.update(s)
    zs = []
    for foot in ("l_foot", "r_foot"):
        cps = icub.contact_points(foot)
        M = icub.frame_pose(cps.frame)
        zs.append((cps.points @ M.rotation.T + M.translation)[:, 2])
    zs_all = np.concatenate(zs)
    assert abs(zs_all.min() - 0.05) < 1e-12
    assert np.ptp(zs_all) < 1e-4  # soles flat and level (the model's feet differ by ~30 µm)
    np.testing.assert_array_equal(s.q[:2], 0.0)
    if hip:
        pitch = pin.rpy.matrixToRpy(pin.Quaternion(s.q[3:7]).matrix())[1]
        assert abs(abs(pitch) - hip) < 0.02


def test_fixed_base_model_has_the_same_contact_geometry(icub: Robot) -> None:
    """Contact points come from the URDF's XML, not from meshes, with either base."""
    robot = Robot.from_urdf(icub_urdf_path(), floating_base=False)
    np.testing.assert_array_equal(
        robot.contact_points("r_foot").points, icub.contact_points("r_foot").points
    )
