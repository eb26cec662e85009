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
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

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

TORQUE_RTOL = 0.01
"""Tolerated RK4 torque error, as a fraction of each joint's peak |tau| over the window."""

TORQUE_FLOOR = 0.1
"""[N m] The smallest peak a torque error is measured against (joints that barely move)."""

ACCURACY_WINDOW = 0.05
"""[s] Length of the step-doubling window (several time constants of the fast poles)."""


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
    lam = lam[np.abs(lam) > 1e-9]
    if lam.size == 0:
        return float("inf")
    # RK4's region reaches |z| = 2.6..2.83 in every left-half-plane direction, so only
    # eigenvalues within a factor 2 of the fastest can set the limit.
    lam = np.unique(lam[np.abs(lam) >= 0.5 * np.abs(lam).max()])
    mag = np.abs(lam)
    from biped_pin.fast.region import ray_limits  # compiled; numba loads on first use

    unit = lam / mag
    return float(np.min(ray_limits(unit.real.copy(), unit.imag.copy()) / mag))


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
        times = np.asarray(times, dtype=float)
        qd, vd, ad = (np.asarray(x, dtype=float).reshape(len(times), bm.nq)
                      for x in reference(times))  # fmt: skip
        J = jacobians(np.stack([qd, vd, ad], axis=1))
    return np.linalg.eigvals(J)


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


WindowIntegrator = Callable[
    [float, np.ndarray, np.ndarray, float, int, int],
    tuple["np.ndarray | None", tuple[np.ndarray, np.ndarray]],
]
"""``integrate(ts, q, v, h, steps, every) -> (tau, (q, v))``: classic RK4 of the closed loop
(continuous control, the law's torque limits) over ``steps`` steps of ``h`` [s] from the state
(q [rad], v [rad/s]) at time ``ts`` [s]; ``tau`` (steps // every + 1, n) [N m] is the torque at
ts and after every ``every``-th step (``None`` once the state is not finite), (q, v) the final
state. :func:`pinocchio_windows` is the reference; :func:`biped_pin.sim._compiled_path.windows`
runs the same steps in the compiled planar kernel."""


def pinocchio_windows(
    bm: BipedModel,
    law: Callable[..., np.ndarray],
    reference: Any,
    saturate: np.ndarray | None = None,
) -> WindowIntegrator:
    """The reference :data:`WindowIntegrator`: RK4 in Python with Pinocchio's ABA, the stages
    of the Pinocchio path of :func:`biped_pin.simulate` (``q2 = q + h/2 v``, ...)."""
    model, data = bm.model, bm.data

    def torque(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        qd, vd, ad = reference(t)
        tau = law(t, q, v, qd, vd, ad)
        return tau if saturate is None else np.clip(tau, -saturate, saturate)

    def accel(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.asarray(pin.aba(model, data, q, v, torque(t, q, v)))

    def integrate(
        ts: float, q: np.ndarray, v: np.ndarray, h: float, steps: int, every: int
    ) -> tuple[np.ndarray | None, tuple[np.ndarray, np.ndarray]]:
        out = [torque(ts, q, v)]
        for k in range(steps):
            t = ts + k * h
            a1 = accel(t, q, v)
            q2, v2 = q + 0.5 * h * v, v + 0.5 * h * a1
            a2 = accel(t + 0.5 * h, q2, v2)
            q3, v3 = q + 0.5 * h * v2, v + 0.5 * h * a2
            a3 = accel(t + 0.5 * h, q3, v3)
            q4, v4 = q + h * v3, v + h * a3
            a4 = accel(t + h, q4, v4)
            q = q + h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
            v = v + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
                return None, (q, v)
            if (k + 1) % every == 0:
                out.append(torque(t + h, q, v))
        return np.array(out), (q, v)

    return integrate


def rk4_torque_error(
    bm: BipedModel,
    law: Callable[..., np.ndarray],
    reference: Any,
    dt: float,
    t0: float,
    window: float = ACCURACY_WINDOW,
    settle: float = 0.0,
    *,
    saturate: np.ndarray | None = None,
    integrate: WindowIntegrator | None = None,
) -> float:
    """Estimated RK4 torque error at step ``dt`` [s]: max over joints of
    |tau_dt - tau_dt/2| * 16/15 / max(peak |tau|, TORQUE_FLOOR) over ``window`` [s] from ``t0``
    (continuous control; step doubling, module docstring). Both runs start from the state
    reached at ``t0`` by RK4 at dt/4 over ``settle`` [s] from the reference state at
    ``t0 - settle``: a start on the reference itself would excite the fast poles, whose
    transient the real run never has. ``inf`` when a run diverges.

    The estimate is defined here once; ``integrate`` only runs the RK4 steps it asks for
    (default :func:`pinocchio_windows`; the compiled path passes the planar kernel's, equal
    to rounding: ``tests/test_stability.py``)."""
    if integrate is None:
        integrate = pinocchio_windows(bm, law, reference, saturate)
    qd, vd, _ = reference(t0 - settle)
    q, v = np.array(qd, dtype=float), np.array(vd, dtype=float)
    if settle > 0.0:
        pre = max(4, math.ceil(settle / (0.25 * dt)))
        settled, (q, v) = integrate(t0 - settle, q, v, settle / pre, pre, pre)
        if settled is None:
            return float("inf")
    steps = max(4, math.ceil(window / dt))
    coarse, _ = integrate(t0, q, v, dt, steps, 1)
    fine, _ = integrate(t0, q, v, 0.5 * dt, 2 * steps, 2)
    if coarse is None or fine is None or not (np.all(np.isfinite(coarse))
                                              and np.all(np.isfinite(fine))):  # fmt: skip
        return float("inf")
    err = np.abs(coarse - fine).max(axis=0) * 16.0 / 15.0
    return float(np.max(err / np.maximum(np.abs(fine).max(axis=0), TORQUE_FLOOR)))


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
    eig = closed_loop_eigenvalues(bm, law, reference, times, saturate=saturate, jacobians=jacobians)
    dt_max = rk4_max_stable_step(eig)
    flat = eig.ravel()
    fastest = complex(flat[np.argmax(np.abs(flat))]) if flat.size else 0j
    stable = dt <= dt_max
    if stable and dt <= 0.25 * dt_max:
        return StepCheck(dt=dt, dt_max=dt_max, fastest=fastest, stable=True)
    # the window starts where the reference accelerates most: the forcing drives the error
    spans = _windows(reference, times, t_end, fastest)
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
    reference: Any, times: np.ndarray, t_end: float, fastest: complex
) -> list[tuple[float, float, float]]:
    """(t0, window, settle) [s] of the step-doubling windows: the three sample times where the
    reference accelerates most (the forcing drives the error), each settled for ten time
    constants of the fastest pole."""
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
