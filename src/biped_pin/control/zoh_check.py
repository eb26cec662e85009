"""The zero-order-hold check: refuse a control period that destabilises a stable closed loop
(the sampled linearised loop's spectral radius; part of the step checks of
:func:`biped_pin.simulate`, next to :mod:`biped_pin.control.stability`'s RK4 check)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from biped_pin.errors import StepSizeError
from biped_pin.model.loader import BipedModel

__all__ = ["check_zoh_period"]


def _zoh_radius(
    bm: BipedModel,
    law: Callable[..., np.ndarray],
    reference: Any,
    times: np.ndarray,
    period: float,
    h: float = 1e-6,
) -> tuple[float, float]:
    """Spectral radius of the sampled (zero-order-hold) linearised loop, and the largest real
    part of the continuous loop's eigenvalues, over the sample times."""
    from scipy.linalg import expm

    n, model, data = bm.nq, bm.model, bm.data
    radius, growth = 0.0, -np.inf
    for t in np.asarray(times, dtype=float):
        qd, vd, ad = reference(float(t))
        x0 = np.concatenate([qd, vd])
        tau0 = law(t, qd, vd, qd, vd, ad)

        def plant(x: np.ndarray, tau: np.ndarray) -> np.ndarray:
            return np.concatenate([x[n:], pin.aba(model, data, x[:n], x[n:], tau)])

        A = np.empty((2 * n, 2 * n))
        K = np.empty((n, 2 * n))
        for k in range(2 * n):
            dx = np.zeros(2 * n)
            dx[k] = h
            A[:, k] = (plant(x0 + dx, tau0) - plant(x0 - dx, tau0)) / (2 * h)
            xp, xm = x0 + dx, x0 - dx
            K[:, k] = (law(t, xp[:n], xp[n:], qd, vd, ad) - law(t, xm[:n], xm[n:], qd, vd, ad)) / (
                2 * h
            )
        M = pin.crba(model, data, qd)
        Minv = np.linalg.inv(np.triu(M) + np.triu(M, 1).T)
        B = np.vstack([np.zeros((n, n)), Minv])
        aug = np.zeros((4 * n, 4 * n))
        aug[: 2 * n, : 2 * n] = A
        aug[: 2 * n, 2 * n :] = B @ K
        E = expm(aug * period)
        Phi = E[: 2 * n, : 2 * n] + E[: 2 * n, 2 * n :]
        radius = max(radius, float(np.abs(np.linalg.eigvals(Phi)).max()))
        growth = max(growth, float(np.linalg.eigvals(A + B @ K).real.max()))
    return radius, growth


def check_zoh_period(
    bm: BipedModel,
    law: Callable[..., np.ndarray],
    reference: Any,
    period: float,
    t_end: float,
    *,
    samples: int = 6,
) -> float:
    """Refuse a zero-order-hold control period that destabilises a stable closed loop.

    The linearised loop sampled every ``period`` [s] with the torque held has the transition
    matrix Phi = exp(A T) + int_0^T exp(A s) ds B K; its spectral radius must not exceed 1.
    Returns the radius; raises :class:`StepSizeError` with the largest stable period.
    """
    times = np.linspace(0.0, max(t_end, 0.0), samples)
    radius, growth = _zoh_radius(bm, law, reference, times, period)
    if radius <= 1.0 + 1e-9 or growth > 0.0:
        return radius  # stable, or unstable in continuous time too (nothing to blame on T)
    lo, hi = 0.0, period
    for _ in range(16):
        mid = 0.5 * (lo + hi)
        lo, hi = (
            (mid, hi)
            if _zoh_radius(bm, law, reference, times[::2], mid)[0] <= 1.0 + 1e-9
            else (lo, mid)
        )
    raise StepSizeError(
        f"control_period = {period:g} s makes the sampled loop unstable (spectral radius "
        f"{radius:.4g} > 1 with the torque held); the largest stable period is about {lo:.3g} s:"
        " shorten the control period or lower Kv"
    )
