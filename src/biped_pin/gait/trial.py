"""References from a user's gait file: its mean cycle through the shipped tables' fit, or the
trial followed in time; the fit's error at the file's own samples.

Trial mode (``mode="trial"``): the anatomical angles at knots every ``knot_step`` [s] across
the file (values of the not-a-knot cubic spline through the samples) are joined by one
minimum-jerk C4 quintic spline with natural ends (``biped_pin.gait.trajectory``); its pieces become
model coordinates exactly (``q = offset + sign * angle``). The legs start at rest in the
trial's first pose and end at rest in its last: a quintic from rest to the trial's
(p, v, a) at its first sample over ``transition_time`` [s], and back at its end. The
reference's one "cycle" (:class:`~biped_pin.sim.result.GaitTiming`) is the measured window, so the
summary's cycle statistics are those of the trial without the transitions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from biped_pin._checks import is_finite
from biped_pin.errors import DataFileError, TrajectoryError
from biped_pin.gait._cycle import JOINTS, Waypoints
from biped_pin.gait.files import GaitFile
from biped_pin.gait.normative import GaitReference, gait_reference
from biped_pin.gait.roles import RoleTrajectory, role_table
from biped_pin.gait.spline import QuinticSpline
from biped_pin.gait.tables import read_only
from biped_pin.gait.trajectory import QuinticSegment, concatenate

__all__ = [
    "TRIAL_TRANSITION_TIME",
    "TrialReference",
    "describe_gait_file",
    "file_fit_rms",
    "file_reference",
    "gait_file_record",
    "gait_file_rows",
    "trial_reference",
]

FloatArray = NDArray[np.float64]

TRIAL_TRANSITION_TIME = 0.3
"""Default rest transition of a trial [s]. A trial starts and ends in motion (subject01: knee
at 290 deg/s), and the quintic from rest swings further the longer it lasts: on the shipped
OpenSim subject01 trial, 0.3 s keeps every joint within the trial's own range (peak
transition acceleration 3466 deg/s^2, the trial's 7653), 0.4 s passes the knee's by 2.3 deg,
one period (1.1 s) by 35.8 deg (measured, ``docs/gait.md`` section 7)."""


@dataclass(frozen=True, eq=False)
class TrialReference(RoleTrajectory):
    """Rest, transition, the measured trial, transition, rest (module docstring).

    ``angles``: the anatomical spline of ``roles`` [rad] on the file's own clock
    (``trial_start`` .. ``trial_start + period`` [s]); the trial runs from ``cycle_start`` on
    the reference's clock. ``rest_end``: q [rad] at the end.
    """

    angles: QuinticSpline
    trial_start: float
    period: float
    transition_time: float
    knot_step: float
    rest_end: FloatArray
    cycles: int = 1
    source_file: GaitFile | None = None
    is_trial: ClassVar[bool] = True
    """Its one "cycle" is the measured window (:attr:`~biped_pin.sim.result.GaitTiming.trial`)."""

    @property
    def cycle_start(self) -> float:
        """Where the trial's first sample lies on the reference's clock [s]."""
        return self.t0 + self.transition_time

    @property
    def cycle_end(self) -> float:
        """Where the trial's last sample lies [s]."""
        return self.cycle_start + self.period


