"""Vector-valued quintic trajectories: single segments, piecewise curves, concatenation.

Every trajectory here is piecewise quintic in local time: on ``[breaks[i], breaks[i+1]]``
``q(t) = sum_k coeffs[i, k] * (t - breaks[i])**k``, ``coeffs`` of shape ``(M, 6, n)``
(ascending powers, ``n`` joints). That layout is all a compiled kernel needs. Python evaluation
reads the second half of each piece from ``right_coeffs``, the same quintic in powers of
``t - breaks[i+1]``, so that a curve built from knot states meets every knot to rounding
(:mod:`biped_pin.gait._quintic`). Smooth splines through waypoints are
:class:`biped_pin.gait.spline.QuinticSpline`.

Outside ``[t0, t_end]`` periodic curves wrap modulo the period; others hold the end position
with zero derivatives (``extrapolate="hold"``, default) or raise (``"raise"``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from biped_pin.errors import TrajectoryError
from biped_pin.gait._quintic import (
    Evaluator,
    Extrapolate,
    FloatArray,
    finite,
    floats,
    hermite_coeffs,
    hermite_right,
    increasing,
    overflow,
    readonly,
    taylor_right,
)

__all__ = ["PiecewiseQuintic", "QuinticSegment", "concatenate"]


@dataclass(frozen=True, eq=False)
class PiecewiseQuintic(Evaluator):
    """Piecewise quintic from ``breaks`` (M+1,) [s] and local-time ``coeffs`` (M, 6, n).

    ``right_coeffs`` (M, 6, n): the same pieces in powers of ``t - breaks[i+1]``, read on the
    second half of each piece; None: derived from ``coeffs``. Give them (every curve of this
    package does) when the pieces come from end states, so that the curve meets its last knot
    to rounding however large the coefficients; they must describe the same quintics as
    ``coeffs`` (checked to 1e-9 of each coefficient's rounding scale).
    """

    breaks: FloatArray
    coeffs: FloatArray
    periodic: bool = False
    extrapolate: Extrapolate = "hold"
    right_coeffs: FloatArray | None = field(default=None, kw_only=True, repr=False)
    t0: float = field(init=False)

    def __post_init__(self) -> None:
        b, c = readonly(self.breaks, "breaks"), readonly(self.coeffs, "coeffs")
        if b.ndim != 1 or b.size < 2 or c.ndim != 3 or c.shape[:2] != (b.size - 1, 6):
            raise TrajectoryError(
                f"breaks {b.shape} / coeffs {c.shape}: need (M+1,) and (M, 6, n), M >= 1"
            )
        finite("breaks", b)
        finite("coeffs", c)
        increasing("breaks", b)
        r = None if self.right_coeffs is None else readonly(self.right_coeffs, "right_coeffs")
        if r is not None:
            _check_right(b, c, r)
        object.__setattr__(self, "breaks", b)
        object.__setattr__(self, "coeffs", c)
        object.__setattr__(self, "t0", float(b[0]))
        self._init_eval(r)
        object.__setattr__(self, "right_coeffs", self._rc)

    def shifted(self, dt: float) -> PiecewiseQuintic:
        """The same curve delayed by ``dt`` [s]."""
        return PiecewiseQuintic(
            self.breaks + dt, self.coeffs, self.periodic, self.extrapolate, right_coeffs=self._rc
        )

    def repeated(self, cycles: int) -> PiecewiseQuintic:
        """This periodic curve unrolled over ``cycles`` (>= 1) periods, not periodic."""
        if not self.periodic or type(cycles) is not int or cycles < 1:
            raise TrajectoryError(
                f"repeated(cycles={cycles!r}) needs a periodic curve and an integer >= 1"
            )
        offs = [self.duration * j for j in range(cycles)]
        b = np.concatenate(
            [self.breaks[:-1] + o for o in offs] + [[self.t0 + cycles * self.duration]]
        )
        return PiecewiseQuintic(
            b,
            np.concatenate([self.coeffs] * cycles),
            False,
            self.extrapolate,
            right_coeffs=np.concatenate([self._rc] * cycles),
        )


def _check_right(b: FloatArray, c: FloatArray, r: FloatArray) -> None:
    """``r`` is ``c`` about the right ends: in normalised time s = (t - breaks[i]) / T_i the
    coefficients ``(r_k - rc_k) T^k`` agree to 1e-9 of the piece's size ``sum_k |c_k| T^k``
    (both sides round to about 1e-13 of it; rc = :func:`taylor_right` of ``c``)."""
    if r.shape != c.shape:
        raise TrajectoryError(f"right_coeffs has shape {r.shape}; expected {c.shape} (coeffs)")
    finite("right_coeffs", r)
    T = np.diff(b)
    with np.errstate(over="ignore", invalid="ignore"):
        powers = (T[:, None] ** np.arange(6))[:, :, None]  # (M, k, 1)
        size = (np.abs(c) * powers).sum(axis=1, keepdims=True)
        bad = ~(np.abs(taylor_right(T, c) - r) * powers <= 1e-9 * size)
    if bad.any():
        i, k, j = (int(x) for x in np.argwhere(bad)[0])
        raise TrajectoryError(
            f"right_coeffs[{i}, {k}, {j}] = {float(r[i, k, j])!r} is not coeffs[{i}] expanded "
            f"about breaks[{i + 1}]; give the same quintic pieces or right_coeffs=None"
        )


@dataclass(frozen=True, eq=False)
class QuinticSegment(Evaluator):
    """One quintic from state (p0, v0, a0) at ``t0`` to (p1, v1, a1) at ``t1`` [s].

    States have shape (n,) (scalars: n = 1): position [unit], velocity [unit/s], acceleration
    [unit/s^2]; all six boundary values are met exactly.
    """

    t0: float
    t1: float
    p0: FloatArray
    v0: FloatArray
    a0: FloatArray
    p1: FloatArray
    v1: FloatArray
    a1: FloatArray
    extrapolate: Extrapolate = "hold"

    def __post_init__(self) -> None:
        ts = [floats(k, getattr(self, k)) for k in ("t0", "t1")]
        if any(x.size != 1 for x in ts):
            raise TrajectoryError(f"segment times t0={self.t0!r}, t1={self.t1!r}: give numbers [s]")
        t0, t1 = (float(x.reshape(-1)[0]) for x in ts)
        if not (math.isfinite(t0) and math.isfinite(t1) and t1 > t0):
            raise TrajectoryError(f"segment times t0={t0!r}, t1={t1!r} [s]: need finite t1 > t0")
        names = ("p0", "v0", "a0", "p1", "v1", "a1")
        vals = [np.atleast_1d(floats(k, getattr(self, k))) for k in names]
        for k, v in zip(names, vals, strict=True):
            if v.ndim != 1 or v.shape != vals[0].shape:
                raise TrajectoryError(f"{k} has shape {v.shape}; every state needs {vals[0].shape}")
            finite(k, v)
            object.__setattr__(self, k, readonly(v))
        try:
            with np.errstate(over="raise", divide="raise", invalid="raise"):
                T = np.array([t1 - t0])
                c = hermite_coeffs(T, *(v[None] for v in vals))
                r = hermite_right(T, *(v[None] for v in vals))
        except FloatingPointError as exc:
            raise overflow(np.array([t0, t1]), exc) from exc
        for k, val in (("t0", t0), ("t1", t1), ("periodic", False)):
            object.__setattr__(self, k, val)
        object.__setattr__(self, "breaks", readonly([t0, t1]))
        object.__setattr__(self, "coeffs", readonly(c))
        self._init_eval(r)


def _end_state(pc: Any) -> FloatArray:
    """Position, velocity, acceleration (3, n) at the end of a trajectory's last piece."""
    return np.asarray(pc._rc[-1, :3] * np.array([1.0, 1.0, 2.0])[:, None])


def concatenate(
    pieces: Sequence[Any], *, atol: float = 1e-9, extrapolate: Extrapolate = "hold"
) -> PiecewiseQuintic:
    """Join trajectories end to start into one non-periodic :class:`PiecewiseQuintic`.

    Each piece must start when the previous one ends, with the same position, velocity and
    acceleration (relative tolerance ``atol`` on values above 1); otherwise
    :class:`TrajectoryError` names the junction. A periodic piece contributes one period
    (``PiecewiseQuintic.repeated`` gives several).
    """
    if len(pieces) == 0:
        raise TrajectoryError("concatenate() needs at least one piece")
    for j in range(1, len(pieces)):
        a, b = pieces[j - 1], pieces[j]
        if b.n_dof != a.n_dof or abs(b.t0 - a.t_end) > atol * max(1.0, abs(a.t_end)):
            raise TrajectoryError(
                f"piece {j} starts at t = {float(b.t0)!r} s with {b.n_dof} joints but piece "
                f"{j - 1} ends at {float(a.t_end)!r} s with {a.n_dof}; shift the pieces to abut"
            )
        sa, sb = _end_state(a), b.coeffs[0, :3] * np.array([1.0, 1.0, 2.0])[:, None]
        err = np.abs(sa - sb) / np.maximum(1.0, np.abs(sa))
        if err.max() > atol:
            d, k = np.unravel_index(int(np.argmax(err)), err.shape)
            raise TrajectoryError(
                f"pieces {j - 1} and {j} do not join C2 at t = {float(b.t0)!r} s: derivative "
                f"{d} of joint {k} jumps from {float(sa[d, k])!r} to {float(sb[d, k])!r}; "
                "match the end states"
            )
    b = np.concatenate([pc.breaks[:-1] for pc in pieces] + [pieces[-1].breaks[-1:]])
    return PiecewiseQuintic(
        b,
        np.concatenate([pc.coeffs for pc in pieces]),
        False,
        extrapolate,
        right_coeffs=np.concatenate([pc._rc for pc in pieces]),
    )
