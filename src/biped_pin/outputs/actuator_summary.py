"""The actuator part of a run's summary: limb and motor side per steady cycle, the envelope.

For every joint with a recorded actuator (``RunInfo.actuator``, by role), each steady gait
cycle gives (:meth:`biped_pin.model.actuator.Actuator.motor_side`; N the gear ratio, eta its
efficiency, J the rotor inertia):

- limb side, the torque the limb receives tau_l = tau - J N^2 qdd [N m]: its peak and RMS,
  the peak joint speed |v| [rad/s] and the peak limb power |tau_l v| [W];
- motor side, tau_m = tau / (N eta) while the joint drives (tau v >= 0), tau eta / N while the
  limb drives the motor back [N m]: its peak and its RMS, the **thermal** torque (copper losses
  grow with the current squared, so a motor's continuous rating is compared with the RMS
  over a duty cycle), the peak motor speed |N v| [rad/s], the peak shaft power
  |tau_m N v| [W] and the shaft work over the cycle, net and positive [J] (the energy the
  drive draws from its supply before the motor's own losses).

Peaks are magnitudes; RMS values and works are exact for the piecewise-linear interpolant of
the samples (trapezoidal integrals), as in :mod:`biped_pin.outputs.summary`.

**Envelope.** With a motor-side ``torque_limit`` and/or ``speed_limit`` the drive's operating
region is the rectangle |tau_m| <= torque_limit, |N v| <= speed_limit (a current limit and a
maximum speed). Every recorded sample outside it is flagged, by limit, over the steady cycles
(the headline) and over the whole run (transitions from and back to rest included); the
fraction of time is the fraction of samples, the samples being evenly spaced in time
(``simulation.dt`` x ``record_every``). A limit is reported, never enforced: the simulated
torques are the ones the gait needs. Not modelled: the voltage line of a DC motor's peak
envelope (torque falling with speed towards the no-load speed), and a continuous (RMS)
rating apart from the peak limit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from biped_pin.errors import ConfigError
from biped_pin.model.actuator import Actuator
from biped_pin.outputs.summary import Spread, window_samples

if TYPE_CHECKING:
    from biped_pin.sim.result import SimulationResult

__all__ = [
    "MOTOR_METRICS",
    "MOTOR_UNITS",
    "EnvelopeCount",
    "MotorStats",
    "motor_cells",
    "motor_stats",
    "motor_text",
    "worst_joint",
]

# name, table label, unit, format; the order of the motor table
_SPEC: tuple[tuple[str, str, str, str], ...] = (
    ("peak_limb_torque", "peak limb tau", "N m", "{:.2f}"),
    ("rms_limb_torque", "RMS limb tau", "N m", "{:.2f}"),
    ("peak_limb_speed", "peak limb speed", "rad/s", "{:.2f}"),
    ("peak_limb_power", "peak limb P", "W", "{:.1f}"),
    ("peak_motor_torque", "peak motor tau", "N m", "{:.3f}"),
    ("rms_motor_torque", "RMS motor tau", "N m", "{:.3f}"),
    ("peak_motor_speed", "peak motor speed", "rad/s", "{:.0f}"),
    ("peak_motor_power", "peak motor P", "W", "{:.1f}"),
    ("motor_net_work", "motor net W", "J", "{:.2f}"),
    ("motor_positive_work", "motor pos W", "J", "{:.2f}"),
)
MOTOR_METRICS: tuple[str, ...] = tuple(s[0] for s in _SPEC)
"""Per steady cycle, for joints with an actuator (module docstring), summarised over the
cycles as :class:`~biped_pin.outputs.summary.Spread`."""
MOTOR_UNITS: dict[str, str] = {s[0]: s[2] for s in _SPEC}
"""Unit of each :data:`MOTOR_METRICS` entry."""
_PEAKS = 6  # columns of the sampled matrix whose peak is taken (the others are integrated)


@dataclass(frozen=True)
class EnvelopeCount:
    """Samples outside the motor's envelope in one span: over the torque limit, over the speed
    limit, over either; of ``samples`` in the span; ``fraction`` = either / samples [-] (the
    fraction of time); ``worst_torque`` / ``worst_speed``: the largest |value| / limit [-]
    (NaN without that limit)."""

    torque: int
    speed: int
    either: int
    samples: int
    fraction: float
    worst_torque: float
    worst_speed: float


@dataclass(frozen=True)
class MotorStats:
    """One joint's actuator: each :data:`MOTOR_METRICS` entry over the steady cycles (the
    whole run when none is known), the actuator (gear, rotor, limits) and the samples outside
    its envelope over the steady cycles (``envelope``) and the whole run (``envelope_run``)."""

    joint: str
    role: str
    actuator: dict[str, float]
    peak_limb_torque: Spread
    rms_limb_torque: Spread
    peak_limb_speed: Spread
    peak_limb_power: Spread
    peak_motor_torque: Spread
    rms_motor_torque: Spread
    peak_motor_speed: Spread
    peak_motor_power: Spread
    motor_net_work: Spread
    motor_positive_work: Spread
    envelope: EnvelopeCount
    envelope_run: EnvelopeCount

    @property
    def limited(self) -> bool:
        """True when the actuator has a torque or a speed limit (an envelope to check)."""
        a = self.actuator
        return a.get("torque_limit") is not None or a.get("speed_limit") is not None


def _count(
    t: np.ndarray, tf: np.ndarray | None, sf: np.ndarray | None, span: tuple[float, float]
) -> EnvelopeCount:
    """Samples with t in the closed ``span`` [s] whose fractions of the limits exceed 1."""
    inside = (t >= span[0]) & (t <= span[1])
    n = int(inside.sum())
    over_t = np.zeros(n, bool) if tf is None else tf[inside] > 1.0
    over_s = np.zeros(n, bool) if sf is None else sf[inside] > 1.0
    either = int(np.count_nonzero(over_t | over_s))

    def worst(f: np.ndarray | None) -> float:
        return math.nan if f is None or n == 0 else float(np.max(f[inside]))

    return EnvelopeCount(
        int(over_t.sum()),
        int(over_s.sum()),
        either,
        n,
        either / n if n else 0.0,
        worst(tf),
        worst(sf),
    )


def motor_stats(
    result: SimulationResult, windows: Sequence[tuple[float, float]]
) -> tuple[MotorStats, ...]:
    """:class:`MotorStats` of every joint with a recorded actuator, per window of
    ``windows`` (the steady cycles [s], or the whole run), envelope counts on their union's
    span and on the whole run."""
    table = getattr(result.info, "actuator", None) or {}
    t = result.t
    if len(t) == 0 or not windows:
        return ()
    span = (min(a for a, _ in windows), max(b for _, b in windows))
    out = []
    for role, spec in table.items():
        if role not in result.info.roles:
            continue
        j = int(result.info.roles[role]["index"])
        v = result.v[:, j]
        side = Actuator.from_dict(spec).motor_side(result.tau[:, j], v, result.a[:, j])
        motor_power = side.motor_torque * side.motor_speed
        x = np.stack(
            [
                side.limb_torque,
                v,
                side.limb_torque * v,
                side.motor_torque,
                side.motor_speed,
                motor_power,
            ],
            axis=1,
        )
        per: list[list[float]] = []
        for a, b in windows:
            tw, xw = window_samples(t, x, a, b)
            peak = np.max(np.abs(xw), axis=0)
            length = float(tw[-1] - tw[0]) if len(tw) > 1 else 0.0
            if length > 0:
                ms = np.trapezoid(xw[:, [0, 3]] ** 2, tw, axis=0) / length
                work = np.trapezoid(xw[:, 5], tw)
                pos = np.trapezoid(np.maximum(xw[:, 5], 0.0), tw)
            else:
                ms, work, pos = xw[0, [0, 3]] ** 2, 0.0, 0.0
            rms = np.sqrt(ms)
            per.append(
                [peak[0], rms[0], peak[1], peak[2], peak[3], rms[1], peak[4], peak[5], work, pos]
            )
        tf, sf = side.torque_fraction, side.speed_fraction
        spreads = {m: Spread.of([float(p[k]) for p in per]) for k, m in enumerate(MOTOR_METRICS)}
        out.append(
            MotorStats(
                joint=result.joint_names[j],
                role=role,
                actuator=dict(spec),
                envelope=_count(t, tf, sf, span),
                envelope_run=_count(t, tf, sf, (float(t[0]), float(t[-1]))),
                **spreads,
            )
        )
    return tuple(out)


def worst_joint(motor: Sequence[MotorStats]) -> MotorStats | None:
    """The limited joint with the largest fraction of steady-cycle samples outside its
    envelope (ties: the larger excess over a limit); None when no joint is outside."""
    flagged = [m for m in motor if m.limited and m.envelope_run.either > 0]
    if not flagged:
        return None

    def excess(m: MotorStats) -> float:
        e = m.envelope
        return max((x for x in (e.worst_torque, e.worst_speed) if not math.isnan(x)), default=0.0)

    return max(flagged, key=lambda m: (m.envelope.fraction, m.envelope_run.fraction, excess(m)))


def _fmt_limit(value: Any) -> str:
    return "-" if value is None else f"{value:g}"


_PARTS = ("all", "limb", "motor")


def motor_cells(motor: Sequence[MotorStats], part: str = "all") -> list[list[str]]:
    """The actuator table as text cells (header first), each :data:`MOTOR_METRICS` entry as
    mean +- sd over the cycles. ``part``: ``"all"``; ``"limb"``: gear, rotor and the limb
    side; ``"motor"``: the limits, the motor side and the samples outside the envelope (the
    two halves of a table too wide for a terminal)."""
    if part not in _PARTS:
        raise ConfigError(f"motor table part {part!r}: choose one of {list(_PARTS)}")
    limb = part in ("all", "limb")
    shaft = part in ("all", "motor")
    spec = [s for s in _SPEC if (limb and "limb" in s[0]) or (shaft and "limb" not in s[0])]
    head = ["joint"]
    head += ["gear N [-]", "rotor J [kg m^2]"] if limb else []
    head += ["limit tau [N m]", "limit speed [rad/s]"] if shaft else []
    head += [f"{label} [{unit}]" for _, label, unit, _ in spec]
    head += ["outside envelope [samples, % of cycles]"] if shaft else []
    rows = [head]
    for m in motor:
        a = m.actuator
        row = [m.joint]
        row += [f"{a['gear_ratio']:g}", f"{a['rotor_inertia']:g}"] if limb else []
        if shaft:
            row += [_fmt_limit(a.get("torque_limit")), _fmt_limit(a.get("speed_limit"))]
        for name, _, _, fmt in spec:
            sp = getattr(m, name)
            row.append(f"{fmt.format(sp.mean)} +- {fmt.format(sp.sd)}")
        if shaft:
            e = m.envelope
            row.append(f"{e.either} ({100 * e.fraction:.1f} %)" if m.limited else "no limit")
        rows.append(row)
    return rows


def motor_text(motor: Sequence[MotorStats]) -> str:
    """The envelope verdict in one or two lines (CLI summary, report)."""
    limited = [m for m in motor if m.limited]
    if not limited:
        return "motor envelope: no torque or speed limit given, not checked"
    worst = worst_joint(limited)
    if worst is None:
        return (
            "motor envelope: every sample inside |motor tau| <= torque_limit, "
            "|motor speed| <= speed_limit"
        )
    e, r = worst.envelope, worst.envelope_run
    joints = sum(1 for m in limited if m.envelope_run.either)
    ratios = [
        f"{name} up to {x:.2f} x its limit"
        for name, x in (("torque", e.worst_torque), ("speed", e.worst_speed))
        if not math.isnan(x) and x > 1.0
    ]
    return (
        f"motor envelope: {joints} joint(s) outside; worst {worst.joint}: {e.either} of "
        f"{e.samples} steady-cycle samples ({100 * e.fraction:.1f} % of the time; torque "
        f"{e.torque}, speed {e.speed}), {r.either} in the whole run"
        + (f"; {', '.join(ratios)}" if ratios else "")
    )
