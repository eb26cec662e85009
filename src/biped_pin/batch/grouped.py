"""Sweep runs on the batched kernel: which runs share a batch, and the rows of one batch.

Runs that differ only in their gains (``controller.kp``/``controller.kv``: same model and
scale, gait, controller kind, simulation and environment tables) form a group; the driver
cuts each group into :class:`RunChunk` s, one per submission, and a worker integrates a chunk
with one :func:`biped_pin.fast.simulate_batch` call (one thread: the backend gives the
parallelism). Each run's row is then the row of the one-at-a-time path
(:func:`biped_pin.batch.worker.execute`), to rounding:

- before integrating, each run goes through the checks ``simulate`` makes (run size, ZOH
  period, the RK4 step check with the compiled kernel's linearisation); a run refused there
  runs through ``simulate`` instead, which records its error exactly;
- ``simulate_batch`` records q, v, tau every ``record_every`` steps and the last sample (the
  samples of the single run); the other arrays of the
  :class:`~biped_pin.sim.result.SimulationResult` come from the Python definitions the
  compiled kernel is verified against: the reference at the sample times, and per leg the
  closed form of :mod:`biped_pin.dynamics.paper` (M, C, g: acceleration, kinetic and
  potential energy, gravity power), assembled by the Pinocchio path's own
  :func:`biped_pin.sim._job.package` (error, power, V and dV/dt of eq. 29). The table's
  metrics (summary, steady cycles, motor side, Lyapunov certificate) are then computed by the
  same code from the same samples;
- a run that diverges raises the same DivergenceError (time, joint, partial result).

A run that does not fit (another integrator or kernel, an environment, a user law, a model the
closed form does not cover, a reference that is not a piecewise quintic, a group of one)
runs through ``simulate``; :attr:`RunOutcome.path` says which path and why.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from biped_pin.batch.spec import RunSpec
from biped_pin.batch.worker import (
    CAUGHT,
    RunOutcome,
    RunTask,
    execute,
    failed_outcome,
    finished_outcome,
    model_of,
    reference_of,
)

__all__ = ["BATCHED", "MAX_CHUNK", "RunChunk", "execute_chunk", "plan_chunks"]

BATCHED = "batched"
""":attr:`RunOutcome.path` of a run integrated by ``simulate_batch``."""
MAX_CHUNK = 32
"""Most runs per chunk (a chunk's recorded samples are in memory at once)."""

_GAIN_KEYS = ("kp", "kv")
_KERNELS = ("auto", "compiled")


@dataclass(frozen=True)
class RunChunk:
    """Runs a worker executes in one submission: ``batched`` in one ``simulate_batch``
    call, else each through ``simulate`` (``reason`` says why)."""

    tasks: tuple[RunTask, ...]
    batched: bool
    reason: str = ""


def _static_reason(run: RunSpec) -> str:
    """Why a run cannot go batched, from its configuration alone ('' if it may)."""
    c = run.config
    s, ctl = c.simulation, c.controller
    if s.integrator != "rk4":
        return f"integrator {s.integrator!r} (the batched kernel integrates rk4)"
    if s.kernel not in _KERNELS:
        return f"kernel {s.kernel!r} asked for"
    if (ctl.feedforward or "none") != "none":
        return f"feedforward {ctl.feedforward!r}"
    if c.environment.active:
        return "an environment (the batched kernel has none)"
    return ""


def _group_key(run: RunSpec) -> str:
    tables = run.config.to_dict()
    tables["controller"] = {k: v for k, v in tables["controller"].items() if k not in _GAIN_KEYS}
    return json.dumps([tables, run.scale], sort_keys=True, default=str)


def plan_chunks(
    runs: Sequence[RunSpec], tasks: Sequence[RunTask], *, batched: bool, capacity: int
) -> list[RunChunk]:
    """Chunks of ``tasks`` (``tasks[i]`` is ``runs[i]``) in run order: runs that differ only
    in their gains share a group, cut into near-equal chunks of 2 to :data:`MAX_CHUNK` runs,
    about two per in-flight slot (``capacity``: every worker busy, and the progress bar moves
    at least twice per slot); every other run alone."""
    if not batched:
        return [RunChunk((t,), False, "one at a time (batched=False)") for t in tasks]
    groups: dict[str, list[int]] = {}
    reasons: dict[int, str] = {}
    for i, run in enumerate(runs):
        why = _static_reason(run)
        if why:
            reasons[i] = why
        else:
            groups.setdefault(_group_key(run), []).append(i)
    first: dict[int, RunChunk] = {}
    for members in groups.values():
        if len(members) == 1:
            reasons[members[0]] = "no other run differs from it in the gains only"
            continue
        target = min(MAX_CHUNK, math.ceil(len(members) / (2 * max(1, capacity))))
        k = max(1, min(len(members) // 2, math.ceil(len(members) / max(2, target))))
        for part in np.array_split(np.array(members), k):  # sizes differ by one at most
            first[int(part[0])] = RunChunk(tuple(tasks[int(i)] for i in part), True)
    chunks = []
    for i, task in enumerate(tasks):
        if i in reasons:
            chunks.append(RunChunk((task,), False, reasons[i]))
        elif i in first:
            chunks.append(first[i])
    return chunks


def execute_chunk(chunk: RunChunk) -> list[RunOutcome]:
    """Every run of ``chunk``: one ``simulate_batch`` call if batched (runs refused by the
    checks or the kernel go through ``simulate``), else one ``simulate`` per run."""
    if not chunk.batched:
        return [replace(execute(t), path=chunk.reason) for t in chunk.tasks]
    return _batched(chunk.tasks)


@dataclass(frozen=True, eq=False)
class _Checked:
    """One run that passed simulate's checks: its bound law and grid."""

    task: RunTask
    config: Any
    bound: Any
    dt: float
    duration: float
    hold: int
    record_every: int
    limit: np.ndarray | None
    own: float  # [s] spent on this run before the batch


def _fallback(task: RunTask, reason: str) -> RunOutcome:
    return replace(execute(task), path=reason)


def _batched(tasks: Sequence[RunTask]) -> list[RunOutcome]:
    from biped_pin.config import RunConfig
    from biped_pin.fast.single import try_planar_biped

    try:
        config0 = RunConfig.from_dict(tasks[0].config, source=f"run {tasks[0].key}")
        model = model_of(config0, tasks[0].scale)
        ref = reference_of(config0, model)
    except CAUGHT as exc:
        return [_fallback(t, f"model or gait not built here ({type(exc).__name__})") for t in tasks]
    planar, why = try_planar_biped(model)
    if planar is None:
        return [_fallback(t, f"the closed form does not apply: {why}") for t in tasks]
    outcomes: dict[int, RunOutcome] = {}
    checked: list[tuple[int, _Checked]] = []
    for i, task in enumerate(tasks):
        start = time.perf_counter()
        try:
            run, reason = _check(task, model, ref)
        except CAUGHT:
            outcomes[i] = _fallback(task, "refused by simulate's checks (its error recorded)")
            continue
        if run is None:
            outcomes[i] = _fallback(task, reason)
            continue
        checked.append((i, replace(run, own=time.perf_counter() - start)))
    if checked:
        try:
            rows = _integrate(model, planar, ref, [c for _, c in checked])
        except CAUGHT as exc:  # e.g. gains simulate takes but the batch refuses
            why = f"simulate_batch refused the chunk ({exc})"
            rows = [_fallback(c.task, why) for _, c in checked]
        outcomes.update((i, row) for (i, _), row in zip(checked, rows, strict=True))
    return [outcomes[i] for i in range(len(tasks))]


def _check(task: RunTask, model: Any, ref: Any) -> tuple[_Checked | None, str]:
    """simulate's checks of a run without an environment, in its order (any failure raises
    the same error); ``(None, reason)`` when the compiled kernel does not apply."""
    import functools

    from biped_pin._checks import positive
    from biped_pin.config import RunConfig
    from biped_pin.control.laws import bind_controller
    from biped_pin.control.stability import check_rk4_step, check_zoh_period
    from biped_pin.fast import single
    from biped_pin.run import prepare
    from biped_pin.sim import _compiled_path
    from biped_pin.sim.closed_loop import check_run_size, torque_limit, zoh_hold

    config = RunConfig.from_dict(task.config, source=f"run {task.key}")
    run = prepare(config, model, ref)
    o = run.options
    env = o["environment"]
    if env is not None and not env.is_empty:
        return None, "an environment (the batched kernel has none)"
    dt = positive("dt", o["dt"] if o["dt"] is not None else 1e-3)
    duration = positive("duration", o["duration"])
    check_run_size(duration, dt, o["record_every"])
    hold = zoh_hold(o["control"], o["control_period"], dt)
    positive("rtol", o["rtol"])
    positive("atol", o["atol"])
    bound = bind_controller(run.controller, model)
    limit = torque_limit(model, o["saturate"])
    n_steps = max(1, round(duration / dt))
    prep, reason = single.prepare(model, ref, bound, limit, n_steps * dt, "rk4")
    if prep is None:
        return None, f"the compiled kernel does not apply: {reason}"
    jac = functools.partial(_compiled_path.jacobians, prep)
    win = functools.partial(_compiled_path.windows, prep)
    check_rk4_step(model, run.controller, bound, ref, dt, n_steps * dt, saturate=limit,
                   jacobians=jac, integrate=win)  # fmt: skip
    if hold:
        check_zoh_period(model, bound, ref, hold * dt, n_steps * dt)
    return _Checked(task, config, bound, dt, duration, hold, o["record_every"], limit, 0.0), ""


def _integrate(model: Any, planar: Any, ref: Any, runs: list[_Checked]) -> list[RunOutcome]:
    """One ``simulate_batch`` call for ``runs`` (same grid and law kind), then each row."""
    from biped_pin.fast.batch import simulate_batch

    r0 = runs[0]
    res = simulate_batch(
        model,
        ref,
        [r.bound.kp for r in runs],
        [r.bound.kv for r in runs],
        controller=r0.bound.kind,
        duration=r0.duration,
        dt=r0.dt,
        control="zoh" if r0.hold else "continuous",
        control_period=r0.hold * r0.dt if r0.hold else None,
        saturate=r0.limit is not None,
        record_every=r0.record_every,
        threads=1,
    )
    start = time.perf_counter()
    desired = tuple(np.asarray(x) for x in ref(res.t))  # one grid for the whole chunk
    share = (res.wall_time + time.perf_counter() - start) / len(runs)
    return [_row(model, planar, ref, desired, res, b, r, share) for b, r in enumerate(runs)]


def _row(
    model: Any,
    planar: Any,
    ref: Any,
    desired: tuple[np.ndarray, ...],
    res: Any,
    b: int,
    run: _Checked,
    share: float,
) -> RunOutcome:
    """Run ``b`` of ``res`` as the one-at-a-time path's outcome (``desired``: q, v, a of
    the reference on ``res.t``)."""
    from biped_pin.errors import DivergenceError
    from biped_pin.run import with_gait_file_record
    from biped_pin.sim._job import package, raise_if_diverged, run_info

    start = time.perf_counter()
    X = res.trajectories[b]
    n = X.shape[0] if res.status[b] == 0 else int(np.argmax(~np.isfinite(X[:, 0, 0])))
    # contiguous (n, nq) copies, the layout of the single run's arrays
    q, v, tau = (np.ascontiguousarray(X[:n, k]) for k in range(3))
    t = res.t[:n].copy()
    q_des, v_des, a_des = (x[:n].copy() for x in desired)
    acc, kin, pot, grav_power = _leg_terms(planar, q, v, tau)
    failure = None
    if res.status[b] != 0:
        failure = (float(res.fail_time[b]), model.joint_names[int(res.fail_joint[b])])
    period = run.hold * run.dt if run.hold else None
    control = "zoh" if run.hold else "continuous"
    info = run_info(model, run.bound, "rk4", run.dt, control, period, share, failure, ref)
    info = replace(info, kernel="compiled")
    if run.limit is not None:  # samples whose (held) torque is clipped, as the kernel counts
        sat = np.sum(np.abs(tau) >= run.limit, axis=0)
        info = replace(info, saturation_counts=tuple(int(s) for s in sat))
    result = package(t, q, v, acc, tau, q_des, v_des, a_des, kin, pot, grav_power, run.bound,
                     None, info)  # fmt: skip
    try:
        raise_if_diverged(result, failure, 1e3)  # simulate's default max_velocity
    except DivergenceError as exc:
        wall = run.own + share + time.perf_counter() - start
        return replace(failed_outcome(run.task, type(exc).__name__, str(exc), wall), path=BATCHED)
    result = with_gait_file_record(result, ref)
    return finished_outcome(run.task, result, run.own + share, start, path=BATCHED)


def _leg_terms(
    planar: Any, q: np.ndarray, v: np.ndarray, tau: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per sample: acceleration [rad/s^2], kinetic and potential energy [J] (Pinocchio's
    potential: the verified offset added) and gravity power v'g(q) [W], from each leg's
    closed form (:mod:`biped_pin.dynamics.paper`, the definition the kernel is checked
    against)."""
    from biped_pin.dynamics import paper

    acc = np.empty_like(q)
    kin = np.zeros(len(q))
    pot = np.full(len(q), float(planar.potential_offset))
    grav_power = np.zeros(len(q))
    for p, ix in zip(planar.legs, planar.index, strict=True):
        ql, vl = q[:, ix], v[:, ix]
        M = paper.mass_matrix(p, ql)  # once: paper.forward_dynamics and kinetic_energy, fused
        g = paper.gravity(p, ql)
        bias = np.einsum("nij,nj->ni", paper.coriolis_matrix(p, ql, vl), vl) + g
        acc[:, ix] = np.linalg.solve(M, (tau[:, ix] - bias)[..., None])[..., 0]
        kin += 0.5 * np.einsum("ni,nij,nj->n", vl, M, vl)
        pot += paper.potential_energy(p, ql)
        grav_power += np.einsum("ni,ni->n", vl, g)
    return acc, kin, pot, grav_power
