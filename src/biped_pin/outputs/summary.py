"""The actuator-sizing summary of a run: steady gait cycles first, the transitions apart.

A gait run is rest -> transition -> N cycles -> transition -> rest
(:class:`~biped_pin.sim.result.GaitTiming`, recorded from the reference). The transitions are
artificial (the quintic fade from rest into the gait and back) and can demand more torque
than walking itself, so the headline is computed **per steady cycle** and then summarised
over the cycles: mean, sample standard deviation (ddof = 1; 0 for a single cycle), least
and largest value. The transitions get their own peaks, and the whole run (transitions
included) is kept as :attr:`Summary.joints`, the table of earlier versions. A run without
known cycles (a set point, a custom reference) is summarised over the whole run.

Each window's metrics are exact for the piecewise-linear interpolant of the samples: the
window's ends are interpolated when they fall between samples, integrals are trapezoidal.

Signs and units (:data:`CONVENTIONS`): peaks and RMS values are magnitudes; work is
``integral(tau * v) dt`` [J], positive when the actuator delivers energy to the limb, which is
the same in model and anatomical coordinates; N m/kg and W/kg divide by the subject's mass.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from biped_pin.errors import ConfigError

if TYPE_CHECKING:
    from biped_pin.outputs.actuator_summary import MotorStats
    from biped_pin.sim.result import GaitTiming, SimulationResult

__all__ = [
    "CONVENTIONS",
    "CYCLE_METRICS",
    "TRANSITION_METRICS",
    "CycleStats",
    "JointSummary",
    "Spread",
    "Summary",
    "recorded_subject",
    "role_column_names",
    "subject_mass",
    "summarize",
    "window_samples",
]

CONVENTIONS = (
    "angles anatomical, flexion + (ankle: dorsiflexion +) [deg]; joint moments anatomical, "
    "extensor + (ankle: plantarflexor +) as gait labs report them [N m]; peak and RMS values "
    "are magnitudes; work = integral of tau * v [J], + when the actuator delivers energy"
)
"""The sign convention every table and figure of a run states."""

# name, short label, unit, unit per kg of subject mass (None: not scaled), format
_METRICS: tuple[tuple[str, str, str, str | None, str], ...] = (
    ("rms_error_deg", "RMS err", "deg", None, "{:.3f}"),
    ("peak_error_deg", "peak err", "deg", None, "{:.3f}"),
    ("peak_torque", "peak tau", "N m", "N m/kg", "{:.2f}"),
    ("rms_torque", "RMS tau", "N m", "N m/kg", "{:.2f}"),
    ("peak_velocity", "peak vel", "rad/s", None, "{:.2f}"),
    ("peak_power", "peak P", "W", "W/kg", "{:.2f}"),
    ("net_work", "net W", "J", "J/kg", "{:.2f}"),
    ("positive_work", "pos W", "J", "J/kg", "{:.2f}"),
)
CYCLE_METRICS: tuple[str, ...] = tuple(m[0] for m in _METRICS)
"""Metrics computed per steady cycle and summarised over the cycles (:class:`CycleStats`)."""
TRANSITION_METRICS: tuple[str, ...] = ("peak_torque", "peak_power", "peak_error_deg")
"""Peaks reported for the transitions from rest and back."""
_SPEC = {m[0]: m for m in _METRICS}
_STATS = ("mean", "sd", "max")  # the columns of the tables and of a sweep's row


@dataclass(frozen=True)
class JointSummary:
    """Tracking and actuator figures of one joint over one window (a cycle, the
    transitions or the whole run): errors [deg], torques [N m] (magnitudes), velocity
    [rad/s], power [W], work [J], saturated samples (counted over the whole run only: 0
    in a cycle or transition row)."""

    joint: str
    role: str
    rms_error_deg: float
    peak_error_deg: float
    peak_torque: float
    rms_torque: float
    peak_velocity: float
    peak_power: float
    net_work: float
    positive_work: float
    saturated_samples: int


@dataclass(frozen=True)
class Spread:
    """A metric over the steady cycles: mean, sample standard deviation, min, max."""

    mean: float
    sd: float
    min: float
    max: float

    @classmethod
    def of(cls, values: Sequence[float]) -> Spread:
        x = np.asarray(values, dtype=float)
        sd = float(np.std(x, ddof=1)) if len(x) > 1 else 0.0
        return cls(float(np.mean(x)), sd, float(np.min(x)), float(np.max(x)))


@dataclass(frozen=True)
class CycleStats:
    """One joint over the steady cycles: each :data:`CYCLE_METRICS` entry as a Spread."""

    joint: str
    role: str
    rms_error_deg: Spread
    peak_error_deg: Spread
    peak_torque: Spread
    rms_torque: Spread
    peak_velocity: Spread
    peak_power: Spread
    net_work: Spread
    positive_work: Spread


@dataclass(frozen=True)
class Summary:
    """The table an exoskeleton designer sizes actuators with.

    ``cycles``: per joint, statistics over the ``n_cycles`` steady cycles (the headline;
    empty when the run has no known cycle). ``transitions``: per joint, the windows from
    rest into the gait and back. ``joints``: per joint, the whole run. ``mass`` [kg]: the
    subject's, for the per-kg columns (None: not known). ``motor``: per joint with an
    actuator, limb and motor side and the envelope (:mod:`biped_pin.outputs.actuator_summary`).
    """

    joints: tuple[JointSummary, ...]
    duration: float
    status: str
    cycles: tuple[CycleStats, ...] = ()
    transitions: tuple[JointSummary, ...] = ()
    n_cycles: int = 0
    period: float | None = None
    mass: float | None = None
    motor: tuple[MotorStats, ...] = ()
    notes: tuple[str, ...] = ()  # assumptions shown under the table (e.g. the environment)

    def as_rows(self) -> list[dict[str, Any]]:
        """One flat row per joint, headline first: ``<metric>_<mean|sd|max>`` over the
        steady cycles, ``transition_<metric>``, ``run_<metric>`` (whole run) and, with a
        mass, ``<metric>_mean_per_kg``; with an actuator, the
        :data:`~biped_pin.outputs.actuator_summary.MOTOR_METRICS` and ``envelope_*`` counts; see
        :meth:`units`."""
        from biped_pin.outputs.actuator_summary import MOTOR_METRICS

        trans = {j.joint: j for j in self.transitions}
        cyc = {c.joint: c for c in self.cycles}
        rows = []
        for j in self.joints:
            row: dict[str, Any] = {"joint": j.joint, "role": j.role}
            c = cyc.get(j.joint)
            for m in CYCLE_METRICS:
                for s in _STATS:
                    row[f"{m}_{s}"] = getattr(getattr(c, m), s) if c else math.nan
            for m in TRANSITION_METRICS:
                tr = trans.get(j.joint)
                row[f"transition_{m}"] = getattr(tr, m) if tr else math.nan
            for m in CYCLE_METRICS:
                row[f"run_{m}"] = getattr(j, m)
            mo = next((x for x in self.motor if x.joint == j.joint), None)
            if self.motor:
                for m in MOTOR_METRICS:
                    for st in _STATS:
                        row[f"{m}_{st}"] = getattr(getattr(mo, m), st) if mo else math.nan
                for key, value in _envelope_columns(mo).items():
                    row[key] = value
            row["saturated_samples"] = j.saturated_samples
            if self.mass is not None:
                for m, *_, per_kg, _ in _METRICS:
                    if per_kg is not None:
                        row[f"{m}_mean_per_kg"] = row[f"{m}_mean"] / self.mass
            rows.append(row)
        return rows

    @staticmethod
    def units(key: str) -> str:
        """Unit of an :meth:`as_rows` column ('' for names and counts)."""
        base = key.removeprefix("transition_").removeprefix("run_")
        per_kg = base.endswith("_per_kg")
        base = base.removesuffix("_per_kg")
        for s in _STATS:
            base = base.removesuffix(f"_{s}")
        spec = _SPEC.get(base)
        if spec is None:
            from biped_pin.outputs.actuator_summary import MOTOR_UNITS

            return MOTOR_UNITS.get(base, "-" if base == "envelope_fraction" else "")
        return str(spec[3] if per_kg else spec[2])

    def role_columns(self) -> dict[str, float]:
        """Per-role columns of a sweep's table: ``cycle_<metric>_<mean|sd|max>:<role>``
        (motor metrics too: NaN without an actuator), ``transition_<metric>:<role>`` and
        ``envelope_<count>:<role>`` (see :func:`role_column_names`)."""
        from biped_pin.outputs.actuator_summary import MOTOR_METRICS

        out: dict[str, float] = {}
        motor = {m.role: m for m in self.motor}
        for row in self.as_rows():
            role = row["role"]
            if not role:
                continue
            for m in CYCLE_METRICS:
                for s in _STATS:
                    out[f"cycle_{m}_{s}:{role}"] = row[f"{m}_{s}"]
            for m in TRANSITION_METRICS:
                out[f"transition_{m}:{role}"] = row[f"transition_{m}"]
            mo = motor.get(role)
            for m in MOTOR_METRICS:
                for s in _STATS:
                    out[f"cycle_{m}_{s}:{role}"] = getattr(getattr(mo, m), s) if mo else math.nan
            for key, value in _envelope_columns(mo).items():
                out[f"{key}:{role}"] = value
        return out

    def to_text(self) -> str:
        """The headline table (steady cycles), the transitions, the conventions."""
        parts = []
        if self.cycles:
            parts.append(
                f"steady gait, {self.n_cycles} cycle(s) of {self.period:.3f} s: per cycle, "
                "mean +- sd over the cycles (max: the largest cycle)"
            )
            parts.append(_table(self.table_cells("cycles")))
            parts.append("transitions from rest into the gait and back (not in the table above):")
            parts.append(_table(self.table_cells("transitions")))
        else:
            parts.append("no gait cycles recorded: statistics over the whole run")
            parts.append(_table(self.table_cells("run")))
        if self.motor:
            from biped_pin.outputs.actuator_summary import motor_text

            parts.append(
                "actuators (limb tau = tau - J N^2 qdd; motor tau = tau / (N eta), tau eta / N "
                "when driven back; motor speed N v), per cycle:"
            )
            from biped_pin.outputs.actuator_summary import motor_cells

            parts.append(_table(motor_cells(self.motor, "limb")))
            parts.append(_table(motor_cells(self.motor, "motor")))
            parts.append(motor_text(self.motor))
        parts.append(f"signs: {CONVENTIONS}")
        mass = f", subject {self.mass:g} kg" if self.mass is not None else ""
        parts.append(f"duration {self.duration:.3f} s, status {self.status}{mass}")
        parts += [f"note: {n}" for n in self.notes]
        return "\n".join(parts)

    def table_cells(self, which: str) -> list[list[str]]:
        """A table as text cells, header row first: ``"cycles"`` (the headline), per steady
        cycle mean +- sd; ``"transitions"``; ``"run"`` (the whole run); ``"motor"`` (the
        actuators, :func:`biped_pin.outputs.actuator_summary.motor_cells`)."""
        cells = {
            "cycles": self._cycle_cells,
            "transitions": self._transition_cells,
            "run": self._run_cells,
            "motor": self._motor_cells,
        }
        if which not in cells:
            raise ConfigError(f"table {which!r}: choose one of {list(cells)}")
        return cells[which]()

    def _cycle_cells(self) -> list[list[str]]:
        head = ["joint"]
        for m, label, unit, per_kg, _ in _METRICS:
            head.append(f"{label} [{unit}]")
            if m == "peak_torque":
                head.append("max [N m]")
            if per_kg is not None and self.mass is not None and m in ("peak_torque", "peak_power"):
                head.append(f"{label} [{per_kg}]")
        rows = [head]
        for c in self.cycles:
            row = [c.joint]
            for m, _, _, per_kg, fmt in _METRICS:
                s = getattr(c, m)
                row.append(f"{fmt.format(s.mean)} +- {fmt.format(s.sd)}")
                if m == "peak_torque":
                    row.append(fmt.format(s.max))
                if (
                    per_kg is not None
                    and self.mass is not None
                    and m
                    in (
                        "peak_torque",
                        "peak_power",
                    )
                ):
                    row.append(f"{s.mean / self.mass:.3f}")
            rows.append(row)
        return rows

    def _motor_cells(self) -> list[list[str]]:
        from biped_pin.outputs.actuator_summary import motor_cells

        return motor_cells(self.motor)

    def _transition_cells(self) -> list[list[str]]:
        head = ["joint"] + [f"{_SPEC[m][1]} [{_SPEC[m][2]}]" for m in TRANSITION_METRICS]
        head.append("whole run peak tau [N m]")
        run = {j.joint: j for j in self.joints}
        rows = [head]
        for t in self.transitions:
            row = [t.joint] + [_SPEC[m][4].format(getattr(t, m)) for m in TRANSITION_METRICS]
            rows.append([*row, f"{run[t.joint].peak_torque:.2f}"])
        return rows

    def _run_cells(self) -> list[list[str]]:
        head = ["joint"] + [f"{label} [{unit}]" for _, label, unit, _, _ in _METRICS] + ["sat"]
        rows = [head]
        for j in self.joints:
            vals = [fmt.format(getattr(j, m)) for m, *_, fmt in _METRICS]
            rows.append([j.joint, *vals, str(j.saturated_samples)])
        return rows

    def to_csv(self) -> str:
        """:meth:`as_rows` as CSV; each header carries its unit, e.g. ``peak_torque_mean [N m]``."""
        rows = self.as_rows()
        keys = list(rows[0]) if rows else ["joint", "role"]
        head = [f"{k} [{u}]" if (u := self.units(k)) else k for k in keys]
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(head)
        writer.writerows([[r[k] for k in keys] for r in rows])
        return buf.getvalue()

    def to_json(self) -> str:
        """Steady cycles, transitions, whole run (``joints``), units and conventions."""
        units = {m: _SPEC[m][2] for m in CYCLE_METRICS}
        data = {
            "duration": self.duration,
            "status": self.status,
            "mass": self.mass,
            "n_cycles": self.n_cycles,
            "period": self.period,
            "conventions": CONVENTIONS,
            "units": units,
            "steady_cycles": [asdict(c) for c in self.cycles],
            "transitions": [asdict(t) for t in self.transitions],
            "joints": [asdict(j) for j in self.joints],
            "motor": [asdict(m) for m in self.motor],
            "notes": list(self.notes),
        }
        return json.dumps(data, indent=2)


_ENVELOPE = ("envelope_samples", "envelope_fraction", "envelope_run_samples")


def _envelope_columns(mo: MotorStats | None) -> dict[str, float]:
    """Samples outside the motor envelope: steady cycles (count, fraction of time [-]) and
    whole run (count); NaN without an actuator or without limits."""
    if mo is None or not mo.limited:
        return dict.fromkeys(_ENVELOPE, math.nan)
    e = mo.envelope
    return dict(zip(_ENVELOPE, (e.either, e.fraction, mo.envelope_run.either), strict=True))


def role_column_names(roles: Sequence[str]) -> list[str]:
    """Names of :meth:`Summary.role_columns` for ``roles``, in order (the sweep schema)."""
    from biped_pin.outputs.actuator_summary import MOTOR_METRICS

    out = []
    for role in roles:
        out += [f"cycle_{m}_{s}:{role}" for m in CYCLE_METRICS for s in _STATS]
        out += [f"transition_{m}:{role}" for m in TRANSITION_METRICS]
        out += [f"cycle_{m}_{s}:{role}" for m in MOTOR_METRICS for s in _STATS]
        out += [f"{k}:{role}" for k in _ENVELOPE]
    return out


def _table(cells: list[list[str]]) -> str:
    widths = [max(len(r[i]) for r in cells) for i in range(len(cells[0]))]
    return "\n".join("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in cells)


# -- computation -------------------------------------------------------------------------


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


def window_samples(
    t: np.ndarray, x: np.ndarray, a: float, b: float
) -> tuple[np.ndarray, np.ndarray]:
    """Samples of x (N, n) at times ``t`` [s] in [a, b], with linearly interpolated end
    points added when a or b falls between samples."""
    i0 = int(np.searchsorted(t, a, side="left"))
    i1 = int(np.searchsorted(t, b, side="right"))
    tw, xw = t[i0:i1], x[i0:i1]
    head, tail = (i0 == len(t) or t[i0] > a), (i1 == 0 or t[i1 - 1] < b)
    if head or tail:
        ends = [np.array([np.interp(c, t, x[:, k]) for k in range(x.shape[1])]) for c in (a, b)]
        if head:
            tw, xw = np.concatenate([[a], tw]), np.vstack([ends[0], xw])
        if tail:
            tw, xw = np.concatenate([tw, [b]]), np.vstack([xw, ends[1]])
    return tw, xw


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
