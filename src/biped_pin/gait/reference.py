"""Desired motions: the protocol the simulator reads, and the constant set point.

A reference is callable as ``ref(t) -> (q_des, v_des, a_des)`` with t [s] a scalar (arrays
of shape (nq,): [rad], [rad/s], [rad/s^2]) or an array of N times (arrays (N, nq)); it may
have a ``duration`` [s]. Quintic splines and gait references
(:mod:`biped_pin.gait.trajectory`, :mod:`biped_pin.gait.normative`) follow it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from biped_pin.errors import ConfigError

__all__ = ["Reference", "SetPoint", "as_reference"]


@runtime_checkable
class Reference(Protocol):
    """``ref(t) -> (q, v, a)``; vectorised over t."""

    def __call__(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


@dataclass(frozen=True)
class SetPoint:
    """A constant desired position q_des [rad] (zero desired velocity and acceleration)."""

    q: np.ndarray
    duration: float | None = field(default=None)

    def __post_init__(self) -> None:
        q = np.array(self.q, dtype=float).reshape(-1)
        if not np.all(np.isfinite(q)):
            raise ConfigError(f"set point {q.tolist()} must be finite [rad]")
        q.setflags(write=False)
        object.__setattr__(self, "q", q)

    def __call__(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        shape = (*np.shape(t), self.q.size)
        q = np.broadcast_to(self.q, shape).copy()
        return q, np.zeros(shape), np.zeros(shape)


def as_reference(ref: Any, nq: int) -> Reference:
    """A reference from a Reference object or an array (a set point); shape-checked."""
    if not callable(ref):
        ref = SetPoint(np.asarray(ref, dtype=float))
    q, v, a = ref(0.0)
    for name, x in (("q_des", q), ("v_des", v), ("a_des", a)):
        if np.shape(x) != (nq,):
            raise ConfigError(
                f"reference gives {name} of shape {np.shape(x)} at t = 0; the model has nq = {nq}"
            )
    return ref
