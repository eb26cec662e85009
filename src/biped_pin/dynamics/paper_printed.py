"""The paper's closed-form entries exactly as printed (eq. 9-26, typos kept).

Each takes the arguments of its corrected twin in :mod:`.paper` (``printed_mass_matrix`` and
``paper.mass_matrix``) so that comparisons isolate the printed errors: ``docs/paper_errata.md``
lists them, ``tests/test_errata.py`` checks these functions against a sympy transcription of
the printed equations.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from biped_pin.dynamics._leg_arrays import Array, mat, vec3
from biped_pin.dynamics.leg_params import LegParams

__all__ = ["printed_coriolis_matrix", "printed_gravity", "printed_mass_matrix"]


def printed_mass_matrix(p: LegParams, theta: ArrayLike) -> Array:
    """M(theta) of eq. 9-14 exactly as printed (typos kept), armature added [kg m^2]."""
    th = vec3(theta, "theta")
    l1, l2, lc1, lc2, lc3 = p.l1, p.l2, p.lc1, p.lc2, p.lc3
    m1, m2, m3, I1, I2, I3 = p.m1, p.m2, p.m3, p.I1, p.I2, p.I3
    c2, c3, c23 = np.cos(th[..., 1]), np.cos(th[..., 2]), np.cos(th[..., 1] + th[..., 2])
    m11 = (
        m1 * lc1**2 + m2 * l1**2 + m3 * l1**2 + m2 * lc2**2 + m3 * l2**2
        + 2 * (m2 * lc2 * l1 + m3 * l2 * l1) * c2
        + m3 * lc3**2 + 2 * m3 * lc3 * l2 * c3 + 2 * m3 * lc2 * l1 * c23 + I1 + I2 + I3
    )  # fmt: skip
    m12 = (
        m2 * lc2 + m3 * l2**2 + (m2 * lc2 * l1 + m3 * l2 * l1) * c2 + 2 * m3 * lc3 * l2 * c3
        + m3 * lc3 * l1 * c23 + m3 * lc3**2 + I2 + I3
    )  # fmt: skip
    m13 = m3 * lc3**2 + m3 * lc3 * l2 * c3 + m3 * lc3 * l1 * c23 + I3
    m22 = m2 * lc2**2 + m3 * l2**2 + m3 * lc3**2 + 2 * m3 * lc3 * l2 * c3 + I2 + I3
    m23 = m3 * lc3**2 + m3 * lc3 * l2 * c3 + I3
    m33 = m3 * lc3**2 + I3
    return mat([[m11, m12, m13], [m12, m22, m23], [m13, m23, m33]], th) + np.diag(p.armature)


def printed_coriolis_matrix(p: LegParams, theta: ArrayLike, dtheta: ArrayLike) -> Array:
    """C(theta, dtheta) of eq. 15-23 exactly as printed (typos kept) [kg m^2/s]."""
    th, dth = np.broadcast_arrays(vec3(theta, "theta"), vec3(dtheta, "dtheta"))
    l1, l2, lc2, lc3, m2, m3 = p.l1, p.l2, p.lc2, p.lc3, p.m2, p.m3
    s2, s3, s23 = np.sin(th[..., 1]), np.sin(th[..., 2]), np.sin(th[..., 1] + th[..., 2])
    d1, d2, d3 = dth[..., 0], dth[..., 1], dth[..., 2]
    c11 = (
        -2 * (m2 * lc2 * l1 + m3 * l2 * l1) * s2 * d2 - 2 * m3 * lc3 * l2 * s3 * d3
        + 2 * m3 * lc3 * l1 * s23 * (d2 + d3)
    )  # fmt: skip
    c12 = -2 * m3 * lc3 * l2 * s3 * d3 - m3 * lc3 * l1 * s23 * (d2 + d3)
    c13 = -m3 * lc3 * l2 * s3 * d3 - m3 * lc3 * l1 * s23 * (d2 + d3)
    c21 = (
        (m2 * lc2 + m3 * l2) * l1 * s2 * d1 + m3 * lc3 * l1 * s23 * d1 - 2 * m3 * lc3 * l2 * s3 * d3
    )
    c22 = -2 * m3 * lc3 * l2 * s3 * d3
    c23 = -m3 * lc3 * l2 * s3 * d3
    c31 = m3 * lc3 * l2 * s3 * d1 + 2 * m3 * lc3 * l2 * s3 * d2 + m3 * lc3 * l1 * s23 * d1
    c32 = m3 * lc3 * l2 * s3 * d2
    return mat([[c11, c12, c13], [c21, c22, c23], [c31, c32, 0.0]], th)


def printed_gravity(p: LegParams, theta: ArrayLike) -> Array:
    """g(theta) of eq. 24-26 exactly as printed (g1 lacks the factor g); mixed units."""
    th = vec3(theta, "theta")
    s1, s12, s123 = (np.sin(x) for x in np.moveaxis(np.cumsum(th, axis=-1), -1, 0))
    b2 = p.m2 * p.lc2 + p.m3 * p.l2
    b3 = p.m3 * p.lc3
    g1 = (p.m1 * p.lc1 + p.m2 * p.l1 + p.m3 * p.l1) * s1 + b2 * s12 + b3 * s123
    g2 = b2 * p.g * s12 + b3 * p.g * s123
    g3 = b3 * p.g * s123
    return np.stack([g1, g2, g3], axis=-1)
