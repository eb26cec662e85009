"""The checks of a gait's times: a period or transition [s] the quintic pieces represent well."""

from __future__ import annotations

import math
from typing import Any

from biped_pin.errors import TrajectoryError

__all__ = ["TIME_RANGE", "duration", "number", "positive_time"]

TIME_RANGE = (1e-3, 1e4)
"""[s] periods and transitions the quintic pieces represent well."""


def number(value: Any) -> float:
    """``float(value)``, NaN for anything that is not a real number."""
    if isinstance(value, bool):
        return math.nan
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        return math.nan


def positive_time(name: str, value: Any) -> float:
    """``value`` [s] as a float; :class:`TrajectoryError` naming it unless finite and > 0."""
    x = number(value)
    if not (math.isfinite(x) and x > 0.0):
        raise TrajectoryError(f"{name}={value!r}: give a finite value > 0 [s]")
    return x


def duration(name: str, value: Any) -> float:
    """``value`` [s] as a float; :class:`TrajectoryError` unless in :data:`TIME_RANGE`."""
    x = positive_time(name, value)
    lo, hi = TIME_RANGE
    if not lo <= x <= hi:
        raise TrajectoryError(f"{name}={value!r}: give a value in [{lo:g}, {hi:g}] s")
    return x
