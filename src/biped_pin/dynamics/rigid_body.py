"""Rigid-body dynamics of a loaded biped, from Pinocchio.

M(q) qdd + C(q, qd) qd + g(q) = tau, with the joint armature on the diagonal of M everywhere
(CRBA, RNEA, ABA and the energies agree). Every function takes a :class:`BipedModel` and
returns fresh arrays (safe to keep); vectors follow ``bm.joint_names``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pinocchio as pin

from biped_pin.errors import ConfigError
from biped_pin.model.joint_map import JOINT_KINDS, SIDES
from biped_pin.model.loader import BipedModel

__all__ = [
    "coriolis_matrix",
    "forward_dynamics",
    "forward_kinematics",
    "gravity",
    "inverse_dynamics",
    "kinetic_energy",
    "mass_matrix",
    "mass_matrix_derivative",
    "nonlinear_effects",
    "potential_energy",
    "total_energy",
]


def _vec(bm: BipedModel, x: object, name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.shape != (bm.nq,):
        raise ConfigError(
            f"{name} must have shape ({bm.nq},) for model {bm.name!r} "
            f"(joints {list(bm.joint_names)}), got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def mass_matrix(bm: BipedModel, q: object) -> np.ndarray:
    """Joint-space inertia M(q) [kg m^2] (CRBA, armature included), full symmetric."""
    M = pin.crba(bm.model, bm.data, _vec(bm, q, "q"))
    return np.triu(M) + np.triu(M, 1).T


def coriolis_matrix(bm: BipedModel, q: object, v: object) -> np.ndarray:
    """Coriolis/centrifugal matrix C(q, qd) [N m s] built from Christoffel symbols.

    It is the factorisation for which Mdot - 2C is skew-symmetric and C(q, qd) qd is the
    Coriolis/centrifugal torque vector.
    """
    return np.array(
        pin.computeCoriolisMatrix(bm.model, bm.data, _vec(bm, q, "q"), _vec(bm, v, "v"))
    )


def gravity(bm: BipedModel, q: object) -> np.ndarray:
    """Generalised gravity torque g(q) [N m]."""
    return np.array(pin.computeGeneralizedGravity(bm.model, bm.data, _vec(bm, q, "q")))


def nonlinear_effects(bm: BipedModel, q: object, v: object) -> np.ndarray:
    """C(q, qd) qd + g(q) [N m]."""
    return np.array(pin.nonLinearEffects(bm.model, bm.data, _vec(bm, q, "q"), _vec(bm, v, "v")))


def inverse_dynamics(bm: BipedModel, q: object, v: object, a: object) -> np.ndarray:
    """Torque tau = M qdd + C qd + g [N m] (RNEA)."""
    return np.array(
        pin.rnea(bm.model, bm.data, _vec(bm, q, "q"), _vec(bm, v, "v"), _vec(bm, a, "a"))
    )


def forward_dynamics(bm: BipedModel, q: object, v: object, tau: object) -> np.ndarray:
    """Joint acceleration qdd [rad/s^2] under torque tau (ABA)."""
    return np.array(
        pin.aba(bm.model, bm.data, _vec(bm, q, "q"), _vec(bm, v, "v"), _vec(bm, tau, "tau"))
    )


def kinetic_energy(bm: BipedModel, q: object, v: object) -> float:
    """K = 1/2 qd^T M(q) qd [J], armature (rotor) energy included."""
    vv = _vec(bm, v, "v")
    return 0.5 * float(vv @ mass_matrix(bm, q) @ vv)


def potential_energy(bm: BipedModel, q: object) -> float:
    """Gravitational potential energy [J], zero with every COM at the base origin height."""
    return float(pin.computePotentialEnergy(bm.model, bm.data, _vec(bm, q, "q")))


def total_energy(bm: BipedModel, q: object, v: object) -> float:
    """K + U [J]."""
    return kinetic_energy(bm, q, v) + potential_energy(bm, q)


def mass_matrix_derivative(bm: BipedModel, q: object, v: object, *, h: float = 1e-6) -> np.ndarray:
    """dM/dt = sum_k dM/dq_k qd_k [kg m^2/s], by a central difference along qd.

    Independent of the Coriolis matrix, so it can check Mdot - 2C skew-symmetry.
    """
    qq, vv = _vec(bm, q, "q"), _vec(bm, v, "v")
    return (mass_matrix(bm, qq + h * vv) - mass_matrix(bm, qq - h * vv)) / (2.0 * h)


def forward_kinematics(bm: BipedModel, q: object) -> dict[str, Mapping[str, np.ndarray]]:
    """Leg point positions in the base frame [m]: ``{side: {"hip", "knee", "ankle", "toe"}}``.

    Points are the joint origins of the leg's roles and the foot frame of the joint map (the
    ``<side>_toe`` frame of the shipped biped); absent roles are left out.
    """
    qq = _vec(bm, q, "q")
    pin.framesForwardKinematics(bm.model, bm.data, qq)
    out: dict[str, Mapping[str, np.ndarray]] = {}
    for side in SIDES:
        points: dict[str, np.ndarray] = {}
        for kind in JOINT_KINDS:
            role = bm.roles.get(f"{side}_{kind}")
            if role is not None:
                points[kind] = bm.data.oMi[role.joint_id].translation.copy()
        foot = bm.feet.get(side)
        if foot is not None:
            points["toe"] = bm.data.oMf[bm.model.getFrameId(foot)].translation.copy()
        if points:
            out[side] = points
    return out
