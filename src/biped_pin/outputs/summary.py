"""The actuator-sizing summary of a run: steady gait cycles first, the transitions apart.

A gait run is rest -> transition -> N cycles -> transition -> rest
(:class:`~biped_pin.sim.result.GaitTiming`, recorded from the reference). The transitions are
artificial (the quintic fade from rest into the gait and back) and can demand more torque
than walking itself, so the headline is computed **per steady cycle** and then summarised
over the cycles: mean, sample standard deviation (ddof = 1; 0 for a single cycle), least
and largest value. The transitions get their own peaks, and the whole run (transitions
included) is kept as :attr:`Summary.joints`, the table of earlier versions. A run without
known cycles (a set point, a custom reference) is summarised over the whole run.

The metrics, their conventions and the per-window records are :mod:`biped_pin.outputs.metrics`
(re-exported here); the text tables :mod:`biped_pin.outputs._summary_text`.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

from biped_pin.outputs._metric_table import METRICS, SPEC, STATS
from biped_pin.outputs._summary_text import summary_cells, summary_text
from biped_pin.outputs.metrics import (
    CONVENTIONS,
    CYCLE_METRICS,
    TRANSITION_METRICS,
    CycleStats,
    JointSummary,
    Spread,
    window_samples,
)

if TYPE_CHECKING:
    from biped_pin.outputs.actuator_summary import MotorStats


__all__ = [
    "CONVENTIONS",
    "CYCLE_METRICS",
    "TRANSITION_METRICS",
    "CycleStats",
    "JointSummary",
    "Spread",
    "Summary",
    "role_column_names",
    "window_samples",
]


@dataclass(frozen=True)
class Summary:
    """The table an exoskeleton designer sizes actuators with.

    ``cycles``: per joint, statistics over the ``n_cycles`` steady cycles (the headline;
    empty when the run has no known cycle). ``transitions``: per joint, the windows from
    rest into the gait and back. ``joints``: per joint, the whole run. ``mass`` [kg]: the
    subject's, for the per-kg columns (None: not known). ``motor``: per joint with an
    actuator, limb and motor side and the envelope (:mod:`biped_pin.outputs.actuator_summary`).
    ``trial``: the one "cycle" is a measured trial window followed in time
    (:attr:`~biped_pin.sim.result.GaitTiming.trial`); :meth:`window_text` says so wherever the
    cycle count is shown.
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
    trial: bool = False
    notes: tuple[str, ...] = ()  # assumptions shown under the table (e.g. the environment)

    def window_text(self) -> str:
        """What the headline statistics are over, as every output states it: ``"steady
        gait, 3 cycle(s) of 1.100 s"``; for a trial followed in time ``"the measured trial
        window, 1.234 s (the gait file followed in time, not a repeated cycle)"``; ``"the
        whole run"`` when no cycle is known."""
        if not self.cycles or self.period is None:
            return "the whole run"
        if self.trial:
            return (
                f"the measured trial window, {self.period:.3f} s (the gait file followed in "
                "time, not a repeated cycle)"
            )
        return f"steady gait, {self.n_cycles} cycle(s) of {self.period:.3f} s"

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
                for s in STATS:
                    row[f"{m}_{s}"] = getattr(getattr(c, m), s) if c else math.nan
            for m in TRANSITION_METRICS:
                tr = trans.get(j.joint)
                row[f"transition_{m}"] = getattr(tr, m) if tr else math.nan
            for m in CYCLE_METRICS:
                row[f"run_{m}"] = getattr(j, m)
            mo = next((x for x in self.motor if x.joint == j.joint), None)
            if self.motor:
                for m in MOTOR_METRICS:
                    for st in STATS:
                        row[f"{m}_{st}"] = getattr(getattr(mo, m), st) if mo else math.nan
                for key, value in _envelope_columns(mo).items():
                    row[key] = value
            row["saturated_samples"] = j.saturated_samples
            if self.mass is not None:
                for m, *_, per_kg, _ in METRICS:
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
        for s in STATS:
            base = base.removesuffix(f"_{s}")
        spec = SPEC.get(base)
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
                for s in STATS:
                    out[f"cycle_{m}_{s}:{role}"] = row[f"{m}_{s}"]
            for m in TRANSITION_METRICS:
                out[f"transition_{m}:{role}"] = row[f"transition_{m}"]
            mo = motor.get(role)
            for m in MOTOR_METRICS:
                for s in STATS:
                    out[f"cycle_{m}_{s}:{role}"] = getattr(getattr(mo, m), s) if mo else math.nan
            for key, value in _envelope_columns(mo).items():
                out[f"{key}:{role}"] = value
        return out

    def to_text(self) -> str:
        """The headline table (steady cycles), the transitions, the conventions."""
        return summary_text(self)

    def table_cells(self, which: str) -> list[list[str]]:
        """A table as text cells, header row first: ``"cycles"`` (the headline), per steady
        cycle mean +- sd; ``"transitions"``; ``"run"`` (the whole run); ``"motor"`` (the
        actuators, :func:`biped_pin.outputs.actuator_summary.motor_cells`)."""
        return summary_cells(self, which)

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
        units = {m: SPEC[m][2] for m in CYCLE_METRICS}
        data = {
            "duration": self.duration,
            "status": self.status,
            "mass": self.mass,
            "n_cycles": self.n_cycles,
            "period": self.period,
            "trial": self.trial,
            "window": self.window_text(),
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
        out += [f"cycle_{m}_{s}:{role}" for m in CYCLE_METRICS for s in STATS]
        out += [f"transition_{m}:{role}" for m in TRANSITION_METRICS]
        out += [f"cycle_{m}_{s}:{role}" for m in MOTOR_METRICS for s in STATS]
        out += [f"{k}:{role}" for k in _ENVELOPE]
    return out
