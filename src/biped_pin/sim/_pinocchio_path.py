"""The general integration path of :func:`biped_pin.simulate`: Pinocchio's ABA from Python.

Any model, any controller (a plain callable too), RK4 with continuous or zero-order-hold
control, or scipy's adaptive ``rk45`` / ``dop853``. The state is recorded during the
integration; torque, acceleration, energies and the Lyapunov function are recomputed at the
samples afterwards (:func:`assemble`; with ZOH from the state of each sample's control tick,
kept during the integration, so any ``record_every`` works). It is the reference the compiled
kernels are checked against.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from biped_pin.control.laws import BoundController
from biped_pin.errors import SimulationError
from biped_pin.model.loader import BipedModel
from biped_pin.sim._job import Job, package, raise_if_diverged, run_info
from biped_pin.sim.result import RunInfo, SimulationResult

__all__ = ["assemble", "run"]


def run(job: Job, rtol: float, atol: float) -> SimulationResult:
    """Integrate ``job`` (rk4, rk45 or dop853) and assemble its result; raise
    DivergenceError with the partial result if the state blew up."""
    wall = time.perf_counter()
    runner = _run_rk4 if job.integrator == "rk4" else _run_adaptive
    ticks: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    t_rec, q_rec, v_rec, failure = runner(job, ticks, rtol=rtol, atol=atol)
    period = job.hold * job.dt if job.control == "zoh" else None
    info = run_info(job.model, job.bound, job.integrator, job.dt, job.control, period,
                    time.perf_counter() - wall, failure, job.ref)  # fmt: skip
    result = assemble(job.model, job.ref, job.bound, job.limit, np.array(t_rec),
                      np.array(q_rec), np.array(v_rec), job.hold, job.dt, info, ticks)  # fmt: skip
    raise_if_diverged(result, failure, job.max_velocity)
    return result


def _tick_needed(k: int, hold: int, every: int, n_steps: int) -> bool:
    """Whether a recorded sample holds the torque of the control tick at step k (a multiple of
    ``hold``): the first recorded step >= k lies before the next tick."""
    nxt = min(-(-k // every) * every, n_steps)
    return nxt < k + hold


def _torque(
    bound: BoundController,
    limit: np.ndarray | None,
    t: float,
    q: np.ndarray,
    v: np.ndarray,
    ref: Callable[..., Any],
) -> np.ndarray:
    q_des, v_des, a_des = ref(t)
    tau = bound(t, q, v, q_des, v_des, a_des)
    return tau if limit is None else np.clip(tau, -limit, limit)


def _bad_joint(model: BipedModel, q: np.ndarray, v: np.ndarray, vmax: float) -> str | None:
    bad = ~np.isfinite(q) | ~np.isfinite(v) | (np.abs(v) > vmax)
    return model.joint_names[int(np.argmax(bad))] if bad.any() else None


def _run_rk4(job: Job, ticks: dict[int, tuple[np.ndarray, np.ndarray]], **_: Any) -> Any:
    model, ref, bound, limit, q, v = job.model, job.ref, job.bound, job.limit, job.q0, job.v0
    dt, n_steps, hold, every, vmax, bar = (job.dt, job.n_steps, job.hold, job.record_every,
                                           job.max_velocity, job.bar)  # fmt: skip
    m, d = model.model, model.data
    aba = pin.aba
    t_rec, q_rec, v_rec = [0.0], [q.copy()], [v.copy()]
    tau_hold = None
    half = 0.5 * dt
    for k in range(n_steps):
        t = k * dt
        if hold:
            if k % hold == 0:
                tau_hold = _torque(bound, limit, t, q, v, ref)
                if _tick_needed(k, hold, every, n_steps):
                    ticks[k] = (q, v)
            tau = tau_hold
            a1 = aba(m, d, q, v, tau)
            q2, v2 = q + half * v, v + half * a1
            a2 = aba(m, d, q2, v2, tau)
            q3, v3 = q + half * v2, v + half * a2
            a3 = aba(m, d, q3, v3, tau)
            q4, v4 = q + dt * v3, v + dt * a3
            a4 = aba(m, d, q4, v4, tau)
        else:
            a1 = aba(m, d, q, v, _torque(bound, limit, t, q, v, ref))
            q2, v2 = q + half * v, v + half * a1
            a2 = aba(m, d, q2, v2, _torque(bound, limit, t + half, q2, v2, ref))
            q3, v3 = q + half * v2, v + half * a2
            a3 = aba(m, d, q3, v3, _torque(bound, limit, t + half, q3, v3, ref))
            q4, v4 = q + dt * v3, v + dt * a3
            a4 = aba(m, d, q4, v4, _torque(bound, limit, t + dt, q4, v4, ref))
        q = q + (dt / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
        v = v + (dt / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        joint = _bad_joint(model, q, v, vmax)
        if joint is not None:
            return t_rec, q_rec, v_rec, ((k + 1) * dt, joint)
        if (k + 1) % every == 0 or k + 1 == n_steps:
            t_rec.append((k + 1) * dt)
            q_rec.append(q)
            v_rec.append(v)
            bar.update((k + 1) * dt)
    return t_rec, q_rec, v_rec, None


MIN_EVALUATIONS = 100_000
"""Budget of an adaptive run at least (right-hand-side evaluations)."""
EVALUATIONS_PER_SECOND = 200_000
"""Budget of the adaptive integrators: right-hand-side evaluations per simulated second (at
least MIN_EVALUATIONS a run). The default gait takes about 15 000 per second with rk45 (rtol 1e-8),
Kp = 1e5 about 68 000; a stiffer loop is refused instead of running for many minutes."""


def _run_adaptive(
    job: Job, ticks: dict[int, tuple[np.ndarray, np.ndarray]], *, rtol: float, atol: float
) -> Any:
    from scipy.integrate import solve_ivp

    model, ref, bound, limit, q, v = job.model, job.ref, job.bound, job.limit, job.q0, job.v0
    dt, n_steps, hold, every, vmax, bar = (job.dt, job.n_steps, job.hold, job.record_every,
                                           job.max_velocity, job.bar)  # fmt: skip
    integrator = job.integrator

    m, d, n = model.model, model.data, model.nq
    method = {"rk45": "RK45", "dop853": "DOP853"}[integrator]
    grid = np.arange(n_steps + 1) * dt
    t_out = np.unique(np.concatenate([grid[::every], grid[-1:]]))
    segments = (
        [(t_out[0], t_out[-1])]
        if not hold
        else [(k * dt, min((k + hold) * dt, grid[-1])) for k in range(0, n_steps, hold)]
    )
    x = np.concatenate([q, v])
    t_rec, q_rec, v_rec = [0.0], [q.copy()], [v.copy()]

    def runaway(t, x):
        return vmax - np.max(np.abs(x[n:]))

    runaway.terminal = True  # type: ignore[attr-defined]
    budget = max(MIN_EVALUATIONS, int(EVALUATIONS_PER_SECOND * grid[-1]))
    count = [0]
    for t0, t1 in segments:
        tau_hold = _torque(bound, limit, t0, x[:n], x[n:], ref) if hold else None
        k0 = round(t0 / dt)
        if hold and _tick_needed(k0, hold, every, n_steps):
            ticks[k0] = (x[:n].copy(), x[n:].copy())

        def f(t, x, tau_hold=tau_hold):
            count[0] += 1
            if count[0] > budget:
                raise SimulationError(
                    f"{integrator} used its budget of {budget} evaluations "
                    f"({EVALUATIONS_PER_SECOND} per simulated second) by t = {t:.4g} s of "
                    f"{grid[-1]:g} s: the closed loop is too stiff for an adaptive step "
                    "(very high gains); lower Kp/Kv, or use rk4 with the dt its step check "
                    "gives"
                )
            if count[0] % 256 == 0:
                bar.update(t)
            qq, vv = x[:n], x[n:]
            tau = tau_hold if tau_hold is not None else _torque(bound, limit, t, qq, vv, ref)
            return np.concatenate([vv, pin.aba(m, d, qq, vv, tau)])

        sel = t_out[(t_out > t0 + 1e-12) & (t_out <= t1 + 1e-12)]
        t_eval = np.union1d(sel, [t1])
        sol = solve_ivp(
            f, (t0, t1), x, method=method, rtol=rtol, atol=atol, t_eval=t_eval, events=runaway
        )
        keep = np.isin(sol.t, sel)
        for tk, xk in zip(sol.t[keep], sol.y.T[keep], strict=True):
            t_rec.append(float(tk))
            q_rec.append(xk[:n].copy())
            v_rec.append(xk[n:].copy())
        if sol.status != 0 or not np.all(np.isfinite(sol.y)):
            if sol.status == -1:
                raise SimulationError(
                    f"{integrator} failed after t = {t0:.4f} s: "
                    f"{sol.message}; tighten rtol/atol or use rk4"
                )
            last = sol.y[:, -1] if sol.y.size else x
            joint = _bad_joint(model, last[:n], last[n:], vmax) or model.joint_names[0]
            t_fail = float(sol.t_events[0][0]) if len(sol.t_events[0]) else t0
            return t_rec, q_rec, v_rec, (t_fail, joint)
        x = sol.y[:, -1]
        bar.update(t1)
    return t_rec, q_rec, v_rec, None


def assemble(
    model: BipedModel,
    ref: Any,
    bound: BoundController,
    limit: np.ndarray | None,
    t: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    hold: int,
    dt: float,
    info: RunInfo,
    ticks: dict[int, tuple[np.ndarray, np.ndarray]] | None = None,
) -> SimulationResult:
    """Recompute torque, acceleration, energies and the Lyapunov function at the samples;
    with ZOH (``hold`` steps) the torque of each sample's last control tick, from the tick's
    state in ``ticks`` (step index -> (q, v)) or among the samples."""

    m, d, n = model.model, model.data, model.nq
    N = len(t)
    q_des, v_des, a_des = ref(t) if N else (np.zeros((0, n)),) * 3
    q_des, v_des, a_des = (np.asarray(x, float).reshape(N, n) for x in (q_des, v_des, a_des))
    tau, acc = np.zeros((N, n)), np.zeros((N, n))
    kin, pot, grav_power = np.zeros(N), np.zeros(N), np.zeros(N)
    sat = np.zeros(n, dtype=int)
    for i in range(N):
        ti = t[i]
        if hold:  # the torque held at the last control tick
            tick = math.floor(round(ti / dt, 6) / hold) * hold * dt
            if i == N - 1 and round(ti / dt) % hold == 0:
                tick = ti
            qk, vk = _state_at(t, q, v, tick, dt, ticks or {})
            raw = bound(tick, qk, vk, *ref(tick))
        else:
            raw = bound(ti, q[i], v[i], q_des[i], v_des[i], a_des[i])
        tau[i] = raw if limit is None else np.clip(raw, -limit, limit)
        if limit is not None:
            sat += np.abs(raw) > limit
        acc[i] = pin.aba(m, d, q[i], v[i], tau[i])
        M = pin.crba(m, d, q[i])
        M = np.triu(M) + np.triu(M, 1).T
        kin[i] = 0.5 * v[i] @ M @ v[i]
        pot[i] = pin.computePotentialEnergy(m, d, q[i])
        grav_power[i] = v[i] @ pin.computeGeneralizedGravity(m, d, q[i])
    return package(t, q, v, acc, tau, q_des, v_des, a_des, kin, pot, grav_power, bound,
                    sat if limit is not None else None, info)  # fmt: skip


def _state_at(
    t: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    tick: float,
    dt: float,
    ticks: dict[int, tuple[np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray]:
    kept = ticks.get(round(tick / dt))
    if kept is not None:
        return kept
    i = int(np.argmin(np.abs(t - tick)))
    if abs(t[i] - tick) > 1e-9:  # a bug: the integration keeps every tick a sample needs
        raise SimulationError(f"zoh control tick t = {tick:g} s was not kept")
    return q[i], v[i]
