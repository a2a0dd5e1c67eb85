"""The built-in robot profiles: each loads, its feet and SRDF exist on the model, and
``robot.model`` accepts exactly the registered names."""

from __future__ import annotations

import pytest

from lqpscen.api import validate_text
from lqpscen.errors import ModelError, SpecError
from lqpscen.model import Robot, robot_profile
from lqpscen.spec.robots import robot_models

# name → (actuated joints, mass in kg)
EXPECTED = {"icub": (32, 33.1), "talos": (32, 90.3), "g1": (29, 33.3), "panda": (9, 17.5)}


def test_the_builtin_profiles_are_registered() -> None:
    assert list(robot_models()) == ["icub", "talos", "g1", "panda"]


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_profile_loads_with_its_feet(name: str) -> None:
    robot = Robot.builtin(name)
    na, mass = EXPECTED[name]
    assert robot.na == na
    assert robot.total_mass == pytest.approx(mass, abs=0.1)
    assert robot.profile is robot_profile(name)
    for foot in robot.profile.feet.values():  # a fixed-base arm has none
        assert foot.body in robot.body_names
        assert foot.frame in robot.frame_names
    # every mesh of the URDF was found (the simulator and the recording get these)
    assert robot.package_dirs and all(d.is_dir() for d in robot.package_dirs.values())


def test_talos_srdf_half_sitting_and_disabled_pairs() -> None:
    robot = Robot.builtin("talos")
    assert robot.srdf is not None
    posture = robot.srdf.posture("half_sitting", robot.joint_names)
    assert posture["leg_left_4_joint"] == pytest.approx(0.859395)
    assert set(posture) <= set(robot.joint_names) and len(posture) == 30
    links = set(robot.body_names)
    pairs = robot.srdf.disabled_collisions
    assert len(pairs) > 100 and all(a in links and b in links for a, b, _ in pairs)
    with pytest.raises(ModelError, match=r"unknown SRDF state 'half_siting' \(did you mean"):
        robot.srdf.posture("half_siting", robot.joint_names)


def test_unknown_profile_lists_the_valid_ones() -> None:
    with pytest.raises(
        ModelError,
        match=r"unknown robot model 'tallos' \(did you mean 'talos'\?\); "
        r"valid: icub, talos, g1, panda",
    ):
        Robot.builtin("tallos")


def test_robot_model_is_a_literal_of_the_profiles() -> None:
    text = '[scenario]\nname = "t"\nduration = 1.0\n[robot]\nmodel = "{}"\n'
    for name in EXPECTED:
        assert validate_text(text.format(name)).robot.builtin == name
    with pytest.raises(SpecError) as info:
        validate_text(text.format("tallos"))
    assert (
        "robot.model: unknown value 'tallos' (did you mean 'talos'?); "
        "valid: icub, talos, g1, panda" in (str(info.value))
    )
