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

from biped_pin.environment.belt import belt_speed, gait_belt_speed, stride_length
from biped_pin.environment.contact import FOOT_GROUND, ContactLaw
from biped_pin.environment.forces import (
    BodyWeightSupport,
    Environment,
    EnvironmentForces,
    FootReaction,
    GuidanceSpring,
    environment_forces,
)
from biped_pin.environment.resistance import JointFriction, PassiveMoments, Spasticity
from biped_pin.environment.scenario import PELVIS_MODES, Scenario, build_scenario
from biped_pin.environment.standing import HoldResult, critical_damping, hold_pose

__all__ = [
    "FOOT_GROUND",
    "PELVIS_MODES",
    "BodyWeightSupport",
    "ContactLaw",
    "Environment",
    "EnvironmentForces",
    "FootReaction",
    "GuidanceSpring",
    "HoldResult",
    "JointFriction",
    "PassiveMoments",
    "Scenario",
    "Spasticity",
    "belt_speed",
    "build_scenario",
    "critical_damping",
    "environment_forces",
    "gait_belt_speed",
    "hold_pose",
    "stride_length",
]
