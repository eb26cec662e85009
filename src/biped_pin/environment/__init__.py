"""Interaction with the environment: foot-ground contact, body-weight support, resistance.

The physics of issue 14 (docs/environment.md), verified in ``tests/test_environment*.py``;
``biped_pin.simulate(..., environment=Environment(pelvis="treadmill", ...))`` runs the biped
in it (:mod:`biped_pin.sim._environment_path`):

- :mod:`~biped_pin.environment.contact`: Hunt-Crossley normal force, Hollars friction against
  the belt (numba functions the compiled kernels can call);
- :mod:`~biped_pin.environment.resistance`: passive joint moments (Riener & Edrich 1999),
  joint friction, spasticity;
- :mod:`~biped_pin.environment.scenario`: the pelvis fixed, on a treadmill or planar, the
  head-arms-trunk on the pelvis, contact points;
- :mod:`~biped_pin.environment.forces`: :class:`Environment` and its generalised forces;
- :mod:`~biped_pin.environment.belt`: belt speed = stride length / period;
- :mod:`~biped_pin.environment.standing`: hold a pose (PD + gravity, RK4) for checks.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from biped_pin._lazy import lazy_exports

if TYPE_CHECKING:
    from biped_pin.environment.belt import belt_speed as belt_speed
    from biped_pin.environment.belt import gait_belt_speed as gait_belt_speed
    from biped_pin.environment.belt import stride_length as stride_length
    from biped_pin.environment.contact import FOOT_GROUND as FOOT_GROUND
    from biped_pin.environment.contact import ContactLaw as ContactLaw
    from biped_pin.environment.forces import BodyWeightSupport as BodyWeightSupport
    from biped_pin.environment.forces import Environment as Environment
    from biped_pin.environment.forces import EnvironmentForces as EnvironmentForces
    from biped_pin.environment.forces import FootReaction as FootReaction
    from biped_pin.environment.forces import GuidanceSpring as GuidanceSpring
    from biped_pin.environment.forces import environment_forces as environment_forces
    from biped_pin.environment.resistance import JointFriction as JointFriction
    from biped_pin.environment.resistance import PassiveMoments as PassiveMoments
    from biped_pin.environment.resistance import Spasticity as Spasticity
    from biped_pin.environment.scenario import PELVIS_MODES as PELVIS_MODES
    from biped_pin.environment.scenario import Scenario as Scenario
    from biped_pin.environment.scenario import build_scenario as build_scenario
    from biped_pin.environment.standing import HoldResult as HoldResult
    from biped_pin.environment.standing import critical_damping as critical_damping
    from biped_pin.environment.standing import hold_pose as hold_pose

__getattr__, __dir__, __all__ = lazy_exports(__name__, __file__)
