"""The metrics of the actuator-sizing summary and the records they fill: one window of one
joint (:class:`JointSummary`), a metric over the steady cycles (:class:`Spread`,
:class:`CycleStats`), and the samples of a window (:func:`window_samples`).

Each window's metrics are exact for the piecewise-linear interpolant of the samples: the
window's ends are interpolated when they fall between samples, integrals are trapezoidal.

Signs and units (:data:`CONVENTIONS`): peaks and RMS values are magnitudes; work is
``integral(tau * v) dt`` [J], positive when the actuator delivers energy to the limb, which is
the same in model and anatomical coordinates; N m/kg and W/kg divide by the subject's mass.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from biped_pin.outputs._metric_table import METRICS

__all__ = [
    "CONVENTIONS",
    "CYCLE_METRICS",
    "TRANSITION_METRICS",
    "CycleStats",
    "JointSummary",
    "Spread",
    "window_samples",
]

CONVENTIONS = (
    "angles anatomical, flexion + (ankle: dorsiflexion +) [deg]; joint moments anatomical, "
    "extensor + (ankle: plantarflexor +) as gait labs report them [N m]; peak and RMS values "
    "are magnitudes; work = integral of tau * v [J], + when the actuator delivers energy"
)
"""The sign convention every table and figure of a run states."""

CYCLE_METRICS: tuple[str, ...] = tuple(m[0] for m in METRICS)
"""Metrics computed per steady cycle and summarised over the cycles (:class:`CycleStats`)."""
TRANSITION_METRICS: tuple[str, ...] = ("peak_torque", "peak_power", "peak_error_deg")
"""Peaks reported for the transitions from rest and back."""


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
