"""Foot-ground contact law: Hunt-Crossley normal force and regularised Coulomb friction.

Written once, as plain Python functions on scalars and arrays (importing this module imports
no numba); the compiled kernels call numba copies made from these very functions
(:mod:`biped_pin.fast._env_jit`).

Normal force (Hunt & Crossley 1975, J Appl Mech 42:440, in the form of Simbody's / OpenSim's
``HuntCrossleyForce``)::

    F_n = k d^n (1 + 1.5 c d_dot)      for d > 0, else 0;   never pulling: F_n >= 0

with d [m] the penetration depth, d_dot [m/s] its rate (positive while penetrating), k
[N/m^n] the stiffness, n [-] the exponent (3/2: Hertz sphere on a plane) and c [s/m] the
dissipation. For small impact speeds v the coefficient of restitution is e = 1 - c v
(Hunt & Crossley 1975; Simbody ``HuntCrossleyForce`` documentation: "e = (1 - cv) for (small)
impact velocity v"), the exact value follows from the separable phase-plane equation
(see :func:`restitution`).

Friction (Michael Hollars' model, Simbody ``HuntCrossleyForce`` documentation)::

    F_t = -sign(v_s) F_n [min(|v_s|/v_t, 1) (mu_d + 2 (mu_s - mu_d) / (1 + (v_s/v_t)^2))
                          + mu_v |v_s|]

with v_s [m/s] the slip velocity of the contact point against the belt surface and v_t [m/s]
the transition velocity: a continuous (regularised) Coulomb law, zero at zero slip.

Default values (:data:`FOOT_GROUND`): OpenSim's 2-D walking model of the Moco examples
(``example2DWalking/2D_gait.osim``, after Serrancoli et al. 2019, IEEE TNSRE 27:1931, and
Falisse et al. 2019): per contact sphere stiffness E = 3 067 776 N/m^2 (plane-strain modulus),
dissipation c = 2.0 s/m, mu_s = mu_d = 0.8, mu_v = 0.5 s/m, transition velocity 0.2 m/s,
heel sphere radius 0.035 m, forefoot sphere radius 0.015 m. Simbody's Hertz stiffness of a
sphere of radius R on a half space of the same material is k = (4/3) sqrt(R) E_eff with
E_eff = E / 2^(3/2) (the combination rule of two equal surfaces), so k_heel = 2.706e5 and
k_forefoot = 1.771e5 N/m^1.5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from biped_pin._checks import non_negative, positive

__all__ = [
    "FOOT_GROUND",
    "ContactLaw",
    "contact_forces",
    "hertz_energy",
    "hertz_stiffness",
    "hollars_friction",
    "hunt_crossley",
    "restitution",
    "static_depth",
]


def hunt_crossley(
    depth: float, depth_rate: float, stiffness: float, exponent: float, dissipation: float
) -> float:
    """Hunt-Crossley normal force [N] >= 0 at penetration ``depth`` [m], rate [m/s]."""
    if depth <= 0.0:
        return 0.0
    f = stiffness * depth**exponent * (1.0 + 1.5 * dissipation * depth_rate)
    return f if f > 0.0 else 0.0


def hertz_energy(depth: float, stiffness: float, exponent: float) -> float:
    """Elastic energy [J] stored at penetration ``depth`` [m]: k d^(n+1) / (n+1), the
    potential of the elastic part k d^n of :func:`hunt_crossley` (0 without contact)."""
    if depth <= 0.0:
        return 0.0
    return stiffness * depth ** (exponent + 1.0) / (exponent + 1.0)


def hollars_friction(
    slip: float,
    normal: float,
    mu_static: float,
    mu_dynamic: float,
    mu_viscous: float,
    transition_velocity: float,
) -> float:
    """Tangential force [N] on the point for slip velocity ``slip`` [m/s] (opposes the slip)."""
    if normal <= 0.0 or slip == 0.0:
        return 0.0
    s = abs(slip)
    r = s / transition_velocity
    mu = min(r, 1.0) * (mu_dynamic + 2.0 * (mu_static - mu_dynamic) / (1.0 + r * r))
    mu += mu_viscous * s
    return -math.copysign(normal * mu, slip)


def contact_forces(
    height: np.ndarray,
    velocity: np.ndarray,
    belt_velocity: float,
    stiffness: np.ndarray,
    exponent: float,
    dissipation: float,
    mu_static: float,
    mu_dynamic: float,
    mu_viscous: float,
    transition_velocity: float,
    out: np.ndarray,
) -> None:
    """Forces on N contact points, written into ``out`` (N, 2) as (F_y, F_z) [N].

    ``height`` (N,) [m]: each point's height above the belt (negative = penetrating);
    ``velocity`` (N, 2) [m/s]: each point's (y, z) velocity in the world frame;
    ``belt_velocity`` [m/s]: the belt surface's y velocity (a treadmill running at speed s
    moves its surface backwards: -s); ``stiffness`` (N,) [N/m^exponent] per point.
    """
    for i in range(height.shape[0]):
        fn = hunt_crossley(-height[i], -velocity[i, 1], stiffness[i], exponent, dissipation)
        out[i, 1] = fn
        out[i, 0] = hollars_friction(
            velocity[i, 0] - belt_velocity,
            fn,
            mu_static,
            mu_dynamic,
            mu_viscous,
            transition_velocity,
        )


def hertz_stiffness(radius: float, modulus: float) -> float:
    """Hertz stiffness k = (4/3) sqrt(R) E / 2^(3/2) [N/m^1.5] of a sphere on a half space.

    ``radius`` [m], ``modulus`` [N/m^2] the plane-strain modulus of both surfaces (Simbody's
    ``HuntCrossleyForce`` combination rule for two surfaces of equal modulus).
    """
    return 4.0 / 3.0 * math.sqrt(radius) * modulus / 2.0**1.5


def static_depth(load: float, stiffness: float, exponent: float = 1.5) -> float:
    """Closed-form static penetration d = (F / k)^(1/n) [m] under ``load`` [N]."""
    return float((load / stiffness) ** (1.0 / exponent))


def restitution(impact_speed: float, dissipation: float) -> float:
    """Exact Hunt-Crossley coefficient of restitution of a point mass (no gravity).

    During contact m v dv/dd = -k d^n (1 + a v), a = 1.5 c, is separable; over the impact
    the spring integral vanishes, so the rebound speed u solves
    a v - ln(1 + a v) = -a u - ln(1 - a u). Independent of mass, stiffness and exponent; to
    second order e = 1 - c v + (c v)^2. Valid while the force never pulls (a u < 1, true
    for every solution).
    """
    a = 1.5 * dissipation
    x = a * impact_speed
    if x == 0.0:
        return 1.0
    target = x - math.log1p(x)
    lo, hi = 0.0, 1.0 - 1e-16  # g(y) = -y - ln(1 - y) rises from 0 to +inf on [0, 1)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if -mid - math.log1p(-mid) < target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi) / x


@dataclass(frozen=True)
class ContactLaw:
    """Parameters of the foot-ground contact law (defaults: :data:`FOOT_GROUND`).

    ``heel_stiffness`` / ``forefoot_stiffness`` [N/m^exponent]: Hertz stiffness at the heel
    point and at the metatarsal-head and toe points; ``exponent`` [-]; ``dissipation`` [s/m];
    friction coefficients [-], ``mu_viscous`` [s/m], ``transition_velocity`` [m/s].
    """

    heel_stiffness: float = hertz_stiffness(0.035, 3_067_776.0)
    forefoot_stiffness: float = hertz_stiffness(0.015, 3_067_776.0)
    exponent: float = 1.5
    dissipation: float = 2.0
    mu_static: float = 0.8
    mu_dynamic: float = 0.8
    mu_viscous: float = 0.5
    transition_velocity: float = 0.2

    def __post_init__(self) -> None:
        for name in ("heel_stiffness", "forefoot_stiffness", "exponent", "transition_velocity"):
            object.__setattr__(self, name, positive(f"contact law {name}", getattr(self, name)))
        for name in ("dissipation", "mu_static", "mu_dynamic", "mu_viscous"):
            value = non_negative(f"contact law {name}", getattr(self, name))
            object.__setattr__(self, name, value)

    def stiffness_of(self, point: str) -> float:
        """Stiffness [N/m^exponent] of a contact point by kind: the heel's for ``heel``, the
        forefoot's for ``mtp``, ``toe`` and a point foot's ``sole``."""
        return self.heel_stiffness if point == "heel" else self.forefoot_stiffness


FOOT_GROUND = ContactLaw()
"""The default foot-ground contact law (OpenSim 2-D walking model values, module docstring)."""
