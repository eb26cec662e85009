"""Bad URDF (and xacro) inputs of issue 18, built from the shipped biped's URDF: one builder
each, shared by ``tests/test_urdf_check.py`` (the checks one by one) and
``tests/test_robustness2.py`` (the corpus, through the API and the CLI)."""

from __future__ import annotations

import re

from biped_pin.model.loader import default_urdf_path

__all__ = [
    "GOOD",
    "MESH",
    "huge_mass",
    "inertia_without_ixy",
    "limit_lower_above_upper",
    "link_with_two_parents",
    "missing_mesh",
    "shank_inertia",
    "xacro_arg_without_default",
]

GOOD = default_urdf_path().read_text()
_SHANK_INERTIA = re.search(r'<link name="right_shank">.*?(<inertia [^>]*/>)', GOOD, re.S)
assert _SHANK_INERTIA is not None
MESH = "meshes/shank.stl"  # the visual mesh of :func:`missing_mesh`, relative to the URDF


def _replace_once(old: str, new: str) -> str:
    assert old in GOOD, old
    return GOOD.replace(old, new, 1)


def shank_inertia(attrs: str) -> str:
    """The shipped URDF with the right shank's ``<inertia>`` attributes replaced."""
    assert _SHANK_INERTIA is not None
    return _replace_once(_SHANK_INERTIA.group(1), f"<inertia {attrs}/>")


def limit_lower_above_upper() -> str:
    """``right_hip``'s limits swapped: lower = 2.0944 > upper = -0.5236 [rad]."""
    return _replace_once('lower="-0.5236" upper="2.0944"', 'lower="2.0944" upper="-0.5236"')


def huge_mass() -> str:
    """``right_shank``'s mass 3.4875 kg raised to 1e308 kg."""
    return _replace_once('<mass value="3.4875"/>', '<mass value="1e308"/>')


def xacro_arg_without_default() -> str:
    """A xacro file declaring ``<xacro:arg name="len"/>`` with no default."""
    return (
        '<robot name="r" xmlns:xacro="http://www.ros.org/wiki/xacro">'
        '<xacro:arg name="len"/><link name="a"/></robot>'
    )


def inertia_without_ixy() -> str:
    """The right shank's inertia without ``ixy``: yourdfpy reads it as 0, urdfdom (inside
    Pinocchio) refuses it with a message on the C++ stderr."""
    return shank_inertia('ixx="0.06" iyy="0.06" izz="0.0016" ixz="0" iyz="0"')


def link_with_two_parents() -> str:
    """A fixed joint ``extra`` making ``right_shank`` a child of ``base_link`` too."""
    extra = (
        '<joint name="extra" type="fixed"><parent link="base_link"/>'
        '<child link="right_shank"/></joint></robot>'
    )
    return _replace_once("</robot>", extra)


def missing_mesh() -> str:
    """The right shank with a visual mesh :data:`MESH` (relative to the URDF's folder)."""
    mesh = f'<visual><geometry><mesh filename="{MESH}"/></geometry></visual>'
    return _replace_once('<link name="right_shank">', '<link name="right_shank">' + mesh)
