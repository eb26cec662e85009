"""One run of a sweep, as a worker executes it: config -> simulation -> one table row.

:func:`execute` is what every backend calls (in-process, in a pool process or on a Dask
worker). Models are loaded once per process and thread (cached by the model table and the
scale factors). A run that fails on bad input or numerics (:class:`~biped_pin.errors.BipedError`,
``FloatingPointError``, ``numpy.linalg.LinAlgError``) returns a row with ``status = "failed"``,
``error_type`` (the exception's class name) and ``error`` (its message); anything else is a bug
and propagates: the sweep stops after flushing the rows already finished.
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from biped_pin.errors import BipedError

__all__ = [
    "CAUGHT",
    "METRIC_KEYS",
    "ROLE_METRICS",
    "RunOutcome",
    "RunTask",
    "execute",
    "failed_outcome",
    "finished_outcome",
    "model_of",
    "reference_of",
]

ROLE_METRICS: tuple[str, ...] = (
    "rms_error_deg",
    "peak_error_deg",
    "peak_torque",
    "rms_torque",
    "peak_velocity",
    "peak_power",
    "net_work",
    "positive_work",
    "saturated_samples",
)
"""Per-joint columns ``<metric>:<role>`` (see :class:`biped_pin.sim.result.JointSummary`)."""

METRIC_KEYS: tuple[str, ...] = (
    "model_name",
    "nq",
    "kernel",
    "duration",
    "samples",
    "max_rms_error_deg",
    "max_peak_error_deg",
    "max_peak_torque",
    "max_rms_torque",
    "max_peak_power",
    "total_positive_work",
    "total_net_work",
    "saturation_count",
    "lyapunov_V0",
    "lyapunov_V_end",
    "lyapunov_max_increase",
    "lyapunov_nonincreasing",
    "lyapunov_identity_error",
    "lyapunov_certified",
)
"""Whole-run columns: maxima over joints, totals, Lyapunov quantities (eq. 29-31)."""

CAUGHT: tuple[type[BaseException], ...] = (BipedError, FloatingPointError, np.linalg.LinAlgError)
"""The failures a run records in its row (anything else is a bug and stops the sweep)."""
_CACHE: OrderedDict[tuple[Any, ...], Any] = OrderedDict()
_CACHE_SIZE = 16  # models, scaled models and gait references
_TRAJECTORY_KEYS = ("t", "q", "v", "tau", "q_des", "error")


@dataclass(frozen=True)
class RunTask:
    """What a worker needs: the run's index, key, config tables and scale (plain data)."""

    index: int
    key: str
    case: str
    config: Mapping[str, Any]
    scale: Mapping[str, Mapping[str, float]]
    trajectory_every: int = 0


@dataclass(frozen=True)
class RunOutcome:
    """A finished run: its table row and, if asked for, its decimated trajectory; ``path``:
    ``"batched"`` (:mod:`biped_pin.batch.grouped`) or why the run went through ``simulate``
    alone."""

    row: Mapping[str, Any]
    trajectory: Mapping[str, Any] | None = None
    path: str = ""


def _cached(key: tuple[Any, ...], make: Any) -> Any:
    if key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    value = _CACHE[key] = make()
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return value


def model_of(config: Any, scale: Mapping[str, Mapping[str, float]]) -> Any:
    """The run's model, loaded once per process and thread (Pinocchio data is not shared)."""
    from biped_pin.batch.perturb import scale_model
    from biped_pin.run import build_model

    base_key = (threading.get_ident(), json.dumps(config.model_tables(), sort_keys=True))
    base = _cached(base_key, lambda: build_model(config))
    if not scale:
        return base
    key = (*base_key, json.dumps(scale, sort_keys=True))
    return _cached(key, lambda: scale_model(base, scale))


