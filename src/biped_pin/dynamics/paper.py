"""The paper's closed-form leg model (eq. 1-26), corrected, plus the entries exactly as printed.

One leg of "Simulator Based on a Simple Biped System" (Research in Computing Science 80, 2014):
a planar 3-link chain (thigh, shank, foot) hanging from a fixed hip, revolute joints about the
base x axis, ``theta = 0`` hanging straight down, positive angles about +x. Link i: length
``l_i`` [m], mass ``m_i`` [kg], COM at ``lc_i`` [m] from its proximal joint on the link line,
inertia ``I_i`` [kg m^2] about its COM about the joint axis; gravity ``g`` [m/s^2] along -z.

``M ddtheta + C dtheta + g = tau`` with ``C`` from the Christoffel symbols of the first kind
(``Mdot - 2 C`` skew-symmetric). Potential energy is zero at the hip: ``U = g sum_i m_i z_ci``,
``z_ci <= 0`` the height of COM i. Joint ``armature`` [kg m^2] is added to ``M_ii`` everywhere
(M, K, both dynamics, and the printed M, so comparisons isolate the printed errors); C and g do
not change. Angles are the model coordinates ``q`` of the shipped URDF (not anatomical angles).
Every function takes the leg's :class:`LegParams` first, then the state, as
:mod:`biped_pin.dynamics.rigid_body` takes the model first (``mass_matrix(p, theta)`` beside
``mass_matrix(bm, q)``), and a leading batch axis (``theta`` of shape ``(..., 3)``); the left
leg uses the same equations (theta4..6, ``x = -L``), :func:`biped` stacks both. ``printed_*``
reproduce eq. 9-26 with their typos: see ``docs/paper_errata.md``. The parameters
(:class:`LegParams`, :mod:`.leg_params`) and the printed entries (:mod:`.paper_printed`) are
re-exported here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from biped_pin.dynamics._leg_arrays import Array, mat, vec3
from biped_pin.dynamics.leg_params import LegParams
from biped_pin.dynamics.paper_printed import (
    printed_coriolis_matrix,
    printed_gravity,
    printed_mass_matrix,
)
from biped_pin.errors import ConfigError

__all__ = [
    "BipedTerms",
    "LegParams",
    "LegPoints",
    "biped",
    "coriolis_matrix",
    "dh_transforms",
    "forward_dynamics",
    "forward_kinematics",
    "gravity",
    "inverse_dynamics",
    "kinetic_energy",
    "mass_matrix",
    "potential_energy",
    "printed_coriolis_matrix",
    "printed_gravity",
    "printed_mass_matrix",
]


@dataclass(frozen=True)
class LegPoints:
    """Leg points in the leg plane, ``(..., 2)`` arrays of (y, z) [m] relative to the hip."""

    knee: Array
    ankle: Array
    toe: Array  # the end of the foot's line (l3 from the ankle): the shipped biped's mtp frame
    com1: Array
    com2: Array
    com3: Array
    com: Array  # COM of the whole leg


@dataclass(frozen=True)
class BipedTerms:
    """Both legs stacked (right then left): ``M`` (..., 6, 6), ``C`` (..., 6, 6), ``g`` (..., 6)."""

    M: Array
    C: Array
    g: Array


def _coeffs(p: LegParams) -> tuple[float, ...]:
    a1 = p.m1 * p.lc1**2 + (p.m2 + p.m3) * p.l1**2 + p.I1
    a2 = p.m2 * p.lc2**2 + p.m3 * p.l2**2 + p.I2
    a3 = p.m3 * p.lc3**2 + p.I3
    A = p.l1 * (p.m2 * p.lc2 + p.m3 * p.l2)
    B = p.m3 * p.lc3 * p.l2
    D = p.m3 * p.lc3 * p.l1
    return a1 + a2 + a3, a2 + a3, a3, A, B, D


def mass_matrix(p: LegParams, theta: ArrayLike) -> Array:
    """Inertia matrix M(theta) [kg m^2], shape (..., 3, 3), armature included."""
    th = vec3(theta, "theta")
    k0, k1, k2, A, B, D = _coeffs(p)
    c2, c3, c23 = np.cos(th[..., 1]), np.cos(th[..., 2]), np.cos(th[..., 1] + th[..., 2])
    m11 = k0 + 2 * A * c2 + 2 * B * c3 + 2 * D * c23
    m12 = k1 + A * c2 + 2 * B * c3 + D * c23
    m13 = k2 + B * c3 + D * c23
    m22 = k1 + 2 * B * c3
    m23 = k2 + B * c3
    return mat([[m11, m12, m13], [m12, m22, m23], [m13, m23, k2]], th) + np.diag(p.armature)


def coriolis_matrix(p: LegParams, theta: ArrayLike, dtheta: ArrayLike) -> Array:
    """Coriolis/centrifugal matrix C(theta, dtheta) [kg m^2/s] from Christoffel symbols.

    ``C_kj = sum_i 1/2 (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) dq_i``; ``Mdot - 2 C`` is skew.
    """
    th, dth = np.broadcast_arrays(vec3(theta, "theta"), vec3(dtheta, "dtheta"))
    _, _, _, A, B, D = _coeffs(p)
    s2, s3, s23 = np.sin(th[..., 1]), np.sin(th[..., 2]), np.sin(th[..., 1] + th[..., 2])
    d1, d2, d3 = dth[..., 0], dth[..., 1], dth[..., 2]
    h2 = A * s2 + D * s23  # -dM12/dq2
    h3 = B * s3 + D * s23  # -dM13/dq3
    b3 = B * s3
    rows = [
        [-h2 * d2 - h3 * d3, -h2 * (d1 + d2) - h3 * d3, -h3 * (d1 + d2 + d3)],
        [h2 * d1 - b3 * d3, -b3 * d3, -b3 * (d1 + d2 + d3)],
        [h3 * d1 + b3 * d2, b3 * (d1 + d2), 0.0],
    ]
    return mat(rows, th)


def gravity(p: LegParams, theta: ArrayLike) -> Array:
    """Gravity torque vector g(theta) = dU/dtheta [N m], shape (..., 3)."""
    th = vec3(theta, "theta")
    a = np.cumsum(th, axis=-1)
    b1 = p.m1 * p.lc1 + (p.m2 + p.m3) * p.l1
    b2 = p.m2 * p.lc2 + p.m3 * p.l2
    b3 = p.m3 * p.lc3
    t = np.stack([b1 * np.sin(a[..., 0]), b2 * np.sin(a[..., 1]), b3 * np.sin(a[..., 2])], -1)
    return p.g * np.cumsum(t[..., ::-1], axis=-1)[..., ::-1]


def inverse_dynamics(
    p: LegParams, theta: ArrayLike, dtheta: ArrayLike, ddtheta: ArrayLike
) -> Array:
    """Joint torques tau = M ddtheta + C dtheta + g [N m], shape (..., 3)."""
    dd = vec3(ddtheta, "ddtheta")
    dth = vec3(dtheta, "dtheta")
    M = mass_matrix(p, theta)
    C = coriolis_matrix(p, theta, dtheta)
    return (
        np.einsum("...ij,...j->...i", M, dd)
        + np.einsum("...ij,...j->...i", C, dth)
        + gravity(p, theta)
    )


def forward_dynamics(p: LegParams, theta: ArrayLike, dtheta: ArrayLike, tau: ArrayLike) -> Array:
    """Joint accelerations ddtheta = M^-1 (tau - C dtheta - g) [rad/s^2], shape (..., 3)."""
    bias = inverse_dynamics(p, theta, dtheta, np.zeros(3))
    rhs = vec3(tau, "tau") - bias
    M = np.broadcast_to(mass_matrix(p, theta), (*rhs.shape, 3))
    return np.asarray(np.linalg.solve(M, rhs[..., None])[..., 0], dtype=float)


def kinetic_energy(p: LegParams, theta: ArrayLike, dtheta: ArrayLike) -> Array:
    """Kinetic energy K = 1/2 dtheta^T M dtheta [J] (armature included), shape (...)."""
    dth = vec3(dtheta, "dtheta")
    return np.asarray(0.5 * np.einsum("...i,...ij,...j->...", dth, mass_matrix(p, theta), dth))


def potential_energy(p: LegParams, theta: ArrayLike) -> Array:
    """Potential energy U = g sum m_i z_ci [J], zero at the hip (U <= 0 hanging), shape (...)."""
    pts = forward_kinematics(p, theta)
    z = p.m1 * pts.com1[..., 1] + p.m2 * pts.com2[..., 1] + p.m3 * pts.com3[..., 1]
    return np.asarray(p.g * z, dtype=float)


def forward_kinematics(p: LegParams, theta: ArrayLike) -> LegPoints:
    """Knee, ankle, toe and COM positions (y, z) [m] relative to the hip, in the leg plane."""
    th = vec3(theta, "theta")
    a = np.cumsum(th, axis=-1)
    u = np.stack([np.sin(a), -np.cos(a)], axis=-1)  # (..., 3, 2) link directions
    knee = p.l1 * u[..., 0, :]
    ankle = knee + p.l2 * u[..., 1, :]
    toe = ankle + p.l3 * u[..., 2, :]
    com1 = p.lc1 * u[..., 0, :]
    com2 = knee + p.lc2 * u[..., 1, :]
    com3 = ankle + p.lc3 * u[..., 2, :]
    com = (p.m1 * com1 + p.m2 * com2 + p.m3 * com3) / (p.m1 + p.m2 + p.m3)
    return LegPoints(knee, ankle, toe, com1, com2, com3, com)


def dh_transforms(p: LegParams, theta: ArrayLike, L: float) -> tuple[Array, Array, Array, Array]:
    """Homogeneous transforms BA0..BA3 of eq. 1-4 [m], each (..., 4, 4), leg at x = L.

    Frame i's x axis runs along link i, its z axis is the joint axis (base x); BA_i maps
    frame-i coordinates to base coordinates: ``BA_i = BA0 Rz(theta_1+..+theta_i) Tx(.)``.
    Use ``L = +L`` for the right leg and ``-L`` for the left one.
    """
    th = vec3(theta, "theta")
    a = np.cumsum(th, axis=-1)
    y = zz = z = np.zeros(th.shape[:-1])
    one = z + 1.0
    out = [mat([[0, 0, 1, L], [0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1]], th)]
    for i, ln in enumerate((p.l1, p.l2, p.l3)):
        s, c = np.sin(a[..., i]), np.cos(a[..., i])
        y, zz = y + ln * s, zz - ln * c
        out.append(mat([[z, z, one, L], [s, c, z, y], [-c, s, z, zz], [z, z, z, one]], th))
    return out[0], out[1], out[2], out[3]


def biped(
    right: LegParams, q: ArrayLike, dq: ArrayLike, left: LegParams | None = None
) -> BipedTerms:
    """Stack both legs block-diagonally; ``q``, ``dq`` (..., 6) = (right theta1..3, left 4..6)."""
    qa, dqa = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
    if qa.ndim == 0 or qa.shape[-1] != 6 or dqa.ndim == 0 or dqa.shape[-1] != 6:
        raise ConfigError(f"q and dq must have shape (..., 6), got {qa.shape} and {dqa.shape}")
    qa, dqa = np.broadcast_arrays(qa, dqa)
    lp = right if left is None else left
    M = np.zeros((*qa.shape, 6))
    C = np.zeros((*qa.shape, 6))
    g = np.zeros(qa.shape)
    for sl, par in ((slice(0, 3), right), (slice(3, 6), lp)):
        M[..., sl, sl] = mass_matrix(par, qa[..., sl])
        C[..., sl, sl] = coriolis_matrix(par, qa[..., sl], dqa[..., sl])
        g[..., sl] = gravity(par, qa[..., sl])
    return BipedTerms(M, C, g)
