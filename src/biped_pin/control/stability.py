"""Step-size check for RK4: stable (closed-loop eigenvalues vs RK4's region) and accurate
(torque error estimated by step doubling).

The closed loop x' = f(t, x), x = (q, v), is linearised by central differences at states on
the reference; each eigenvalue lambda of the Jacobian must satisfy |R(lambda dt)| <= 1 with
R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24 (classic RK4). Stability is not accuracy: near the edge
of the region (|lambda dt| ~ 2.8) a stable step can still be tens of percent off. So when dt is
refused, or allowed but more than a quarter of the largest stable step, the torque error is
estimated by step doubling: RK4 over a short window (:data:`ACCURACY_WINDOW` [s], from the
reference states of the three sample times where the reference accelerates most) with dt
and dt/2;
Richardson's estimate of the error at dt is |tau_dt - tau_dt/2| * 16/15. Measured per joint
against that joint's peak |tau| over the window (at least :data:`TORQUE_FLOOR` [N m]), it must
stay below :data:`TORQUE_RTOL`: a refused step gets the largest round step that is stable *and*
meets it; an allowed step that misses it raises an :class:`AccuracyWarning` naming that step.
The hint never suggests changing the model (armature, masses): that would change every torque.

The estimate is :mod:`biped_pin.control.step_doubling`, the zero-order-hold period check
:mod:`biped_pin.control.zoh_check`; their public names are re-exported here.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from biped_pin.control.step_doubling import (
    ACCURACY_WINDOW,
    TORQUE_FLOOR,
    TORQUE_RTOL,
    WindowIntegrator,
    pinocchio_windows,
    rk4_torque_error,
)
from biped_pin.control.zoh_check import check_zoh_period
from biped_pin.errors import StepSizeError
from biped_pin.model.loader import BipedModel

__all__ = [
    "ACCURACY_WINDOW",
    "TORQUE_FLOOR",
    "TORQUE_RTOL",
    "AccuracyWarning",
    "StepCheck",
    "WindowIntegrator",
    "check_rk4_step",
    "check_zoh_period",
    "closed_loop_eigenvalues",
    "closed_loop_jacobians",
    "pinocchio_windows",
    "rk4_max_stable_step",
    "rk4_torque_error",
    "round_step_down",
]


class AccuracyWarning(UserWarning):
    """An RK4 step is stable but its estimated torque error exceeds :data:`TORQUE_RTOL`."""


def rk4_max_stable_step(eigenvalues: np.ndarray) -> float:
    """Largest dt [s] with every eigenvalue [1/s] inside RK4's stability region.

    Eigenvalues with a positive real part (a physically unstable mode, e.g. PD without
    gravity compensation around an unstable pose) are taken by their imaginary part alone:
    no step makes a growing mode decay, and a slowly growing one must not forbid every step.
    """
    lam = np.asarray(eigenvalues, dtype=complex).ravel()
    lam = np.where(lam.real > 0, 1j * lam.imag, lam)
    # RK4's region is symmetric about the real axis (|R(conj z)| = |R(z)|, bit for bit in
    # ray_limits): a conjugate pair is one ray, searched once
    lam = np.where(lam.imag < 0, lam.conjugate(), lam)
    mag = np.abs(lam)
    keep = mag > 1e-9
    if not keep.any():
        return float("inf")
    # RK4's region reaches |z| = 2.6..2.83 in every left-half-plane direction, so only
    # eigenvalues within a factor 2 of the fastest can set the limit.
    keep &= mag >= 0.5 * mag[keep].max()
    # each distinct direction searched once: a reference at rest repeats every eigenvalue,
    # and real ones (the damped poles -Kv/I) all lie on the ray u = -1, whatever their size;
    # the limit is a minimum of ray_limit(u) / |lambda|, so neither order nor repeats change it
    lam = lam[keep]
    mag = np.abs(lam)
    from biped_pin.fast.region import ray_limits  # compiled; numba loads on first use

    rays, ray_of = np.unique(lam / mag, return_inverse=True)
    return float(np.min(ray_limits(rays.real.copy(), rays.imag.copy())[ray_of] / mag))


def closed_loop_jacobians(
    bm: BipedModel,
    law: Callable[..., np.ndarray],
    reference: Any,
    times: np.ndarray,
    *,
    saturate: np.ndarray | None = None,
    h: float = 1e-6,
) -> np.ndarray:
    """Jacobians (T, 2 nq, 2 nq) [1/s, 1/s^2] of the closed loop x' = (v, aba(q, v, law)) at
    x = (q_des, v_des) of each time [s], by central differences of step ``h``."""
    n, model, data = bm.nq, bm.model, bm.data

    def f(t: float, x: np.ndarray, qd: np.ndarray, vd: np.ndarray, ad: np.ndarray) -> np.ndarray:
        q, v = x[:n], x[n:]
        tau = law(t, q, v, qd, vd, ad)
        if saturate is not None:
            tau = np.clip(tau, -saturate, saturate)
        return np.concatenate([v, pin.aba(model, data, q, v, tau)])

    times = np.asarray(times, dtype=float)
    J = np.empty((len(times), 2 * n, 2 * n))
    for i, t in enumerate(times):
        qd, vd, ad = reference(float(t))
        x0 = np.concatenate([qd, vd])
        for k in range(2 * n):
            dx = np.zeros(2 * n)
            dx[k] = h
            J[i, :, k] = (f(t, x0 + dx, qd, vd, ad) - f(t, x0 - dx, qd, vd, ad)) / (2 * h)
    return J


def closed_loop_eigenvalues(
    bm: BipedModel,
    law: Callable[..., np.ndarray],
    reference: Any,
    times: np.ndarray,
    *,
    saturate: np.ndarray | None = None,
    h: float = 1e-6,
    jacobians: Callable[[np.ndarray], np.ndarray] | None = None,
) -> np.ndarray:
    """Eigenvalues [1/s] of the linearised closed loop at reference states, shape (T, 2 nq).

    The Jacobians are :func:`closed_loop_jacobians`; ``jacobians(states)`` computes them
    instead from the reference states (T, 3, nq) = (q_des, v_des, a_des) (a compiled
    kernel's version of the same central differences, its own torque limits included).
    """
    if jacobians is None:
        J = closed_loop_jacobians(bm, law, reference, times, saturate=saturate, h=h)
    else:
        J = jacobians(_reference_states(reference, np.asarray(times, dtype=float), bm.nq))
    return np.linalg.eigvals(J)


def _reference_states(reference: Any, times: np.ndarray, nq: int) -> np.ndarray:
    """(q_des, v_des, a_des) at ``times`` [s] as (T, 3, nq), from one vectorised call of a
    reference a compiled kernel reads (its type is known to take arrays)."""
    qd, vd, ad = (np.asarray(x, dtype=float).reshape(len(times), nq) for x in reference(times))
    return np.stack([qd, vd, ad], axis=1)


@dataclass(frozen=True)
class StepCheck:
    """Outcome of the RK4 step check: the step dt [s], the largest stable dt_max [s], the
    fastest eigenvalue [1/s], stability, and the estimated torque error (fraction of the peak,
    ``nan`` when not estimated: dt <= dt_max / 4)."""

    dt: float
    dt_max: float
    fastest: complex
    stable: bool
    torque_error: float = float("nan")


def check_rk4_step(
    bm: BipedModel,
    controller: Any,
    law: Callable[..., np.ndarray],
    reference: Any,
    dt: float,
    t_end: float,
    *,
    saturate: np.ndarray | None = None,
    samples: int = 12,
    raise_error: bool = True,
    jacobians: Callable[[np.ndarray], np.ndarray] | None = None,
    integrate: WindowIntegrator | None = None,
) -> StepCheck:
    """Check dt against RK4's stability region along the reference, and its torque error.

    A step outside the region raises :class:`StepSizeError` naming the largest stable step and
    a round step that is stable and accurate (:data:`TORQUE_RTOL`). A stable step larger than
    a quarter of the largest stable one has its torque error estimated (module docstring) and
    raises an :class:`AccuracyWarning` above the tolerance. ``jacobians``: see
    :func:`closed_loop_eigenvalues`; ``integrate``: the RK4 of the estimate
    (:func:`rk4_torque_error`; default Pinocchio in Python); ``controller`` is unused (kept
    for callers).
    """
    if integrate is None:
        integrate = pinocchio_windows(bm, law, reference, saturate)
    del controller
    times = np.linspace(0.0, max(t_end, 0.0), samples)
    if jacobians is None:
        eig = closed_loop_eigenvalues(bm, law, reference, times, saturate=saturate)
        forcing = None
    else:  # a compiled kernel's reference: one vectorised evaluation serves both
        states = _reference_states(reference, times, bm.nq)
        eig = np.linalg.eigvals(jacobians(states))
        forcing = np.abs(states[:, 2]).max(axis=1)
    dt_max = rk4_max_stable_step(eig)
    flat = eig.ravel()
    fastest = complex(flat[np.argmax(np.abs(flat))]) if flat.size else 0j
    stable = dt <= dt_max
    if stable and dt <= 0.25 * dt_max:
        return StepCheck(dt=dt, dt_max=dt_max, fastest=fastest, stable=True)
    # the window starts where the reference accelerates most: the forcing drives the error
    spans = _windows(reference, times, t_end, fastest, forcing)
    error = _worst_error(bm, law, reference, dt, spans, integrate) if stable else float("inf")
    check = StepCheck(dt=dt, dt_max=dt_max, fastest=fastest, stable=stable, torque_error=error)
    if stable and error <= TORQUE_RTOL:
        return check
    if not raise_error:
        return check
    good, good_error = _accurate_step(bm, law, reference, min(dt, dt_max), spans, integrate)
    advice = (
        f"use dt <= {good:.3g} s (estimated torque error {100 * good_error:.2g} % of the peak, "
        f"tolerance {100 * TORQUE_RTOL:g} %) or an adaptive integrator (rk45, dop853)"
    )
    if stable:
        warnings.warn(
            f"dt = {dt:g} s is stable for RK4 (largest stable step {dt_max:.3g} s) but its "
            f"estimated torque error is {100 * error:.2g} % of the peak; {advice}",
            AccuracyWarning,
            stacklevel=3,
        )
        return check
    raise StepSizeError(
        f"dt = {dt:g} s is outside RK4's stability region: the fastest closed-loop eigenvalue "
        f"along the reference is {fastest.real:.4g}{fastest.imag:+.4g}j 1/s, so the largest "
        f"stable step is {dt_max:.4g} s; {advice}, or {_gain_advice(fastest)}"
    )


def _gain_advice(fastest: complex) -> str:
    """Which gain sets the fastest eigenvalue: an oscillatory one (|Im| > |Re|) is the
    stiffness sqrt(Kp/M) of a lightly damped joint, a real one the damping Kv/M."""
    if abs(fastest.imag) > abs(fastest.real):
        return "lower Kp (the fastest mode oscillates: it is set by Kp)"
    return "lower Kv (the fastest mode is damped: it is set by Kv)"


def _windows(
    reference: Any,
    times: np.ndarray,
    t_end: float,
    fastest: complex,
    forcing: np.ndarray | None = None,
) -> list[tuple[float, float, float]]:
    """(t0, window, settle) [s] of the step-doubling windows: the three sample times where the
    reference accelerates most (the forcing drives the error; ``forcing``: max |a_des| per
    time [rad/s^2] when already evaluated), each settled for ten time constants of the
    fastest pole."""
    if forcing is None:
        forcing = np.array([float(np.abs(reference(float(t))[2]).max()) for t in times])
    spans = []
    for i in np.argsort(-forcing)[:3]:
        t0 = float(min(times[i], max(t_end - ACCURACY_WINDOW, 0.0)))
        window = min(ACCURACY_WINDOW, max(t_end - t0, 0.0)) or ACCURACY_WINDOW
        spans.append((t0, window, min(10.0 / max(abs(fastest), 1e-9), t0)))
    return spans


def _worst_error(
    bm: BipedModel,
    law: Callable[..., np.ndarray],
    reference: Any,
    dt: float,
    spans: list[tuple[float, float, float]],
    integrate: WindowIntegrator,
) -> float:
    return max(rk4_torque_error(bm, law, reference, dt, *s, integrate=integrate) for s in spans)


def round_step_down(x: float) -> float:
    """The largest round step (1, 2, 2.5, 5 x 10^k) not above ``x`` [s]: the steps the step
    check suggests, and the step a contact run takes when dt is not given."""
    k = math.floor(math.log10(x))
    for m in (5.0, 2.5, 2.0, 1.0):
        if m * 10.0**k <= x * (1 + 1e-12):
            return m * 10.0**k
    return 10.0 ** (k - 1) * 5.0  # pragma: no cover - x < 10^k cannot happen


def _accurate_step(
    bm: BipedModel,
    law: Callable[..., np.ndarray],
    reference: Any,
    start: float,
    spans: list[tuple[float, float, float]],
    integrate: WindowIntegrator,
) -> tuple[float, float]:
    """The largest round step (1, 2, 2.5, 5 x 10^k) <= 0.9 ``start`` [s] meeting TORQUE_RTOL
    (at most 10 tried, downwards), with its estimated error; the last one tried if none does."""
    h = round_step_down(0.9 * start)
    error = float("inf")
    for _ in range(10):
        error = _worst_error(bm, law, reference, h, spans, integrate)
        if error <= TORQUE_RTOL:
            break
        h = round_step_down(0.99 * h)
    return h, error
