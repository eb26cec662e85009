"""biped_pin: a simple fixed-hip biped on Pinocchio.

The public API is re-exported here lazily, so ``import biped_pin`` stays fast and needs
neither a display nor the optional extras; the ``TYPE_CHECKING`` block gives type checkers
and editors the same names with their types.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version
from typing import TYPE_CHECKING

from biped_pin._lazy import lazy_exports

if TYPE_CHECKING:
    from biped_pin.config import RunConfig as RunConfig
    from biped_pin.config import load_config as load_config
    from biped_pin.control.laws import PD as PD
    from biped_pin.control.laws import ComputedTorque as ComputedTorque
    from biped_pin.control.laws import PDGravity as PDGravity
    from biped_pin.control.lyapunov import lyapunov_certificate as lyapunov_certificate
    from biped_pin.dynamics.verify import verify_model as verify_model
    from biped_pin.errors import BipedError as BipedError
    from biped_pin.errors import DivergenceError as DivergenceError
    from biped_pin.errors import StepSizeError as StepSizeError
    from biped_pin.gait.normative import gait_reference as gait_reference
    from biped_pin.gait.reference import SetPoint as SetPoint
    from biped_pin.model.actuator import Actuator as Actuator
    from biped_pin.model.loader import BipedModel as BipedModel
    from biped_pin.model.loader import load_model as load_model
    from biped_pin.model.robot_files import list_robots as list_robots
    from biped_pin.model.robots import load_robot as load_robot
    from biped_pin.model.subject import Subject as Subject
    from biped_pin.sim.closed_loop import simulate as simulate
    from biped_pin.sim.result import SimulationResult as SimulationResult

try:
    __version__: str = version("biped_pin")
except PackageNotFoundError:  # run from a source tree that was never installed
    __version__ = "0+unknown"

_EXPORTS: dict[str, str] = {
    "Actuator": "biped_pin.model.actuator",
    "BipedError": "biped_pin.errors",
    "BipedModel": "biped_pin.model.loader",
    "ComputedTorque": "biped_pin.control.laws",
    "DivergenceError": "biped_pin.errors",
    "PD": "biped_pin.control.laws",
    "PDGravity": "biped_pin.control.laws",
    "RunConfig": "biped_pin.config",
    "SetPoint": "biped_pin.gait.reference",
    "SimulationResult": "biped_pin.sim.result",
    "StepSizeError": "biped_pin.errors",
    "Subject": "biped_pin.model.subject",
    "gait_reference": "biped_pin.gait.normative",
    "list_robots": "biped_pin.model.robot_files",
    "load_config": "biped_pin.config",
    "load_model": "biped_pin.model.loader",
    "load_robot": "biped_pin.model.robots",
    "lyapunov_certificate": "biped_pin.control.lyapunov",
    "simulate": "biped_pin.sim.closed_loop",
    "verify_model": "biped_pin.dynamics.verify",
}

__all__ = [*sorted(_EXPORTS), "__version__"]
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
