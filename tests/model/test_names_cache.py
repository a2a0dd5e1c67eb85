"""The on-disk names cache (lqpscen.model.names_cache): a hit answers what a cold
computation answers, without building the model; a corrupt file is rebuilt; the
environment switches it off and chooses its directory."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lqpscen.model import names, names_cache
from lqpscen.model.robot import Robot
from lqpscen.spec.robot_names import RobotNames

BODIES = ("l_foot", "r_foot", "l_hand", "chest", "base_link", "no_such_body")


@pytest.fixture
def cache_home(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.delenv("LQPSCEN_NO_CACHE", raising=False)
    monkeypatch.setattr(names, "_CACHE", {})
    return tmp_path / "lqpscen" / "names"


def _icub() -> RobotNames:
    return names.robot_names(names.builtin_urdf("icub"), True, "icub")


def _answers(n: RobotNames) -> dict[str, object]:
    srdf = n.robot.srdf
    return {
        "joints": n.joints,
        "frames": n.frames,
        "bodies": n.bodies,
        "limits": n.limits,
        "contacts": {b: n.contact_problem(b) for b in BODIES},
        "srdf": None if srdf is None else {s: srdf.posture(s, n.joints) for s in srdf.states},
        "gains": n.robot.profile.position_gains,
    }


def _no_model(monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("the model was built on a cache hit")

    monkeypatch.setattr(Robot, "builtin", classmethod(refuse))
    monkeypatch.setattr(Robot, "from_urdf", classmethod(refuse))


def test_hit_equals_cold_computation(cache_home: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("LQPSCEN_NO_CACHE", "1")
    cold = _answers(_icub())
    assert not cache_home.exists()  # disabled: nothing written
    monkeypatch.delenv("LQPSCEN_NO_CACHE")
    names._CACHE.clear()
    first = _answers(_icub())  # a miss: computes, writes the record and its contact answers
    files = list(cache_home.glob("*.json"))
    assert len(files) == 1
    names._CACHE.clear()
    _no_model(monkeypatch)
    hit = _answers(_icub())
    assert hit == cold == first
    assert cold["contacts"]["l_foot"] is None and cold["contacts"]["base_link"] is not None
    assert "unknown body 'no_such_body'" in str(cold["contacts"]["no_such_body"])


def test_corrupt_or_foreign_file_is_rebuilt(
    cache_home: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    expected = _answers(_icub())
    (file,) = cache_home.glob("*.json")
    wrong_types = json.loads(file.read_text())
    wrong_types["frames"] = [1, 2]
    for garbage in (
        "{not json",
        json.dumps({"format": names_cache.FORMAT, "joints": 3}),
        json.dumps(wrong_types),
        "",
    ):
        file.write_text(garbage)
        names._CACHE.clear()
        assert _answers(_icub()) == expected
        assert names_cache.read_record(file) is not None  # rewritten whole
    file.write_bytes(b"\xff\xfe\x00")
    names._CACHE.clear()
    assert _answers(_icub()) == expected


def test_key_follows_the_urdf_bytes(tmp_path: Path, cache_home: Path) -> None:
    from lqpscen.model.packages import Packages

    urdf = tmp_path / "a.urdf"
    urdf.write_text("<robot name='a'/>")
    k1 = names_cache.cache_key(urdf, True, None, Packages(), None)
    urdf.write_text("<robot name='b'/>")
    assert names_cache.cache_key(urdf, True, None, Packages(), None) != k1
    assert names_cache.cache_key(urdf, False, None, Packages(), None) != names_cache.cache_key(
        urdf, True, None, Packages(), None
    )


def test_cache_directory_from_the_environment(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("LQPSCEN_NO_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert names_cache.cache_dir() == tmp_path / "xdg" / "lqpscen" / "names"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert names_cache.cache_dir() == tmp_path / "home" / ".cache" / "lqpscen" / "names"
    monkeypatch.setenv("LQPSCEN_NO_CACHE", "1")
    assert names_cache.cache_dir() is None


def test_a_hit_resolves_the_recorded_meshes_again(
    tmp_path: Path, cache_home: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from lqpscen.errors import ModelError
    from lqpscen.model import packages

    mesh = tmp_path / "meshes" / "base.stl"
    mesh.parent.mkdir()
    mesh.write_text("solid x\nendsolid x\n")
    urdf = tmp_path / "meshy.urdf"
    urdf.write_text(
        "<robot name='meshy'><link name='base'><inertial><mass value='1'/>"
        "<inertia ixx='0.01' iyy='0.01' izz='0.01' ixy='0' ixz='0' iyz='0'/></inertial>"
        "<visual><geometry><mesh filename='meshes/base.stl'/></geometry></visual>"
        "</link></robot>"
    )
    names.robot_names(str(urdf), False)  # a miss: the record keeps the mesh URIs
    (file,) = cache_home.glob("*.json")
    assert json.loads(file.read_text())["meshes"] == [["base", "visual", "meshes/base.stl"]]

    def no_parse(path: Path) -> list[tuple[str, str, str]]:
        raise AssertionError("the URDF was parsed on a cache hit")

    monkeypatch.setattr(packages, "mesh_uris", no_parse)
    names._CACHE.clear()
    names.robot_names(str(urdf), False)  # a hit: the recorded URIs, resolved
    mesh.unlink()
    names._CACHE.clear()
    with pytest.raises(ModelError, match="link 'base': visual mesh 'meshes/base.stl' not found"):
        names.robot_names(str(urdf), False)
