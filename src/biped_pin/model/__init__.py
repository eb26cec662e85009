"""Load a biped: URDF or xacro, the loaded model, joint maps, URDF checks, robots, subject, actuator

The names of the ``TYPE_CHECKING`` block are the public API, re-exported lazily
(:mod:`biped_pin._lazy`); the modules hold the rest.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from biped_pin._lazy import lazy_exports

if TYPE_CHECKING:
    from biped_pin.model.actuator import Actuator as Actuator
    from biped_pin.model.biped_model import BipedModel as BipedModel
    from biped_pin.model.biped_model import JointRole as JointRole
    from biped_pin.model.joint_map import JointMap as JointMap
    from biped_pin.model.joint_map import load_joint_map as load_joint_map
    from biped_pin.model.loader import default_urdf_path as default_urdf_path
    from biped_pin.model.loader import load_model as load_model
    from biped_pin.model.loader import urdf_dir as urdf_dir
    from biped_pin.model.robots import list_robots as list_robots
    from biped_pin.model.robots import load_robot as load_robot
    from biped_pin.model.subject import Subject as Subject


__getattr__, __dir__, __all__ = lazy_exports(__name__, __file__)
