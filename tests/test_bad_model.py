"""Bad robot descriptions and joint maps: one exception root, messages that name the value."""

from __future__ import annotations

from pathlib import Path

import pytest

import biped_pin
from biped_pin.errors import InertiaError, JointMapError, ModelError, UrdfError
from biped_pin.model.loader import default_urdf_path

GOOD = default_urdf_path().read_text()


def _write(tmp_path: Path, text: str, name: str = "robot.urdf") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _replace_inertia(old_mass: str, new: str) -> str:
    start = GOOD.index("<inertial>", GOOD.index('<link name="right_shank">'))
    end = GOOD.index("</inertial>", start) + len("</inertial>")
    return GOOD[:start] + new + GOOD[end:]


@pytest.mark.parametrize(
    ("text", "error", "match"),
    [
        ("<robot name='x'><link name='a'>", UrdfError, "not well-formed XML"),
        ("<model/>", UrdfError, "root element is <model>"),
        (
            _replace_inertia("", ""),
            ModelError,
            "joint 'right_knee' \\(role right_knee\\) moves a body of zero mass",
        ),
        (
            GOOD.replace('name="right_knee" type="revolute"', 'name="right_knee" type="prismatic"'),
            JointMapError,
            "only 1-DOF revolute",
        ),
        (
            _replace_inertia(
                "", '<inertial><mass value="-1"/><inertia ixx="1" iyy="1" izz="1"/></inertial>'
            ),
            InertiaError,
            "mass -1 kg",
        ),
        (
            _replace_inertia(
                "", '<inertial><mass value="0"/><inertia ixx="1" iyy="1" izz="1"/></inertial>'
            ),
            InertiaError,
            "mass 0 kg but inertia",
        ),
        (
            _replace_inertia(
                "", '<inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="-1"/></inertial>'
            ),
            InertiaError,
            "not positive definite",
        ),
        (
            _replace_inertia(
                "", '<inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="3"/></inertial>'
            ),
            InertiaError,
            "triangle inequality",
        ),
        (
            _replace_inertia(
                "", '<inertial><mass value="nan"/><inertia ixx="1" iyy="1" izz="1"/></inertial>'
            ),
            UrdfError,
            "must be finite",
        ),
        (
            GOOD.replace('xyz="0 0 -0.42874999999999996"', 'xyz="0 0 inf"', 1),
            UrdfError,
            "must be finite",
        ),
    ],
    ids=[
        "malformed",
        "not-robot",
        "no-inertial",
        "prismatic",
        "negative-mass",
        "zero-mass",
        "not-pd",
        "triangle",
        "nan-mass",
        "inf-length",
    ],
)
def test_bad_urdf(tmp_path, text, error, match) -> None:
    with pytest.raises(error, match=match):
        biped_pin.load_model(_write(tmp_path, text))


def test_missing_file_and_suffix(tmp_path) -> None:
    with pytest.raises(UrdfError, match="does not exist"):
        biped_pin.load_model(tmp_path / "nope.urdf")
    with pytest.raises(UrdfError, match=r"expected '\.urdf' or '\.xacro'"):
        biped_pin.load_model(_write(tmp_path, GOOD, "robot.sdf"))


def test_xacro_macro_error(tmp_path) -> None:
    xacro = (
        '<robot name="x" xmlns:xacro="http://www.ros.org/wiki/xacro">'
        "<xacro:undefined_macro/></robot>"
    )
    with pytest.raises(UrdfError, match="xacro expansion"):
        biped_pin.load_model(_write(tmp_path, xacro, "r.urdf.xacro"))


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ('[roles]\nright_hip = { joint = "hip_r" }\n', "absent from"),
        (
            '[roles]\nright_hip = { joint = "right_hip" }\nleft_hip = { joint = "right_hip" }\n',
            "mapped twice",
        ),
        ('[roles]\nright_elbow = { joint = "right_hip" }\n', "unknown role 'right_elbow'"),
        ('[roles]\nright_hip = { joint = "right_hip", sign = 2 }\n', "sign 2; use 1 or -1"),
        ('[roles]\nright_hip = { joint = "right_hip", offset = nan }\n', "offset nan"),
        ('[roles]\nright_hip = { joint = "right_toe_fixed" }\n', "absent from"),
        ('colour = "red"\n[roles]\nright_hip = "right_hip"\n', r"unknown key\(s\) \['colour'\]"),
        ("[roles]\n", "needs a \\[roles\\] table"),
        ('armature = -1\n[roles]\nright_hip = "right_hip"\n', "armature -1"),
        ("[roles\n", "not valid TOML"),
    ],
)
def test_bad_joint_map(tmp_path, body, match) -> None:
    jm = _write(tmp_path, body, "map.toml")
    with pytest.raises(JointMapError, match=match):
        biped_pin.load_model(default_urdf_path(), joint_map=jm)


def test_partial_map_locks_the_rest(tmp_path) -> None:
    jm = _write(
        tmp_path,
        '[roles]\nright_hip = "right_hip"\nright_knee = { joint = "right_knee", sign = -1 }\n',
        "map.toml",
    )
    bm = biped_pin.load_model(default_urdf_path(), joint_map=jm)
    assert bm.joint_names == ("right_hip", "right_knee") and set(bm.roles) == {
        "right_hip",
        "right_knee",
    }


def test_every_error_is_a_biped_error() -> None:
    for cls in (UrdfError, InertiaError, JointMapError, ModelError):
        assert issubclass(cls, biped_pin.BipedError)


@pytest.mark.parametrize(
    ("spec", "words"),
    [
        ({"roles": {"right_hip": {"joint": "right_hip", "sign": 10**400}}}, "has sign 1000"),
        ({"roles": {"right_hip": {"joint": "right_hip", "offset": -(10**400)}}}, "has offset"),
        ({"roles": {"right_hip": "right_hip"}, "armature": 10**400}, "must be a finite number"),
        ({"roles": {"right_hip": "right_hip"}, "up": [10**400, 0, 0]}, "give an axis"),
    ],
    ids=["sign", "offset", "armature", "axis"],
)
def test_an_integer_beyond_a_float_in_a_joint_map_is_a_joint_map_error(spec, words) -> None:
    """float(10**400) overflows: the map names the value instead of an OverflowError."""
    from biped_pin.model.joint_map import load_joint_map

    with pytest.raises(JointMapError, match=words):
        load_joint_map(spec)
