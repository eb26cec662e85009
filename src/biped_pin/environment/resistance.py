"""Resistance to movement: passive joint moments, exoskeleton joint friction, spasticity.

Each law is a plain Python function (numba copies for the kernels:
:mod:`biped_pin.fast._env_jit`) of anatomical angles [rad] and velocities
[rad/s] (hip flexion +, knee flexion +, ankle dorsiflexion +; docs/conventions.md) returning
anatomical moments [N m] in the same sign convention (a positive moment drives the joint
towards flexion / dorsiflexion). :mod:`biped_pin.environment.forces` maps them onto q.

Passive moments (Riener & Edrich 1999, J Biomech 32:539, eqs. for M_H, M_K, M_A fitted on ten
healthy subjects; angles in degrees, their ankle angle positive in plantarflexion and their
ankle moment positive in plantarflexion)::

    M_H = exp(1.4655 - 0.0034 K - 0.0750 H) - exp(1.3403 - 0.0226 K + 0.0305 H) + 8.072
    M_K = exp(1.800 - 0.0460 A - 0.0352 K + 0.0217 H)
          - exp(-3.971 - 0.0004 A + 0.0495 K - 0.0128 H) - 4.820 + exp(2.220 - 0.150 K)
    M_A = exp(2.1016 - 0.0843 A - 0.0176 K) - exp(-7.9763 + 0.1949 A + 0.0008 K) - 1.792

(H hip flexion, K knee flexion, A plantarflexion, all [deg]; moments [N m]). The knee
moment couples to the ankle and the hip and the hip to the knee through the bi-articular
muscles (gastrocnemius, hamstrings, rectus femoris); the coefficients are those of the paper's
table as reproduced in e.g. Miller et al. 2012 (sprinting simulations). Outside the measured
ranges (hip -30..110, knee -5..130, ankle -40..50 deg, roughly the joint limits) the
exponentials grow fast: the model is for movements within the range of motion.

Joint friction of the exoskeleton: tau = -b v - tau_c tanh(v / v_eps), viscous b [N m s/rad]
and Coulomb tau_c [N m] of the drive (no default: they are the designer's measured values);
v_eps [rad/s] regularises the Coulomb step (numerical, not physical).

Spasticity: a velocity-dependent stretch reflex (Lance 1980, "Symposium synopsis", in
Spasticity: Disordered Motor Control, Year Book, pp. 485-494: "a velocity-dependent increase
in tonic stretch reflexes"; the Tardieu scale tests it as the catch that appears only above a
stretch velocity, Boyd & Graham 1999, Eur J Neurol 6(S4):s23). The reflex moment opposes the
stretch once the joint's speed exceeds the threshold:
tau = -G sign(v) max(|v| - v_th, 0), gain G [N m s/rad] and threshold v_th [rad/s] settable
(no default: they are the patient's), for motion in one direction or both.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from biped_pin._checks import non_negative, positive
from biped_pin.errors import ConfigError

__all__ = [
    "JointFriction",
    "PassiveMoments",
    "Spasticity",
    "joint_friction",
    "riener_edrich",
    "stretch_reflex",
]

_DEG = 180.0 / math.pi


def riener_edrich(hip: float, knee: float, ankle: float) -> tuple[float, float, float]:
    """Passive moments [N m] (hip flexion, knee flexion, ankle dorsiflexion +) at anatomical
    angles [rad] (hip flexion, knee flexion, ankle dorsiflexion +); Riener & Edrich 1999."""
    h = hip * _DEG
    k = knee * _DEG
    a = -ankle * _DEG  # the paper's ankle angle is plantarflexion-positive
    m_hip = math.exp(1.4655 - 0.0034 * k - 0.0750 * h) - math.exp(1.3403 - 0.0226 * k + 0.0305 * h)
    m_hip += 8.072
    m_knee = math.exp(1.800 - 0.0460 * a - 0.0352 * k + 0.0217 * h)
    m_knee -= math.exp(-3.971 - 0.0004 * a + 0.0495 * k - 0.0128 * h)
    m_knee += -4.820 + math.exp(2.220 - 0.150 * k)
    m_plantar = math.exp(2.1016 - 0.0843 * a - 0.0176 * k)
    m_plantar -= math.exp(-7.9763 + 0.1949 * a + 0.0008 * k) + 1.792
    return m_hip, m_knee, -m_plantar


def joint_friction(velocity: float, viscous: float, coulomb: float, v_eps: float) -> float:
    """Friction moment [N m] of a drive at joint ``velocity`` [rad/s] (opposes motion)."""
    return -viscous * velocity - coulomb * math.tanh(velocity / v_eps)


def stretch_reflex(velocity: float, gain: float, threshold: float, direction: int) -> float:
    """Reflex moment [N m] at joint ``velocity`` [rad/s]: -G sign(v) max(|v| - v_th, 0).

    ``direction``: 0 both ways, +1 only motion towards positive angles (it stretches the
    muscles that drive the negative way, e.g. dorsiflexion stretching the plantarflexors),
    -1 only motion towards negative angles.
    """
    if direction * velocity < 0.0:
        return 0.0
    excess = abs(velocity) - threshold
    if excess <= 0.0:
        return 0.0
    return -math.copysign(gain * excess, velocity)


@dataclass(frozen=True)
class PassiveMoments:
    """Passive joint moments of the human leg (Riener & Edrich 1999), scaled by ``scale`` [-].

    ``scale`` = 1 is the paper's healthy-adult mean; a clinician may scale it for a stiffer
    (contracture) or a lighter leg. Applies to every leg with hip, knee and ankle roles.
    """

    scale: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "scale", non_negative("passive moments scale", self.scale))


@dataclass(frozen=True)
class JointFriction:
    """Viscous [N m s/rad] and Coulomb [N m] friction of the exoskeleton drives (all joints).

    ``v_eps`` [rad/s]: regularisation of the Coulomb step; 0.01 rad/s is two orders below
    gait joint speeds (1-5 rad/s), so the friction is at full Coulomb value in motion.
    """

    viscous: float
    coulomb: float
    v_eps: float = 0.01

    def __post_init__(self) -> None:
        object.__setattr__(self, "viscous", non_negative("joint friction viscous", self.viscous))
        object.__setattr__(self, "coulomb", non_negative("joint friction coulomb", self.coulomb))
        object.__setattr__(self, "v_eps", positive("joint friction v_eps", self.v_eps))


_DIRECTIONS = {"both": 0, "positive": 1, "negative": -1}


@dataclass(frozen=True)
class Spasticity:
    """Velocity-dependent stretch reflex on the named joints (roles, e.g. ``right_ankle``).

    ``gain`` [N m s/rad], ``threshold`` [rad/s]; ``direction``: the anatomical motion that
    triggers it (``positive``: flexion / dorsiflexion, stretching extensors / plantarflexors;
    ``negative``; ``both``).
    """

    gain: float
    threshold: float
    joints: Sequence[str]
    direction: Literal["both", "positive", "negative"] = "both"

    def __post_init__(self) -> None:
        object.__setattr__(self, "gain", non_negative("spasticity gain", self.gain))
        object.__setattr__(self, "threshold", non_negative("spasticity threshold", self.threshold))
        if self.direction not in _DIRECTIONS:
            raise ConfigError(
                f"spasticity direction {self.direction!r} unknown; use one of {list(_DIRECTIONS)}"
            )
        if isinstance(self.joints, str) or not self.joints:
            raise ConfigError(
                f"spasticity joints {self.joints!r}; give a non-empty list of roles "
                "(e.g. ['right_ankle', 'left_ankle'])"
            )
        object.__setattr__(self, "joints", tuple(self.joints))

    @property
    def direction_code(self) -> int:
        """The ``direction`` as :func:`stretch_reflex` takes it (0, +1, -1)."""
        return _DIRECTIONS[self.direction]
