"""The actuator-sizing summary computed from a run: steady gait cycles, transitions, the whole
run (the numbers behind :class:`biped_pin.outputs.summary.Summary`, which formats them)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from biped_pin.outputs.summary import (
    CYCLE_METRICS,
    CycleStats,
    JointSummary,
    Spread,
    Summary,
    window_samples,
)

if TYPE_CHECKING:
    from biped_pin.sim.result import GaitTiming, SimulationResult

__all__ = ["recorded_subject", "subject_mass", "summarize"]


def summarize(result: SimulationResult, *, mass: float | None = None) -> Summary:
    """The :class:`Summary` of ``result``; cycles from ``result.info.gait``.

    ``mass`` [kg]: the subject's (default: ``result.info``'s subject, if recorded).
    """
    t = result.t
    names = result.joint_names
    role_of = {int(d["index"]): r for r, d in result.info.roles.items()}
    roles = [role_of.get(j, "") for j in range(len(names))]
    sat = result.info.saturation_counts or (0,) * len(names)
    none = (0,) * len(names)  # saturation is counted over the whole run only
    if len(t) == 0:
        return Summary((), 0.0, result.info.status, mass=mass)
    t0, t1 = float(t[0]), float(t[-1])
    run = _rows(result, [(t0, t1)], names, roles, sat)
    timing = result.info.gait
    windows = _cycle_windows(timing, t0, t1)
    if mass is None:
        mass = subject_mass(result.info)
    from biped_pin.outputs.actuator_summary import motor_stats

    if not windows or timing is None:
        motor = motor_stats(result, [(t0, t1)])
        return Summary(run, result.duration, result.info.status, mass=mass, motor=motor)
    per_cycle = [_rows(result, [w], names, roles, none) for w in windows]
    stats = tuple(
        CycleStats(
            names[j],
            roles[j],
            *(Spread.of([getattr(c[j], m) for c in per_cycle]) for m in CYCLE_METRICS),
        )
        for j in range(len(names))
    )
    edges = [(t0, min(timing.cycle_start, t1)), (max(timing.cycle_end, t0), t1)]
    edges = [(a, b) for a, b in edges if b > a]
    trans = _rows(result, edges, names, roles, none) if edges else ()
    return Summary(
        run,
        result.duration,
        result.info.status,
        cycles=stats,
        transitions=trans,
        n_cycles=len(windows),
        period=timing.period,
        mass=mass,
        motor=motor_stats(result, windows),
        trial=timing.trial,
    )


def recorded_subject(info: Any) -> tuple[float | None, float | None]:
    """The subject's mass [kg] and height [m] a run info records (``RunInfo.subject``); None
    for what it does not record."""
    subject = getattr(info, "subject", None)

    def value(key: str) -> float | None:
        x = subject.get(key) if isinstance(subject, dict) else getattr(subject, key, None)
        return float(x) if isinstance(x, int | float) and x > 0 else None

    return value("mass"), value("height")


def subject_mass(info: Any) -> float | None:
    """The subject mass [kg] a run info records (:func:`recorded_subject`), else None."""
    return recorded_subject(info)[0]


def _cycle_windows(timing: GaitTiming | None, t0: float, t1: float) -> list[tuple[float, float]]:
    """The complete cycles [s] inside the recorded span [t0, t1]."""
    if timing is None:
        return []
    tol = 1e-9 * max(1.0, abs(t1))
    out = []
    for k in range(timing.cycles):
        a, b = timing.cycle(k)
        if a >= t0 - tol and b <= t1 + tol:
            out.append((max(a, t0), min(b, t1)))
    return out


def _rows(
    result: SimulationResult,
    windows: Sequence[tuple[float, float]],
    names: Sequence[str],
    roles: Sequence[str],
    sat: Sequence[int],
) -> tuple[JointSummary, ...]:
    """Per joint metrics over the union of ``windows`` (disjoint [s] intervals)."""
    nq = len(names)
    data = np.hstack([result.error, result.tau, result.v, result.power])
    peak = np.zeros(4 * nq)
    sq = np.zeros(2 * nq)  # integrals of e^2, tau^2
    work = np.zeros((2, nq))  # net, positive
    span = 0.0
    for a, b in windows:
        tw, xw = window_samples(result.t, data, a, b)
        if len(tw) == 0:
            continue
        peak = np.maximum(peak, np.max(np.abs(xw), axis=0))
        if len(tw) > 1:
            sq += np.trapezoid(xw[:, : 2 * nq] ** 2, tw, axis=0)
            p = xw[:, 3 * nq :]
            work += [np.trapezoid(p, tw, axis=0), np.trapezoid(np.maximum(p, 0.0), tw, axis=0)]
            span += float(tw[-1] - tw[0])
        elif span == 0.0:
            sq += xw[0, : 2 * nq] ** 2  # one sample: its own mean square
    rms = np.sqrt(sq / span) if span > 0 else np.sqrt(sq)
    deg = math.degrees(1.0)
    return tuple(
        JointSummary(
            joint=names[j],
            role=roles[j],
            rms_error_deg=deg * float(rms[j]),
            peak_error_deg=deg * float(peak[j]),
            peak_torque=float(peak[nq + j]),
            rms_torque=float(rms[nq + j]),
            peak_velocity=float(peak[2 * nq + j]),
            peak_power=float(peak[3 * nq + j]),
            net_work=float(work[0, j]),
            positive_work=float(work[1, j]),
            saturated_samples=int(sat[j]),
        )
        for j in range(nq)
    )
