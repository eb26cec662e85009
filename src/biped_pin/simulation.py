"""Closed-loop simulation: reference + controller + rigid-body dynamics, integrated in time.

``integrator="rk4"`` is the classic fixed-step Runge-Kutta of the paper; ``"rk45"`` (ode45's
Dormand-Prince pair) and ``"dop853"`` are scipy's adaptive methods. ``control="continuous"``
evaluates reference and controller at every integrator stage (the continuous closed loop of
eq. 28); ``control="zoh"`` samples them every ``control_period`` and holds the torque (a
digital controller).
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from biped_pin.control import BoundController, bind_controller
from biped_pin.errors import ConfigError, DivergenceError, SimulationError
from biped_pin.model import BipedModel
from biped_pin.reference import as_reference
from biped_pin.result import RunInfo, SimulationResult
from biped_pin.stability import check_rk4_step, check_zoh_period

__all__ = ["INTEGRATORS", "KERNELS", "simulate"]

INTEGRATORS: tuple[str, ...] = ("rk4", "rk45", "dop853")
KERNELS: tuple[str, ...] = ("auto", "pinocchio", "compiled", "compiled-tree")
_CONTROL_MODES = ("continuous", "zoh")
MAX_STEPS = 1e9
"""Most integration steps of one run (about a day of Pinocchio RK4)."""
MAX_SAMPLES = 1e7
"""Most recorded samples of one run (about 10 GB of result arrays)."""


def _positive(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating):
        raise ConfigError(f"{name} = {value!r} must be a number")
    if not math.isfinite(value) or value <= 0:
        raise ConfigError(f"{name} = {value!r} must be finite and > 0")
    return float(value)


class _Progress:
    """Progress on stderr: a live bar on a terminal, a line every 10 % otherwise."""

    def __init__(self, enabled: bool, total: float) -> None:
        self.enabled, self.total, self.last = enabled, total, -1
        self.tty = enabled and sys.stderr.isatty()
        self.start = time.perf_counter()

    def update(self, t: float) -> None:
        if not self.enabled:
            return
        pct = min(100, int(100 * t / self.total)) if self.total > 0 else 100
        if pct == self.last or (not self.tty and pct % 10 != 0):
            return
        self.last = pct
        elapsed = time.perf_counter() - self.start
        eta = f"{elapsed * (100 - pct) / pct:5.1f} s" if pct > 0 else "  ?  "
        bar = "#" * (pct // 4) + "-" * (25 - pct // 4)
        line = f"simulating [{bar}] {pct:3d}%  t = {t:7.3f} s  ETA {eta}"
        if self.tty:
            sys.stderr.write("\r" + line + ("\n" if pct >= 100 else ""))
        else:
            sys.stderr.write(line + "\n")
        sys.stderr.flush()


def simulate(
    model: BipedModel,
    reference: Any,
    controller: Any,
    *,
    duration: float | None = None,
    dt: float = 1e-3,
    integrator: str = "rk4",
    control: str = "continuous",
    control_period: float | None = None,
    q0: Any = None,
    v0: Any = None,
    saturate: bool = False,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    record_every: int = 1,
    check_step: bool = True,
    max_velocity: float = 1e3,
    progress: bool = False,
    kernel: str = "auto",
) -> SimulationResult:
    """Integrate the closed loop and record every ``record_every``-th step of size ``dt``.

    Args:
        model: the loaded biped.
        reference: ``ref(t) -> (q, v, a)`` (a gait, a spline) or an array (a set point).
        controller: :class:`~biped_pin.control.PDGravity`, ``PD``, ``ComputedTorque``, or a
            callable ``tau = f(t, q, v, q_des, v_des, a_des)``.
        duration: simulated time [s]; default: the reference's ``duration``.
        dt: RK4 step and recording period [s] (adaptive integrators record on this grid).
        integrator: ``"rk4"``, ``"rk45"`` or ``"dop853"``.
        control: ``"continuous"`` or ``"zoh"`` (torque held over ``control_period`` [s]).
        q0, v0: initial state [rad], [rad/s]; default: the reference at t = 0.
        saturate: clip torques at the URDF effort limits and count the clipped samples.
        rtol, atol: tolerances of the adaptive integrators.
        check_step: refuse an RK4 step outside the stability region (StepSizeError).
        max_velocity: a joint faster than this [rad/s] means divergence.
        progress: show a progress bar on stderr.
        kernel: ``"pinocchio"`` (the general path, Pinocchio's ABA), ``"compiled"`` (the
            compiled closed-form kernel of :mod:`biped_pin.fast`, for planar-chain legs with a
            built-in controller and a piecewise-quintic reference; an error when it does not
            apply), ``"compiled-tree"`` (:mod:`biped_pin.fast.tree`, a compiled ABA over any
            fixed-base revolute tree, PD(+g), continuous control) or ``"auto"`` (the planar
            kernel, else the tree kernel, else Pinocchio).

    Raises:
        StepSizeError: dt too large for RK4. DivergenceError: the state blew up (``partial``
        holds the result up to the last good sample). ConfigError: bad arguments.
    """
    if integrator not in INTEGRATORS:
        raise ConfigError(f"unknown integrator {integrator!r}; choose one of {list(INTEGRATORS)}")
    if control not in _CONTROL_MODES:
        raise ConfigError(f"unknown control mode {control!r}; choose one of {list(_CONTROL_MODES)}")
    dt = _positive("dt", dt)
    ref = as_reference(reference, model.nq)
    if duration is None:
        duration = getattr(ref, "duration", None)
        if duration is None:
            raise ConfigError("duration is required when the reference has no duration")
    duration = _positive("duration", duration)
    if isinstance(record_every, bool) or not isinstance(record_every, int) or record_every < 1:
        raise ConfigError(f"record_every = {record_every!r} must be an integer >= 1")
    steps = duration / dt
    if not steps <= MAX_STEPS:
        raise ConfigError(
            f"duration / dt = {duration:g} s / {dt:g} s = {steps:.3g} steps, more than "
            f"{MAX_STEPS:.0e}; raise dt or split the run"
        )
    if steps / record_every > MAX_SAMPLES:
        raise ConfigError(
            f"{steps:.3g} steps recorded every {record_every} give {steps / record_every:.3g} "
            f"samples, more than the {MAX_SAMPLES:.0e} that fit in memory; set record_every >= "
            f"{math.ceil(steps / MAX_SAMPLES)}"
        )
    hold = 0  # continuous control; ZOH holds the torque over `hold` >= 1 steps
    if control == "zoh":
        period = _positive("control_period", control_period if control_period is not None else dt)
        hold = round(period / dt)
        if hold < 1 or abs(hold * dt - period) > 1e-9 * period:
            raise ConfigError(
                f"control_period = {period:g} s must be a whole multiple of dt = {dt:g} s"
            )
    _positive("rtol", rtol)
    _positive("atol", atol)
    bound = bind_controller(controller, model)
    limit = None
    if saturate:
        limit = model.effort_limit
        limit = np.where((limit > 0) & np.isfinite(limit), limit, np.inf)
    n_steps = max(1, round(duration / dt))
    qd0, vd0, _ = ref(0.0)
    q = _initial(q0, qd0, model.nq, "q0")
    v = _initial(v0, vd0, model.nq, "v0")
    if integrator == "rk4" and check_step:
        check_rk4_step(model, controller, bound, ref, dt, n_steps * dt, saturate=limit)
    if hold and check_step:
        check_zoh_period(model, bound, ref, hold * dt, n_steps * dt)
    if kernel not in KERNELS:
        raise ConfigError(f"unknown kernel {kernel!r}; choose one of {list(KERNELS)}")
    bar = _Progress(progress, n_steps * dt)
    job = _Job(model, ref, bound, limit, q, v, dt, n_steps, hold, record_every, max_velocity,
               integrator, control, bar)  # fmt: skip
    if kernel == "compiled-tree":
        fast = _try_tree(job)
        if fast is None:
            raise ConfigError(
                "the compiled tree kernel does not apply: it needs rk4, continuous control, "
                "pd-gravity or pd and a piecewise-quintic reference on a fixed-base model of "
                "revolute joints; use kernel='auto' or 'pinocchio'"
            )
        return fast
    if kernel != "pinocchio":
        fast, reason = _try_compiled(job)
        if fast is None and kernel == "auto":
            fast = _try_tree(job)
        if fast is not None:
            return fast
        if kernel == "compiled":
            raise ConfigError(
                f"the compiled kernel does not apply: {reason}; use kernel='auto' or 'pinocchio'"
            )
    wall = time.perf_counter()
    runner = _run_rk4 if integrator == "rk4" else _run_adaptive
    t_rec, q_rec, v_rec, failure = runner(
        model,
        ref,
        bound,
        limit,
        q,
        v,
        dt,
        n_steps,
        hold,
        record_every,
        max_velocity,
        bar,
        integrator=integrator,
        rtol=rtol,
        atol=atol,
    )
    info = _run_info(
        model,
        bound,
        integrator,
        dt,
        control,
        hold * dt if control == "zoh" else None,
        time.perf_counter() - wall,
        failure,
    )
    result = _assemble(
        model, ref, bound, limit, np.array(t_rec), np.array(q_rec), np.array(v_rec), hold, dt, info
    )
    _raise_if_diverged(result, failure, max_velocity)
    return result


@dataclass(frozen=True, eq=False)
class _Job:
    """One checked run, as the compiled kernels take it (dt [s], q0 [rad], v0 [rad/s])."""

    model: BipedModel
    ref: Any
    bound: BoundController
    limit: np.ndarray | None
    q0: np.ndarray
    v0: np.ndarray
    dt: float
    n_steps: int
    hold: int
    record_every: int
    max_velocity: float
    integrator: str
    control: str
    bar: _Progress

    def fields(self) -> tuple[Any, ...]:
        """The fields in order, not copied (``dataclasses.astuple`` would deep-copy)."""
        return tuple(getattr(self, f.name) for f in dataclasses.fields(self))


def _try_compiled(job: _Job) -> tuple[SimulationResult | None, str]:
    """Run the compiled kernel when it applies; else ``(None, reason)``.

    The kernel must give the same trajectory as the Pinocchio path (to 1e-9) and raise
    DivergenceError (with the partial result) the same way.
    """
    (model, ref, bound, limit, q0, v0, dt, n_steps, hold, record_every, max_velocity,
     integrator, control, bar) = job.fields()  # fmt: skip

    try:
        from biped_pin.fast import single
    except ImportError as exc:  # numba missing or broken
        return None, f"the compiled kernel cannot be imported ({exc}); pip install numba"
    prep, reason = single.prepare(model, ref, bound, limit, n_steps * dt, integrator)
    if prep is None:
        return None, reason
    raw = single.run(
        prep,
        q0,
        v0,
        dt,
        n_steps,
        hold,
        record_every,
        max_velocity,
        progress=bar.update if bar.enabled else None,
    )
    failure = None if raw.failure is None else (raw.failure[0], model.joint_names[raw.failure[1]])
    info = _run_info(
        model,
        bound,
        integrator,
        dt,
        control,
        hold * dt if control == "zoh" else None,
        raw.wall,
        failure,
    )
    info = dataclasses.replace(
        info,
        kernel="compiled",
        saturation_counts=tuple(int(s) for s in raw.sat) if limit is not None else (),
    )
    r6, r1 = raw.rec6, raw.rec1
    result = SimulationResult(
        t=r1[0],
        q=r6[0],
        v=r6[1],
        a=r6[2],
        tau=r6[3],
        q_des=r6[4],
        v_des=r6[5],
        a_des=r6[6],
        error=r6[7],
        power=r6[8],
        V=r1[1],
        Vdot=r1[2],
        kinetic=r1[3],
        potential=r1[4],
        info=info,
    )
    _raise_if_diverged(result, failure, max_velocity)
    return result, ""


def _try_tree(job: _Job) -> SimulationResult | None:
    """The compiled general kernel (:mod:`biped_pin.fast.tree`: ABA over the Pinocchio tree)
    for rk4, continuous control, PD + gravity or PD and a piecewise-quintic reference; None
    when it does not apply."""
    (model, ref, bound, limit, q0, v0, dt, n_steps, hold, record_every, max_velocity,
     integrator, control, bar) = job.fields()  # fmt: skip

    try:
        from biped_pin.fast import single, tree
    except ImportError:  # numba missing or broken: the Pinocchio path
        return None
    code = tree.CONTROLLERS.get(bound.kind)
    law = getattr(bound, "law", None)
    known = getattr(law, "__module__", "") == "biped_pin.control" and getattr(
        law, "__qualname__", ""
    ) == single._LAWS.get(bound.kind)
    if integrator != "rk4" or control != "continuous" or hold or code is None or not known:
        return None
    if bound.kp is None or bound.kv is None:
        return None
    pw = single.piecewise_of(ref, n_steps * dt)
    if isinstance(pw, str) or pw[1].shape[2] != model.nq:
        return None
    tr, _ = tree.try_tree(model)
    if tr is None:
        return None
    lim = np.full(model.nq, np.inf) if limit is None else np.array(limit, dtype=float)
    raw = tree.run(
        tr, code, bound.kp, bound.kv, lim, pw, q0, v0, dt, n_steps, record_every, max_velocity
    )
    bar.update(raw.t[-1])
    failure = None if raw.failure is None else (raw.failure[0], model.joint_names[raw.failure[1]])
    info = _run_info(model, bound, integrator, dt, control, None, raw.wall, failure)
    info = dataclasses.replace(info, kernel="compiled-tree")
    result = _assemble_tree(tr, code, model, ref, bound, lim, limit, raw.t, raw.q, raw.v, info)
    _raise_if_diverged(result, failure, max_velocity)
    return result


def _assemble_tree(
    tr: Any,
    code: int,
    model: BipedModel,
    ref: Any,
    bound: BoundController,
    lim: np.ndarray,
    limit: np.ndarray | None,
    t: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    info: RunInfo,
) -> SimulationResult:
    """:func:`_assemble` (continuous control) with the compiled tree's torque, acceleration,
    energies [J] and gravity power [W] at the samples."""

    from biped_pin.fast import tree

    n, N = model.nq, len(t)
    qd, vd, ad = ref(t)
    qd, vd, ad = (np.asarray(x, float).reshape(N, n) for x in (qd, vd, ad))
    assert bound.kp is not None and bound.kv is not None
    tau, acc, kin, pot, grav_power, sat = tree.terms(
        tr, code, bound.kp, bound.kv, lim, qd, vd, q, v
    )
    return _package(t, q, v, acc, tau, qd, vd, ad, kin, pot, grav_power, bound,
                    sat if limit is not None else None, info)  # fmt: skip


def _raise_if_diverged(
    result: SimulationResult, failure: tuple[float, str] | None, max_velocity: float
) -> None:
    """Raise DivergenceError (time, joint, the partial result attached) if the run failed."""
    if failure is None:
        return
    t_fail, joint = failure
    raise DivergenceError(
        f"simulation diverged at t = {t_fail:.4f} s in joint {joint!r} (state non-finite "
        f"or |v| > {max_velocity:g} rad/s); lower dt or the gains, or add armature; the "
        f"partial result up to t = {result.t[-1]:.4f} s is attached (error.partial)",
        partial=result,
        time=t_fail,
        joint=joint,
    )


def _initial(x: Any, default: np.ndarray, n: int, name: str) -> np.ndarray:
    arr = np.array(default if x is None else x, dtype=float)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be {n} finite numbers, got {np.asarray(x).tolist()}")
    return arr


def _torque(
    bound: BoundController,
    limit: np.ndarray | None,
    t: float,
    q: np.ndarray,
    v: np.ndarray,
    ref: Callable[..., Any],
) -> np.ndarray:
    qd, vd, ad = ref(t)
    tau = bound(t, q, v, qd, vd, ad)
    return tau if limit is None else np.clip(tau, -limit, limit)


def _bad_joint(model: BipedModel, q: np.ndarray, v: np.ndarray, vmax: float) -> str | None:
    bad = ~np.isfinite(q) | ~np.isfinite(v) | (np.abs(v) > vmax)
    return model.joint_names[int(np.argmax(bad))] if bad.any() else None


def _run_rk4(model, ref, bound, limit, q, v, dt, n_steps, hold, every, vmax, bar, **_):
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


def _run_adaptive(
    model, ref, bound, limit, q, v, dt, n_steps, hold, every, vmax, bar, *, integrator, rtol, atol
):
    from scipy.integrate import solve_ivp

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
    for t0, t1 in segments:
        tau_hold = _torque(bound, limit, t0, x[:n], x[n:], ref) if hold else None

        def f(t, x, tau_hold=tau_hold):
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


def _run_info(
    model: BipedModel,
    bound: BoundController,
    integrator: str,
    dt: float,
    control: str,
    period: float | None,
    wall: float,
    failure: Any,
) -> RunInfo:
    roles: dict[str, dict[str, float | int | str]] = {
        r.role: {"index": r.index, "joint": r.joint, "sign": r.sign, "offset": r.offset}
        for r in model.roles.values()
    }
    return RunInfo(
        model_name=model.name,
        model_fingerprint=model.fingerprint,
        model_source=model.source,
        joint_names=model.joint_names,
        roles=roles,
        controller=bound.kind,
        kp=None if bound.kp is None else bound.kp.tolist(),
        kv=None if bound.kv is None else bound.kv.tolist(),
        integrator=integrator,
        dt=dt,
        control=control,
        control_period=period,
        status="complete" if failure is None else "diverged",
        message="" if failure is None else f"diverged at t = {failure[0]:.4f} s in {failure[1]}",
        wall_time=wall,
    )


def _assemble(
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
) -> SimulationResult:
    """Recompute torque, acceleration, energies and the Lyapunov function at the samples."""

    m, d, n = model.model, model.data, model.nq
    N = len(t)
    qd, vd, ad = ref(t) if N else (np.zeros((0, n)),) * 3
    qd, vd, ad = (np.asarray(x, float).reshape(N, n) for x in (qd, vd, ad))
    tau, acc = np.zeros((N, n)), np.zeros((N, n))
    kin, pot, grav_power = np.zeros(N), np.zeros(N), np.zeros(N)
    sat = np.zeros(n, dtype=int)
    for i in range(N):
        ti = t[i]
        if hold:  # the torque held at the last control tick
            tick = math.floor(round(ti / dt, 6) / hold) * hold * dt
            if i == N - 1 and round(ti / dt) % hold == 0:
                tick = ti
            qk, vk = _state_at(t, q, v, tick)
            raw = bound(tick, qk, vk, *ref(tick))
        else:
            raw = bound(ti, q[i], v[i], qd[i], vd[i], ad[i])
        tau[i] = raw if limit is None else np.clip(raw, -limit, limit)
        if limit is not None:
            sat += np.abs(raw) > limit
        acc[i] = pin.aba(m, d, q[i], v[i], tau[i])
        M = pin.crba(m, d, q[i])
        M = np.triu(M) + np.triu(M, 1).T
        kin[i] = 0.5 * v[i] @ M @ v[i]
        pot[i] = pin.computePotentialEnergy(m, d, q[i])
        grav_power[i] = v[i] @ pin.computeGeneralizedGravity(m, d, q[i])
    return _package(t, q, v, acc, tau, qd, vd, ad, kin, pot, grav_power, bound,
                    sat if limit is not None else None, info)  # fmt: skip


def _package(
    t: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    acc: np.ndarray,
    tau: np.ndarray,
    qd: np.ndarray,
    vd: np.ndarray,
    ad: np.ndarray,
    kin: np.ndarray,
    pot: np.ndarray,
    grav_power: np.ndarray,
    bound: BoundController,
    sat: np.ndarray | None,
    info: RunInfo,
) -> SimulationResult:
    """The result from the sample arrays: error, power, and the Lyapunov function of eq. 29
    with its exact derivative dV/dt = v'(tau - g) + e'Kp de/dt (NaN without Kp)."""

    err, derr = qd - q, vd - v
    if bound.kp is not None:
        V = kin + 0.5 * np.einsum("ni,ij,nj->n", err, bound.kp, err)
        Vdot = (np.einsum("ni,ni->n", v, tau) - grav_power
                + np.einsum("ni,ij,nj->n", err, bound.kp, derr))  # fmt: skip
    else:
        V = Vdot = np.full(len(t), np.nan)
    if sat is not None:
        info = dataclasses.replace(info, saturation_counts=tuple(int(x) for x in sat))
    return SimulationResult(t=t, q=q, v=v, a=acc, tau=tau, q_des=qd, v_des=vd, a_des=ad,
                            error=err, power=tau * v, V=V, Vdot=Vdot, kinetic=kin,
                            potential=pot, info=info)  # fmt: skip


def _state_at(
    t: np.ndarray, q: np.ndarray, v: np.ndarray, tick: float
) -> tuple[np.ndarray, np.ndarray]:
    i = int(np.argmin(np.abs(t - tick)))
    if abs(t[i] - tick) > 1e-9:
        raise SimulationError(
            f"zoh control tick t = {tick:g} s is not a recorded sample; "
            "use record_every = 1 or a multiple of the control period"
        )
    return q[i], v[i]
