"""Load a biped: URDF or xacro, joint maps, URDF checks, robots, the subject and the actuator.

The names below are re-exported lazily (:mod:`biped_pin._lazy`); the modules hold the rest.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from biped_pin._lazy import lazy_exports

if TYPE_CHECKING:
    from biped_pin.model.actuator import Actuator as Actuator
    from biped_pin.model.joint_map import JointMap as JointMap
    from biped_pin.model.joint_map import load_joint_map as load_joint_map
    from biped_pin.model.loader import BipedModel as BipedModel
    from biped_pin.model.loader import JointRole as JointRole
    from biped_pin.model.loader import default_urdf_path as default_urdf_path
    from biped_pin.model.loader import load_model as load_model
    from biped_pin.model.loader import urdf_dir as urdf_dir
    from biped_pin.model.robots import list_robots as list_robots
    from biped_pin.model.robots import load_robot as load_robot
    from biped_pin.model.subject import Subject as Subject

_EXPORTS: dict[str, str] = {
    "Actuator": "biped_pin.model.actuator",
    "BipedModel": "biped_pin.model.loader",
    "JointMap": "biped_pin.model.joint_map",
    "JointRole": "biped_pin.model.loader",
    "Subject": "biped_pin.model.subject",
    "default_urdf_path": "biped_pin.model.loader",
    "list_robots": "biped_pin.model.robots",
    "load_joint_map": "biped_pin.model.joint_map",
    "load_model": "biped_pin.model.loader",
    "load_robot": "biped_pin.model.robots",
    "urdf_dir": "biped_pin.model.loader",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