def trial_reference(
    model: Any,
    data: GaitFile,
    *,
    knot_step: float = 0.044,
    transition_time: float = 0.3,
    t0: float = 0.0,
) -> TrialReference:
    """The trial of ``data`` (mode ``"trial"``) followed in time for ``model``.

    ``knot_step`` [s]: spacing of the quintic knots (default 0.044 s: the shipped tables'
    4 % waypoints of a 1.1 s cycle); ``transition_time`` [s] of each rest transition.
    """
    from scipy.interpolate import CubicSpline

    if data.mode != "trial":
        raise TrajectoryError(f"{data.source!r} was read in mode {data.mode!r}, not 'trial'")
    for name, value in (("knot_step", knot_step), ("transition_time", transition_time)):
        if not (math.isfinite(value) and value > 0):
            raise TrajectoryError(f"{name}={value!r}: give a finite value > 0 [s]")
    names, roles = role_table(model)
    missing = [r for r, *_ in roles if r not in data.angles]
    if missing:
        raise DataFileError(f"{data.source!r} gives no angle for the model's roles {missing}")
    x = data.samples
    span = float(x[-1] - x[0])
    n = max(3, math.ceil(span / knot_step - 1e-9))
    knots = np.linspace(x[0], x[-1], n + 1)
    anat = np.column_stack([CubicSpline(x, data.angles[r])(knots) for r, *_ in roles])
    free = np.full_like(anat, np.nan)
    spline = QuinticSpline(knots, anat, free, free)
    p, v, a = spline(knots)
    nq = len(names)
    state = np.zeros((3, knots.size, nq))
    for k, (_, idx, sign, off) in enumerate(roles):
        state[0, :, idx] = off + sign * p[:, k]
        state[1, :, idx] = sign * v[:, k]
        state[2, :, idx] = sign * a[:, k]
    c0 = float(t0) + transition_time
    c1 = c0 + span
    body = QuinticSpline(knots - x[0] + c0, state[0], state[1], state[2], mode="matlab")
    z = np.zeros(nq)
    first, last = state[:, 0], state[:, -1]
    start = QuinticSegment(c0 - transition_time, c0, first[0], z, z, first[0], first[1], first[2])
    stop = QuinticSegment(c1, c1 + transition_time, last[0], last[1], last[2], last[0], z, z)
    traj = concatenate([start, body.to_piecewise(), stop], atol=1e-8)
    index = np.array([r[1] for r in roles], dtype=np.intp)
    index.flags.writeable = False
    return TrialReference(
        trajectory=traj, joint_names=names, roles=tuple(r[0] for r in roles), role_index=index,
        role_sign=read_only([r[2] for r in roles]), role_offset=read_only([r[3] for r in roles]),
        rest_q=read_only(first[0]), angles=spline, trial_start=float(x[0]), period=span,
        transition_time=float(transition_time), knot_step=float(knot_step),
        rest_end=read_only(last[0]), source_file=data,
    )  # fmt: skip


def file_reference(
    model: Any,
    data: GaitFile,
    *,
    period: float = 1.1,
    waypoints: Waypoints = 4.0,
    cycles: int = 3,
    phase_shift: float = 0.5,
    transition_time: float | None = None,
    t0: float = 0.0,
) -> GaitReference | TrialReference:
    """The reference of a gait file: cycle mode through
    :func:`biped_pin.gait.normative.gait_reference`
    (arguments as there), trial mode through :func:`trial_reference` (knots every
    ``waypoints`` % of ``period``; ``cycles`` and ``phase_shift`` unused)."""
    if data.mode == "trial":
        ttr = TRIAL_TRANSITION_TIME if transition_time is None else transition_time
        if not isinstance(waypoints, int | float) or not is_finite(waypoints):
            raise TrajectoryError(
                f"waypoints={waypoints!r}: a time-based trial takes a step [% of the period]"
            )
        step = float(waypoints) / 100.0 * period
        return trial_reference(model, data, knot_step=step, transition_time=ttr, t0=t0)
    ttr = period if transition_time is None else transition_time
    assert data.right is not None  # cycle mode always has the right leg
    ref = gait_reference(
        model, source=data.right, left_table=data.left, period=period, waypoints=waypoints,
        cycles=cycles, phase_shift=phase_shift, transition_time=ttr, t0=t0,
    )  # fmt: skip
    return replace(ref, source_file=data)


def file_fit_rms(ref: GaitReference | TrialReference, data: GaitFile) -> dict[str, float]:
    """RMS of (reference - file) [deg] per role at the file's own samples (cycle mode: every
    sample of every cycle against the fitted cycle, so between-cycle spread counts too)."""
    if isinstance(ref, TrialReference):
        t = data.samples - ref.trial_start + ref.cycle_start
        fitted = ref.anatomical(t)[0]
        return {r: _rms(fitted[:, k] - data.angles[r]) for k, r in enumerate(ref.roles)}
    pct, angles = data.cycle_samples()
    out: dict[str, float] = {}
    for role, x in angles.items():
        side, _, joint = role.partition("_")
        spline = ref.left_cycle if side == "left" else ref.cycle
        if spline is None:
            continue
        y = spline(pct / 100.0 * ref.period, 0)[0][:, JOINTS.index(joint)]
        out[role] = _rms(y - x)
    return out


