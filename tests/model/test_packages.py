"""package:// resolution (lqpscen.model.packages): the search order, the errors, and
the located error ``validate`` gives for a mesh that cannot be found."""

from __future__ import annotations

from pathlib import Path

import pytest

from lqpscen.api import validate
from lqpscen.errors import SpecError
from lqpscen.model.packages import PackageError, Packages, installed_share_dirs

URDF = """<?xml version="1.0"?>
<robot name="meshy">
  <link name="base">
    <inertial><mass value="1.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="package://{pkg}/meshes/base.stl"/></geometry></visual>
    <collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision>
  </link>
</robot>
"""

SCENARIO = """[scenario]
name = "meshy"
duration = 1.0

[robot]
urdf = "robot/meshy.urdf"
base = "fixed"
{packages}
"""


def _package(root: Path, name: str = "pkg", dir_name: str | None = None) -> Path:
    d = root / (dir_name or name)
    (d / "meshes").mkdir(parents=True)
    (d / "meshes" / "base.stl").write_text("solid x\nendsolid x\n")
    return d


URI = "package://pkg/meshes/base.stl"


def test_search_order(tmp_path: Path) -> None:
    urdf = tmp_path / "r.urdf"
    explicit = _package(tmp_path / "explicit", dir_name="anything")
    ros = _package(tmp_path / "ros")
    ament = _package(tmp_path / "ament" / "share")
    env = {"ROS_PACKAGE_PATH": str(tmp_path / "ros"), "AMENT_PREFIX_PATH": str(tmp_path / "ament")}
    assert Packages({"pkg": explicit}, env=env).resolve(URI, urdf) == explicit / "meshes/base.stl"
    assert Packages(env=env).resolve(URI, urdf) == ros / "meshes/base.stl"
    env.pop("ROS_PACKAGE_PATH")
    assert Packages(env=env).resolve(URI, urdf) == ament / "meshes/base.stl"
    # a ROS_PACKAGE_PATH entry may be the package directory itself
    only = _package(tmp_path / "single")
    assert Packages(env={"ROS_PACKAGE_PATH": str(only)}).resolve(URI, urdf) == (
        only / "meshes/base.stl"
    )
    # the installed descriptions come after the environment
    share = dict(installed_share_dirs())["example-robot-data"]
    talos = "package://example-robot-data/robots/talos_data/srdf/talos.srdf"
    assert Packages(env={}).resolve(talos, urdf) == share / talos[len("package://") :]
    shadow = tmp_path / "shadow" / "example-robot-data" / "robots" / "talos_data" / "srdf"
    shadow.mkdir(parents=True)
    (shadow / "talos.srdf").write_text("<robot/>")
    env2 = {"ROS_PACKAGE_PATH": str(tmp_path / "shadow")}
    assert Packages(env=env2).resolve(talos, urdf) == shadow / "talos.srdf"


def test_a_named_package_is_looked_for_nowhere_else(tmp_path: Path) -> None:
    _package(tmp_path / "ros")
    empty = tmp_path / "empty"
    empty.mkdir()
    env = {"ROS_PACKAGE_PATH": str(tmp_path / "ros")}
    with pytest.raises(PackageError) as info:
        Packages({"pkg": empty}, env=env).resolve(URI, tmp_path / "r.urdf")
    assert info.value.explicit and info.value.package == "pkg"
    assert f"robot.packages.pkg = '{empty}' does not hold it" in str(info.value)


def test_not_found_lists_the_roots_searched(tmp_path: Path) -> None:
    _package(tmp_path / "ros", "pkg_description")
    env = {"ROS_PACKAGE_PATH": str(tmp_path / "ros"), "AMENT_PREFIX_PATH": str(tmp_path / "a")}
    with pytest.raises(PackageError) as info:
        Packages(env=env).resolve("package://pkg_descripton/m.stl", tmp_path / "r.urdf")
    message = str(info.value)
    assert message.startswith(
        "'package://pkg_descripton/m.stl' not found: package 'pkg_descripton' "
        "(did you mean 'pkg_description'?) is not in any root searched: "
        f"{tmp_path / 'ros'} (ROS_PACKAGE_PATH); {tmp_path / 'a' / 'share'} (AMENT_PREFIX_PATH); "
    )
    assert "(installed example-robot-data)" in message
    assert message.endswith("; give its directory in robot.packages.pkg_descripton")
    assert not info.value.explicit


