"""The named structures the compiled kernels take (typed ``NamedTuple``s numba reads by field).

One run of a kernel is described by: the model (:class:`Legs` for the planar closed form,
:class:`biped_pin.fast.tree.TreeModel` for the tree), the reference (:class:`Curve`), the
torque law (:class:`Law`), the time grid (:class:`Steps`) and, for the planar loop, where
samples go (:class:`Outputs`). Build them with the functions below so every call has the same
numba types (float64 arrays, int64 codes, Python floats and bools) and the compiled code is
loaded from numba's cache instead of compiled again.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["Curve", "Law", "Legs", "Outputs", "Steps", "law", "steps"]


class Legs(NamedTuple):
    """The planar closed form (:class:`biped_pin.fast.planar.PlanarBiped`): packed leg
    constants ``P`` (2, 12), q indices ``idx`` (2, 3) of (hip, knee, ankle) per leg, and the
    potential offset [J] (Pinocchio's potential minus the closed form's)."""

    P: np.ndarray
    idx: np.ndarray
    offset: float


class Curve(NamedTuple):
    """A piecewise-quintic reference: ``breaks`` (M+1,) [s], local-time ``coeffs`` (M, 6, n),
    ``periodic`` (wrap modulo the period, else hold the ends)."""

    breaks: np.ndarray
    coeffs: np.ndarray
    periodic: bool


class Law(NamedTuple):
    """A built-in torque law read from its fields (:class:`biped_pin.control.laws.GainLaw`):
    ``kind`` code (:data:`biped_pin.fast.kernel.PD_GRAVITY`, ``PD``, ``COMPUTED_TORQUE``), gains
    ``kp`` [N m/rad] and ``kv`` [N m s/rad] (n, n), torque limits ``lim`` (n,) [N m] (inf:
    none), ``diag``: both gains diagonal (a shortcut with the same results)."""

    kind: int
    kp: np.ndarray
    kv: np.ndarray
    lim: np.ndarray
    diag: bool


class Steps(NamedTuple):
    """The time grid: RK4 step ``dt`` [s], ``n_steps``, ZOH ``hold`` (steps; 0: continuous
    control), recording stride ``every`` (steps), divergence speed ``vmax`` [rad/s]."""

    dt: float
    n_steps: int
    hold: int
    every: int
    vmax: float


class Outputs(NamedTuple):
    """Where the planar loop puts samples (:mod:`biped_pin.fast.loop`): ``mode`` RECORD
    (``rec6`` (9, N, 6), ``rec1`` (5, N), saturated-sample counts ``sat`` (6,)), ACCUMULATE
    (metrics ``m``, ``s`` and, with every > 0, q, v, tau into ``traj[b]``) or JACOBIAN (the
    closed loop's central differences of step ``h`` [rad, rad/s] at the reference rows ``R``
    (T, 3, 6) into ``J`` (T, 12, 12); empty arrays in the other modes)."""

    mode: int
    rec6: np.ndarray
    rec1: np.ndarray
    sat: np.ndarray
    m: np.ndarray
    s: np.ndarray
    traj: np.ndarray
    b: int
    R: np.ndarray
    J: np.ndarray
    h: float


def law(kind: int, kp: np.ndarray, kv: np.ndarray, lim: np.ndarray) -> Law:
    """The kernels' :class:`Law` (writable float64 copies); ``diag`` when both gains are
    diagonal."""
    kp, kv = np.array(kp, dtype=float), np.array(kv, dtype=float)
    diag = bool(np.count_nonzero(kp - np.diag(np.diag(kp))) == 0) and bool(
        np.count_nonzero(kv - np.diag(np.diag(kv))) == 0
    )
    return Law(int(kind), kp, kv, np.array(lim, dtype=float), diag)


def steps(dt: float, n_steps: int, hold: int, every: int, vmax: float) -> Steps:
    """The kernels' :class:`Steps` with fixed types."""
    return Steps(float(dt), int(n_steps), int(hold), int(every), float(vmax))