def reference_of(config: Any, model: Any) -> Any:
    """The run's gait reference, built once per process, thread, model and gait table (it
    depends on the model's joint names and roles only, not on a scale)."""
    from biped_pin.run import build_reference

    tables = config.to_dict()
    key = (
        threading.get_ident(),
        "gait",
        json.dumps(config.model_tables(), sort_keys=True),
        json.dumps(tables["gait"], sort_keys=True),
    )
    return _cached(key, lambda: build_reference(config, model))


def _base_row(task: RunTask) -> dict[str, Any]:
    return {"run_index": task.index, "key": task.key, "case": task.case}


def failed_outcome(task: RunTask, error_type: str, message: str, wall: float) -> RunOutcome:
    """The row of a run that did not finish (all metric columns empty)."""
    row = {
        **_base_row(task),
        "status": "failed",
        "error_type": error_type,
        "error": message,
        "wall_time": wall,
    }
    return RunOutcome(row)


def execute(task: RunTask) -> RunOutcome:
    """Simulate one run and summarise it (failures on bad input become a failed row)."""
    from biped_pin.config import RunConfig
    from biped_pin.run import run_config

    start = time.perf_counter()
    try:
        config = RunConfig.from_dict(task.config, source=f"run {task.key}")
        model = model_of(config, task.scale)
        result = run_config(config, model=model, reference=reference_of(config, model))
    except CAUGHT as exc:
        return failed_outcome(task, type(exc).__name__, str(exc), time.perf_counter() - start)
    return finished_outcome(task, result, 0.0, start)


def finished_outcome(
    task: RunTask, result: Any, spent: float, start: float, *, path: str = ""
) -> RunOutcome:
    """The row (and decimated trajectory) of a run that returned ``result``; ``wall_time``
    is ``spent`` [s] plus the time since ``start`` (``time.perf_counter()``)."""
    try:
        row = {**_base_row(task), **_metrics(result)}
    except CAUGHT as exc:
        wall = spent + time.perf_counter() - start
        return RunOutcome(failed_outcome(task, type(exc).__name__, str(exc), wall).row, path=path)
    wall = spent + time.perf_counter() - start
    row.update(status="ok", error_type="", error="", wall_time=wall)
    traj = None
    if task.trajectory_every > 0:
        k = task.trajectory_every
        traj = {name: np.array(getattr(result, name)[::k]) for name in _TRAJECTORY_KEYS}
        traj["joint_names"] = np.array(result.joint_names)
    return RunOutcome(row, traj, path)


def _metrics(result: Any) -> dict[str, Any]:
    from biped_pin.control.lyapunov import lyapunov_certificate

    summary = result.summary()
    joints = summary.joints
    out: dict[str, Any] = {
        "model_name": result.info.model_name,
        "nq": len(joints),
        "kernel": result.info.kernel,
        "duration": summary.duration,
        "samples": len(result.t),
        "max_rms_error_deg": max(j.rms_error_deg for j in joints),
        "max_peak_error_deg": max(j.peak_error_deg for j in joints),
        "max_peak_torque": max(j.peak_torque for j in joints),
        "max_rms_torque": max(j.rms_torque for j in joints),
        "max_peak_power": max(j.peak_power for j in joints),
        "total_positive_work": math.fsum(j.positive_work for j in joints),
        "total_net_work": math.fsum(j.net_work for j in joints),
        "saturation_count": sum(j.saturated_samples for j in joints),
    }
    for j in joints:
        for name in ROLE_METRICS:
            out[f"{name}:{j.role}"] = getattr(j, name)
    out.update(summary.role_columns())
    if result.info.kp is not None and result.info.kv is not None and len(result.t) >= 3:
        rep = lyapunov_certificate(result)
        out.update(
            lyapunov_V0=rep.V0,
            lyapunov_V_end=rep.V_end,
            lyapunov_max_increase=rep.max_increase,
            lyapunov_nonincreasing=rep.nonincreasing,
            lyapunov_identity_error=rep.identity_error,
            lyapunov_certified=rep.certified,
        )
    return out
