"""Sine and cosine in a form the compiler vectorises: the kernels' trigonometry.

libm's ``sincos`` is a function call per angle (about 7 ns here, a third of a closed-form
RK4 stage); :func:`sincos` is branch-free arithmetic, so a loop over a stage's six joint
angles becomes a few SIMD instructions (about 1 ns per angle with AVX-512, measured in
``tools/bench.py``'s floor rows). Method (the classic one of fdlibm, Sun Microsystems 1993):

* reduction ``r = x - k pi/2`` with ``k = rint(2 x / pi)``, pi/2 split Cody-Waite style into
  a 33-bit head (``k * _PIO2_HI`` exact for ``|k| < 2**20``) and a tail, ``|r| <= pi/4``;
* fdlibm's minimax polynomials of ``__kernel_sin`` / ``__kernel_cos`` on ``|r| <= pi/4``;
* the quadrant ``k mod 4`` selects and signs the two results.

Accuracy for ``|x| <= FAST_LIMIT``: absolute error below 1.2e-16, within one unit in the last
place of the exact value except next to a zero of sin or cos, where the two-part pi/2 leaves
a few 1e-27 (asserted against 120-bit mpmath and libm in ``tests/test_trig.py``); NaN and inf
give NaN as libm does. Larger angles only occur in a diverging run; :func:`stage_sincos`
hands those to libm.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["COS_COEFFS", "FAST_LIMIT", "REDUCTION", "SIN_COEFFS", "sincos", "stage_sincos"]

FAST_LIMIT = 1.0e5
"""Largest |angle| [rad] the polynomial path takes; beyond it libm is called."""

_INV_PIO2 = 6.36619772367581382433e-01  # 2 / pi
_PIO2_HI = 1.57079632673412561417e00  # first 33 bits of pi / 2
_PIO2_LO = 6.07710050650619224932e-11  # pi / 2 - _PIO2_HI
# fdlibm k_sin.c / k_cos.c minimax coefficients on [-pi/4, pi/4]
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
REDUCTION = (_INV_PIO2, _PIO2_HI, _PIO2_LO)
"""2 / pi and pi / 2 in two parts (for copies of :func:`sincos`, e.g. the generated planar code)."""
SIN_COEFFS = (_S1, _S2, _S3, _S4, _S5, _S6)
"""fdlibm's sine coefficients S1..S6 of :func:`sincos`."""
COS_COEFFS = (_C1, _C2, _C3, _C4, _C5, _C6)
"""fdlibm's cosine coefficients C1..C6 of :func:`sincos`."""


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def sincos(x):
    """(sin x, cos x) for |x| <= FAST_LIMIT [rad], branch-free (vectorisable in a loop)."""
    k = np.rint(x * _INV_PIO2)
    r = (x - k * _PIO2_HI) - k * _PIO2_LO
    z = r * r
    s = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    c = 1.0 - 0.5 * z + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
    kk = np.int64(k) if abs(k) < 4.0e6 else np.int64(0)  # NaN/inf/huge k: r is NaN or unused
    odd = (kk & 1) != 0
    sn = c if odd else s
    cs = s if odd else c
    sn = -sn if (kk & 2) != 0 else sn
    cs = -cs if ((kk + 1) & 2) != 0 else cs
    return sn, cs


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def stage_sincos(X, s, W, row_sin, row_cos):
    """sin and cos of the six angles X[s, 0:6] into W[row_sin], W[row_cos]."""
    big = 0.0
    for i in range(6):
        x = X[s, i]
        W[row_sin, i], W[row_cos, i] = sincos(x)
        big = max(big, abs(x))
    if big > FAST_LIMIT:  # a runaway state: libm's full range reduction
        for i in range(6):
            W[row_sin, i] = math.sin(X[s, i])
            W[row_cos, i] = math.cos(X[s, i])
