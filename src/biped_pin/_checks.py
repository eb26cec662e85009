"""The one check of a number (finite; > 0; >= 0): simulate, simulate_batch, the run TOML,
:mod:`biped_pin.environment`."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from biped_pin.errors import BipedError, ConfigError

__all__ = ["finite", "is_finite", "non_negative", "positive"]


def _number(name: str, value: Any, error: type[BipedError]) -> float:
    """``value`` as a float; ``error`` naming it unless a number (a bool, a string is not;
    an int too large for a float becomes inf)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise error(f"{name} = {value!r} must be a number")
    try:
        return float(value)
    except OverflowError:
        return math.inf


def is_finite(value: Any) -> bool:
    """True for a finite real number (not a bool; an int too large for a float is not)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def positive(name: str, value: Any, error: type[BipedError] = ConfigError) -> float:
    """``value`` as a float; ``error`` (default :class:`ConfigError`) naming it unless a
    finite number > 0."""
    x = _number(name, value, error)
    if not math.isfinite(x) or x <= 0:
        raise error(f"{name} = {value!r} must be finite and > 0")
    return x


def non_negative(name: str, value: Any, error: type[BipedError] = ConfigError) -> float:
    """``value`` as a float; ``error`` naming it unless a finite number >= 0."""
    x = _number(name, value, error)
    if not math.isfinite(x) or x < 0:
        raise error(f"{name} = {value!r} must be finite and >= 0")
    return x


def finite(name: str, value: Any, error: type[BipedError] = ConfigError) -> float:
    """``value`` as a float; ``error`` naming it unless a finite number."""
    x = _number(name, value, error)
    if not math.isfinite(x):
        raise error(f"{name} = {value!r} must be finite")
    return x
