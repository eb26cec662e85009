"""Many closed-loop runs at once: one model and reference, a gain set per run, threads.

:func:`simulate_batch` integrates B runs with the compiled kernel (RK4, closed-form planar
legs), spreading runs over threads, and returns per-run metrics: the figures of
:meth:`biped_pin.sim.result.SimulationResult.summary` (computed on every dt sample, as a single
run with ``record_every=1``), Lyapunov checks and the final state. Trajectories (q, v, tau)
are optional, decimated, and can stream to a ``.npy`` file so memory stays bounded.

Lean batches (continuous PD or PD + gravity, diagonal gains, no torque limit) run the model's
generated code (:mod:`biped_pin.fast._batch_code`: numba compiles nothing for them); the
others numba's lanes kernel (diagonal gains) or its one-run-at-a-time kernel.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from biped_pin._checks import positive
from biped_pin.choices import CONTROL_MODES, CONTROLLERS, check_choice
from biped_pin.control.laws import as_gain_matrix
from biped_pin.errors import ConfigError
from biped_pin.fast import _batch_code, single, structs
from biped_pin.fast._batch_kernel import M_FIELDS, S_FIELDS, run_batch
from biped_pin.fast._lanes import run_lanes
from biped_pin.gait.reference import as_reference
from biped_pin.model.loader import BipedModel
from biped_pin.sim.result import JointSummary, Summary

__all__ = ["BatchResult", "simulate_batch"]

_M = {name: i for i, name in enumerate(M_FIELDS)}
_S = {name: i for i, name in enumerate(S_FIELDS)}
_V_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class BatchResult:
    """Metrics of B runs (arrays with a leading run axis; joints in ``joint_names`` order).

    Per joint (B, nq): ``rms_error``/``peak_error`` [rad], ``rms_torque``/``peak_torque``
    [N m], ``peak_velocity`` [rad/s], ``peak_power`` [W], ``net_work``/``positive_work`` [J],
    ``saturated`` (samples with |raw torque| > limit). Per run (B,): ``status`` (0 complete, 1
    diverged), ``fail_time`` [s] (NaN), ``fail_joint`` (-1), ``duration`` [s] simulated up to
    the last good sample, ``V_max_increase`` [J] (largest V increase between samples),
    ``Vdot_max`` [W], ``V_monotone`` (V never rose by more than 1e-9 (1 + |V(0)|)).
    ``q_final``/``v_final`` (B, nq): state at the end (the runaway state of a diverged run).
    ``kp``/``kv`` (B, nq, nq) the gains. ``t`` (N,) [s] and ``trajectories`` (B, N, 3, nq)
    with q [rad], v [rad/s], tau [N m] (NaN after a divergence) when recorded, else None;
    ``trajectory_path`` the ``.npy`` file they stream to (``numpy.load(path, mmap_mode="r")``).
    """

    joint_names: tuple[str, ...]
    roles: tuple[str, ...]
    kp: np.ndarray
    kv: np.ndarray
    controller: str
    dt: float
    rms_error: np.ndarray
    peak_error: np.ndarray
    rms_torque: np.ndarray
    peak_torque: np.ndarray
    peak_velocity: np.ndarray
    peak_power: np.ndarray
    net_work: np.ndarray
    positive_work: np.ndarray
    saturated: np.ndarray
    status: np.ndarray
    fail_time: np.ndarray
    fail_joint: np.ndarray
    duration: np.ndarray
    V_max_increase: np.ndarray
    Vdot_max: np.ndarray
    V_monotone: np.ndarray
    q_final: np.ndarray
    v_final: np.ndarray
    t: np.ndarray | None
    trajectories: np.ndarray | None
    trajectory_path: Path | None
    wall_time: float
    threads: int

    def __len__(self) -> int:
        return int(self.status.shape[0])

    def summary(self, i: int) -> Summary:
        """Run ``i`` as the per-joint :class:`~biped_pin.sim.result.Summary` of a single run."""
        rows = tuple(
            JointSummary(
                joint=name,
                role=self.roles[j],
                rms_error_deg=math.degrees(float(self.rms_error[i, j])),
                peak_error_deg=math.degrees(float(self.peak_error[i, j])),
                peak_torque=float(self.peak_torque[i, j]),
                rms_torque=float(self.rms_torque[i, j]),
                peak_velocity=float(self.peak_velocity[i, j]),
                peak_power=float(self.peak_power[i, j]),
                net_work=float(self.net_work[i, j]),
                positive_work=float(self.positive_work[i, j]),
                saturated_samples=int(self.saturated[i, j]),
            )
            for j, name in enumerate(self.joint_names)
        )
        status = "complete" if self.status[i] == 0 else "diverged"
        return Summary(rows, float(self.duration[i]), status)


def _gain_batch(gains: Any, bm: BipedModel, name: str) -> np.ndarray:
    """(B, n, n) symmetric positive-definite gains from (B,), (B, n), (B, n, n) or a list."""
    n = bm.nq
    try:
        arr = np.array(gains, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.ndim not in (1, 2, 3) or arr.shape[1:] not in ((), (n,), (n, n)):
        if isinstance(gains, list | tuple):
            return np.stack([as_gain_matrix(g, bm, f"{name}[{i}]") for i, g in enumerate(gains)])
        raise ConfigError(
            f"{name} must be a batch: shape (B,), (B, {n}) or (B, {n}, {n}), or a list of gains"
        )
    if arr.ndim == 1:
        arr = arr[:, None, None] * np.eye(n)
    elif arr.ndim == 2:
        arr = arr[:, :, None] * np.eye(n)
    if arr.shape[0] == 0 or not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must hold at least one run of finite gains")
    if not np.allclose(arr, np.swapaxes(arr, 1, 2), rtol=0, atol=1e-12 * max(1.0, abs(arr).max())):
        raise ConfigError(f"{name}: every gain matrix must be symmetric")
    low = np.linalg.eigvalsh(arr)[:, 0]
    if np.any(low <= 0.0):
        i = int(np.argmin(low))
        raise ConfigError(f"{name}[{i}] is not positive definite (smallest eigenvalue {low[i]:g})")
    return np.ascontiguousarray(arr)


def _states(x: Any, default: np.ndarray, B: int, name: str) -> np.ndarray:
    arr = np.array(default if x is None else x, dtype=float)
    if arr.shape == default.shape:
        arr = np.broadcast_to(arr, (B, default.size))
    if arr.shape != (B, default.size) or not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be {default.size} finite values or ({B}, {default.size})")
    return np.ascontiguousarray(arr)


def simulate_batch(
    model: BipedModel,
    reference: Any,
    kp_batch: Any,
    kv_batch: Any,
    *,
    controller: str = "pd-gravity",
    duration: float | None = None,
    dt: float = 1e-3,
    control: str = "continuous",
    control_period: float | None = None,
    q0: Any = None,
    v0: Any = None,
    saturate: bool = False,
    max_velocity: float = 1e3,
    record_every: int = 0,
    trajectory_file: str | Path | None = None,
    threads: int | None = None,
    chunk: int = 256,
) -> BatchResult:
    """Run one closed loop per gain set, in parallel; same dynamics as :func:`biped_pin.simulate`.

    Args:
        model: a biped whose legs qualify for the closed form (else :class:`ConfigError`).
        reference: a piecewise-quintic reference (a gait, a spline), a SetPoint or an array.
        kp_batch, kv_batch: B gain sets each: shape (B,), (B, nq) or (B, nq, nq), or a list of
            anything :func:`~biped_pin.control.laws.as_gain_matrix` takes [N m/rad], [N m s/rad].
        controller: ``"pd-gravity"``, ``"pd"`` or ``"computed-torque"``.
        duration: simulated time [s]; default the reference's duration.
        dt: RK4 step [s]; control, control_period: as in ``simulate`` (``"zoh"`` holds).
        q0, v0: (nq,) or (B, nq) initial states; default the reference at t = 0.
        saturate: clip torques at the URDF effort limits (and count clipped samples).
        max_velocity: |v| above this [rad/s] marks a run diverged (it stops there).
        record_every: > 0 keeps q, v, tau every that many steps (and the last sample).
        trajectory_file: stream the trajectories to this ``.npy`` (memory-mapped) file.
        threads: threads (default: numba's, all cores); chunk: runs per parallel call.

    No RK4 step-size check is made (see :func:`biped_pin.control.stability.check_rk4_step`); runs
    that blow up are reported in ``status``.
    """
    import numba

    check_choice("controller", controller, CONTROLLERS)
    check_choice("control", control, CONTROL_MODES)
    dt = positive("dt", dt)
    ref = as_reference(reference, model.nq)
    duration = positive(
        "duration", duration if duration is not None else getattr(ref, "duration", None)
    )
    n_steps = max(1, round(duration / dt))
    hold = 0  # continuous; ZOH holds the torque over `hold` >= 1 steps
    if control == "zoh":
        period = positive("control_period", control_period or dt)
        hold = round(period / dt)
        if hold < 1 or abs(hold * dt - period) > 1e-9 * period:
            raise ConfigError(f"control_period = {period:g} s must be a multiple of dt = {dt:g}")
    if isinstance(record_every, bool) or not isinstance(record_every, int) or record_every < 0:
        raise ConfigError(f"record_every = {record_every!r} must be an integer >= 0")
    if trajectory_file is not None and record_every == 0:
        raise ConfigError("trajectory_file needs record_every >= 1")
    kp, kv = _gain_batch(kp_batch, model, "kp_batch"), _gain_batch(kv_batch, model, "kv_batch")
    B = kp.shape[0]
    if kv.shape[0] != B:
        raise ConfigError(f"kp_batch has {B} runs, kv_batch {kv.shape[0]}")
    planar, reason = single.try_planar_biped(model)
    if planar is None:
        raise ConfigError(f"simulate_batch needs the compiled kernel: {reason}")
    pw = single.piecewise_of(ref, n_steps * dt)
    if isinstance(pw, str):
        raise ConfigError(f"simulate_batch: {pw}")
    qd0, vd0, _ = ref(0.0)
    Q0, V0 = _states(q0, np.asarray(qd0), B, "q0"), _states(v0, np.asarray(vd0), B, "v0")
    lim = np.full(model.nq, np.inf)
    if saturate:
        lim = model.effort_limit
        lim = np.where((lim > 0) & np.isfinite(lim), lim, np.inf)
    diag = np.array([not np.any(kp[b] - np.diag(np.diag(kp[b]))) and not np.any(
        kv[b] - np.diag(np.diag(kv[b]))) for b in range(B)])  # fmt: skip
    n_rec = -(-n_steps // record_every) + 1 if record_every else 0
    traj: np.ndarray | None = None
    path = None
    if trajectory_file is not None:
        path = Path(trajectory_file)
        traj = np.lib.format.open_memmap(path, mode="w+", shape=(B, n_rec, 3, model.nq))
    elif record_every:
        traj = np.empty((B, n_rec, 3, model.nq))
    m_out, s_out = np.empty((B, len(M_FIELDS), 6)), np.empty((B, len(S_FIELDS)))
    code = single.CONTROLLER_CODES[controller]
    mo = single.legs_of(planar)
    grid = structs.steps(dt, n_steps, hold, record_every, max_velocity)
    dummy = np.empty((0, 0, 3, 6))
    before = numba.get_num_threads()
    n_threads = (
        before
        if threads is None
        else max(1, min(int(threads), int(getattr(numba.config, "NUMBA_NUM_THREADS", 1))))
    )
    numba.set_num_threads(n_threads)
    ir_path = _batch_code.lean(code, hold, diag, lim)
    wall = time.perf_counter()
    try:
        for b0 in range(0, B, max(1, chunk)):
            sl = slice(b0, min(B, b0 + max(1, chunk)))
            out = dummy if traj is None else np.asarray(traj[sl])
            if ir_path:  # the common case: the model's generated code, threads across runs
                _batch_code.run(mo, pw, code, kp[sl], kv[sl], Q0[sl], V0[sl], grid, m_out[sl],
                                s_out[sl], out, n_threads)  # fmt: skip
            elif diag[sl].all():  # runs stepped together, SIMD across runs
                run_lanes(mo, pw, code, kp[sl], kv[sl], lim, Q0[sl], V0[sl], grid, m_out[sl],
                          s_out[sl], out)  # fmt: skip
            else:
                run_batch(mo, pw, code, kp[sl], kv[sl], lim, diag[sl], Q0[sl], V0[sl], grid,
                          m_out[sl], s_out[sl], out)  # fmt: skip
            if isinstance(traj, np.memmap):
                traj.flush()
    finally:
        numba.set_num_threads(before)
    wall = time.perf_counter() - wall
    return _result(model, controller, dt, kp, kv, m_out, s_out, traj, path, n_rec, record_every,
                   n_steps, wall, n_threads)  # fmt: skip


def _result(
    bm: BipedModel,
    controller: str,
    dt: float,
    kp: np.ndarray,
    kv: np.ndarray,
    m: np.ndarray,
    s: np.ndarray,
    traj: np.ndarray | None,
    path: Path | None,
    n_rec: int,
    every: int,
    n_steps: int,
    wall: float,
    threads: int,
) -> BatchResult:
    n = s[:, _S["n_samples"]]
    T = s[:, _S["t_last"]]

    def integral(key: str) -> np.ndarray:  # trapezoid on the uniform dt grid, 0 for 1 sample
        f = key.removeprefix("sum_")
        val = dt * (m[:, _M[key]] - 0.5 * (m[:, _M["first_" + f]] + m[:, _M["last_" + f]]))
        return np.where((n > 1)[:, None], val, 0.0)

    def rms(key: str) -> np.ndarray:
        single_sample = np.sqrt(m[:, _M[key]])
        with np.errstate(divide="ignore", invalid="ignore"):
            val = np.sqrt(np.maximum(integral(key), 0.0) / T[:, None])
        return np.where((n > 1)[:, None], val, single_sample)

    roles = tuple(bm.role_of(j).role for j in range(bm.nq))
    V0, dV = s[:, _S["V_first"]], s[:, _S["dV_max"]]
    t = None if not every else np.minimum(np.arange(n_rec) * every, n_steps) * dt
    return BatchResult(
        joint_names=bm.joint_names,
        roles=roles,
        kp=kp,
        kv=kv,
        controller=controller,
        dt=dt,
        rms_error=rms("sum_e2"),
        peak_error=m[:, _M["peak_e"]].copy(),
        rms_torque=rms("sum_tau2"),
        peak_torque=m[:, _M["peak_tau"]].copy(),
        peak_velocity=m[:, _M["peak_v"]].copy(),
        peak_power=m[:, _M["peak_p"]].copy(),
        net_work=integral("sum_p"),
        positive_work=integral("sum_pos_p"),
        saturated=m[:, _M["saturated"]].astype(np.int64),
        status=s[:, _S["status"]].astype(np.int8),
        fail_time=s[:, _S["fail_time"]].copy(),
        fail_joint=s[:, _S["fail_joint"]].astype(np.int64),
        duration=T.copy(),
        V_max_increase=dV,
        Vdot_max=s[:, _S["Vdot_max"]].copy(),
        V_monotone=dV <= _V_TOL * (1.0 + np.abs(V0)),
        q_final=m[:, _M["q_final"]].copy(),
        v_final=m[:, _M["v_final"]].copy(),
        t=t,
        trajectories=traj,
        trajectory_path=path,
        wall_time=wall,
        threads=threads,
    )
