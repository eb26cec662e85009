"""Shipped robots: the biped and example-robot-data's bolt, talos legs and human.

Each robot is a joint map in ``biped_pin/data/robots/<name>.toml``; its ``urdf`` key is a path
relative to example-robot-data's ``robots`` folder (``<site-packages>/cmeel.prefix/share/
example-robot-data/robots``, version 6 ships no Python module) or to the map file itself.
"""

from __future__ import annotations

from typing import Any

from biped_pin.model.loader import load_model
from biped_pin.model.robot_files import (
    default_package_dirs,
    example_robot_data_dir,
    list_robots,
    resolve_map_urdf,
    shipped_joint_map_path,
)

__all__ = [
    "default_package_dirs",
    "example_robot_data_dir",
    "list_robots",
    "load_robot",
    "resolve_map_urdf",
    "shipped_joint_map_path",
]


def load_robot(name: str, **kwargs: Any) -> Any:
    """Load a shipped robot by name (see :func:`list_robots`); kwargs go to ``load_model``."""
    path = shipped_joint_map_path(name)
    if name == "biped":
        return load_model(None, **kwargs)
    return load_model(None, joint_map=path, **kwargs)
