"""The torque error of an RK4 step, estimated by step doubling (part of the step check of
:mod:`biped_pin.control.stability`).

RK4 over a short window (:data:`ACCURACY_WINDOW` [s]) from a state settled on the reference,
with dt and dt/2; Richardson's estimate of the error at dt is |tau_dt - tau_dt/2| * 16/15,
measured per joint against that joint's peak |tau| over the window (at least
:data:`TORQUE_FLOOR` [N m]) and compared with :data:`TORQUE_RTOL`. The estimate is defined
here once (:func:`rk4_torque_error`); the RK4 steps it asks for are a
:data:`WindowIntegrator`: :func:`pinocchio_windows` (Python, Pinocchio's ABA) or the compiled
planar kernel's (:func:`biped_pin.sim._compiled_path.windows`, equal to rounding).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from biped_pin.model.loader import BipedModel

__all__ = [
    "ACCURACY_WINDOW",
    "TORQUE_FLOOR",
    "TORQUE_RTOL",
    "WindowIntegrator",
    "pinocchio_windows",
    "rk4_torque_error",
]

TORQUE_RTOL = 0.01
"""Tolerated RK4 torque error, as a fraction of each joint's peak |tau| over the window."""

TORQUE_FLOOR = 0.1
"""[N m] The smallest peak a torque error is measured against (joints that barely move)."""

ACCURACY_WINDOW = 0.05
"""[s] Length of the step-doubling window (several time constants of the fast poles)."""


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
    if coarse is None:
        return float("inf")
    fine, _ = integrate(t0, q, v, 0.5 * dt, 2 * steps, 2)
    if fine is None:
        return float("inf")
    err = np.abs(coarse - fine).max(axis=0) * 16.0 / 15.0
    worst = float((err / np.maximum(np.abs(fine).max(axis=0), TORQUE_FLOOR)).max())
    # a non-finite torque in either run makes the worst ratio nan or inf: the estimate is inf
    return worst if math.isfinite(worst) else float("inf")
