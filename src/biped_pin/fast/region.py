"""RK4's stability region along rays from the origin, compiled (used by the step check).

:func:`ray_limits` gives, for each direction ``u`` (|u| = 1) of the complex plane, the first
``s > 0`` where the amplification ``|R(s u)|``, ``R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24``,
exceeds ``1 + 1e-12``: a scan of ``(0, 3]`` in steps of 0.005 (|z| up to 3 covers the region
along every ray), then 50 bisections of the bracket. :func:`biped_pin.control.stability.
rk4_max_stable_step` divides these by the eigenvalue magnitudes.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from biped_pin.fast.loop import NO_REFCOUNT

__all__ = ["ray_limits"]

_TOL = 1.0 + 1e-12
_SCAN = 600
_S_MAX = 3.0


@njit(cache=True, inline="always")
def _gain(s, ur, ui):
    zr, zi = s * ur, s * ui
    # Horner for 1 + z (1 + z (1/2 + z (1/6 + z / 24))) in real arithmetic
    pr, pi = 1.0 / 6.0 + zr / 24.0, zi / 24.0
    pr, pi = 0.5 + zr * pr - zi * pi, zr * pi + zi * pr
    pr, pi = 1.0 + zr * pr - zi * pi, zr * pi + zi * pr
    pr, pi = 1.0 + zr * pr - zi * pi, zr * pi + zi * pr
    return pr * pr + pi * pi  # |R|^2


def ray_limits(ur: np.ndarray, ui: np.ndarray) -> np.ndarray:
    """First |z| [-] along each ray u = ur + i ui (float64 arrays) where RK4 stops being
    stable (3.0 if never within |z| <= 3)."""
    out = np.empty(ur.shape[0])
    _scan(np.ascontiguousarray(ur, float), np.ascontiguousarray(ui, float), out)
    return out


@njit(cache=True, **NO_REFCOUNT)
def _scan(ur, ui, out):
    """:func:`ray_limits` into ``out``; allocates nothing (compiled without numba's reference
    counting and array allocation: less to compile)."""
    tol2 = _TOL * _TOL
    for r in range(ur.shape[0]):
        lo, hi = _S_MAX, _S_MAX
        for k in range(1, _SCAN + 1):
            s = _S_MAX * k / _SCAN
            if _gain(s, ur[r], ui[r]) > tol2:
                lo, hi = _S_MAX * (k - 1) / _SCAN, s
                break
        if hi > lo:
            for _ in range(50):
                mid = 0.5 * (lo + hi)
                if _gain(mid, ur[r], ui[r]) <= tol2:
                    lo = mid
                else:
                    hi = mid
        out[r] = lo