def _rms(err: FloatArray) -> float:
    return float(np.degrees(np.sqrt(np.mean(err**2))))


def gait_file_record(ref: GaitReference | TrialReference) -> dict[str, Any] | None:
    """What a run records of its gait file (``RunInfo.extra["gait_file"]``): file, hash,
    mode, columns, units, cycles, periods, the fit RMS per role at the file's samples [deg];
    None for a reference not built from a file."""
    data = ref.source_file
    if data is None:
        return None
    record: dict[str, Any] = {
        "file": data.source,
        "sha256": data.sha256,
        "mode": data.mode,
        "columns": dict(data.columns),
        "units": "deg" if data.in_degrees else "rad",
        "first_column": data.index_name,
        "cycles_in_file": [list(b) for b in data.cycle_bounds],
        "period_file_s": data.period_file,
        "period_run_s": ref.period,
        "left_leg": "measured" if data.left is not None or data.mode == "trial"
        else f"right leg delayed {getattr(ref, 'phase_shift', 0.5):g} cycle",
        "fit_rms_deg": file_fit_rms(ref, data),
        "unused_columns": list(data.unused),
        # the biped's base (the pelvis) is fixed: a pelvis motion in the file is not applied
        "pelvis_motion_in_file": any(c.startswith("pelvis_") for c in data.unused),
    }  # fmt: skip
    return record


def _timing(record: dict[str, Any]) -> str:
    """How the run used the file's time: a trial's window, or the mean cycle and periods."""
    measured = record["period_file_s"]
    if record["mode"] == "trial":
        return (f"followed in time, {measured:.3f} s (the summary's one 'cycle' is this "
                "measured trial window)")  # fmt: skip
    n = len(record["cycles_in_file"])
    return (
        f"mean of {n} cycle(s)"
        + (f", measured period {measured:.3f} s" if measured is not None else "")
        + f", run at period {record['period_run_s']:g} s; left leg {record['left_leg']}"
    )


def describe_gait_file(record: dict[str, Any]) -> str:
    """Two lines for the terminal: the file, its timing and the fit RMS per role [deg]."""
    rms = ", ".join(f"{r.replace('_', ' ')} {v:.3f}" for r, v in record["fit_rms_deg"].items())
    timing = _timing(record)
    pelvis = ""
    if record.get("pelvis_motion_in_file"):
        pelvis = "; pelvis fixed, the file's pelvis motion not applied"
    return (
        f"gait file {record['file']} ({record['units']}): {timing}{pelvis}\n"
        f"fit RMS at the file's samples [deg]: {rms}"
    )


def gait_file_rows(record: dict[str, Any]) -> list[tuple[str, str]]:
    """The gait file's record (:func:`gait_file_record`) as (name, text) rows of a run
    information table: file and SHA-256, the column read for each role, mode and periods
    [s], the fit RMS per role [deg], what the file holds that the run does not use."""
    cols = ", ".join(f"{r.replace('_', ' ')} <- {c}" for r, c in record["columns"].items())
    first = record["first_column"]
    rms = ", ".join(f"{r.replace('_', ' ')} {v:.3f} deg" for r, v in record["fit_rms_deg"].items())
    unused = ", ".join(record["unused_columns"]) or "none"
    if record.get("pelvis_motion_in_file"):
        unused += " (pelvis fixed: the file's pelvis motion is not applied)"
    return [
        ("gait file", f"{record['file']} (SHA-256 {record['sha256']})"),
        ("gait file columns", f"{first} [{'s' if first == 'time' else '%'}]; "
         f"angles [{record['units']}]: {cols}"),
        ("gait file timing", f"mode {record['mode']}: {_timing(record)}"),
        ("gait file fit RMS", f"at the file's samples: {rms}"),
        ("gait file columns not used", unused),
    ]  # fmt: skip