def test_check_urdf_names_the_link(tmp_path: Path) -> None:
    urdf = tmp_path / "r.urdf"
    urdf.write_text(URDF.format(pkg="pkg"))
    d = _package(tmp_path / "pk", dir_name="x")
    assert Packages({"pkg": d}, env={}).check_urdf(urdf) == {"pkg": d}
    with pytest.raises(PackageError, match="^link 'base': visual mesh 'package://pkg/"):
        Packages(env={}).check_urdf(urdf)
    with pytest.raises(PackageError, match="package 'pkg': '.*nowhere' is not a directory"):
        Packages({"pkg": tmp_path / "nowhere"}, env={}).check_urdf(urdf)


def _scenario(tmp_path: Path, packages: str = "") -> Path:
    (tmp_path / "robot").mkdir()
    (tmp_path / "robot" / "meshy.urdf").write_text(URDF.format(pkg="pkg"))
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO.format(packages=packages))
    return path


def test_validate_locates_a_missing_mesh_at_robot_urdf(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    path = _scenario(tmp_path)
    with pytest.raises(SpecError) as info:
        validate(path)
    (d,) = info.value.diagnostics
    assert (d.line, d.key) == (6, "robot.urdf")
    assert "robot.urdf: link 'base': visual mesh 'package://pkg/meshes/base.stl' not found" in (
        d.message
    )
    assert "root searched" in d.message and "robot.packages.pkg" in d.message
    # found through ROS_PACKAGE_PATH, the same scenario validates
    _package(tmp_path / "ros")
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "ros"))
    assert validate(path).robot.urdf == "robot/meshy.urdf"


def test_validate_locates_a_wrong_package_at_robot_packages(tmp_path: Path) -> None:
    path = _scenario(tmp_path, '[robot.packages]\npkg = "meshes_here"\n')
    (tmp_path / "meshes_here").mkdir()
    with pytest.raises(SpecError) as info:
        validate(path)
    (d,) = info.value.diagnostics
    assert (d.line, d.key) == (9, "robot.packages.pkg")
    assert "robot.packages.pkg = " in d.message and "does not hold it" in d.message
    # relative to the scenario file: the right directory validates
    _package(tmp_path, dir_name="meshes_here2")
    path.write_text(SCENARIO.format(packages='[robot.packages]\npkg = "meshes_here2"\n'))
    assert validate(path).robot.packages == {"pkg": "meshes_here2"}


def test_installed_files_read_from_the_record_are_the_distributions_files() -> None:
    from importlib.metadata import PackageNotFoundError, distribution

    from lqpscen.model.packages import INSTALLED_DESCRIPTIONS, _installed_parts

    for name in INSTALLED_DESCRIPTIONS:
        try:
            dist = distribution(name)
        except PackageNotFoundError:
            continue
        assert list(_installed_parts(dist)) == [f.parts for f in dist.files or ()]


def test_check_urdf_finds_each_package_where_package_dir_does() -> None:
    from lqpscen.model.packages import mesh_uris
    from lqpscen.model.profiles import robot_profile

    for robot in ("icub", "talos"):
        urdf = robot_profile(robot).urdf()
        dirs = Packages().check_urdf(urdf)
        first = {}
        for _, _, uri in mesh_uris(urdf):
            name, _, rest = uri[len("package://") :].partition("/")
            first.setdefault(name, rest)
        assert dirs and dirs == {n: Packages().package_dir(n, r, urdf) for n, r in first.items()}
