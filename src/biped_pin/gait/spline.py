"""Quintic splines through waypoints: minimum jerk (C4) or MATLAB's ``quinticpolytraj``.

Free knot values of a :class:`QuinticSpline` (``mode="smooth"``) minimise the integrated
squared jerk ``int |q'''(t)|^2 dt`` over the whole curve, subject to interpolation and to the
values that are given. The stationarity conditions are exactly: jerk continuous (C3) at a knot
whose acceleration is free, snap continuous (C4) at a knot whose velocity is free, and the
natural conditions jerk = 0 / snap = 0 at a free end. With every interior value free this is
the classical C4 quintic interpolating spline (the same function as
``scipy.interpolate.make_interp_spline(k=5)`` with the same end derivatives). The system is
block-tridiagonal (cyclic when periodic) and is solved by block elimination in numpy
(:mod:`biped_pin.gait._block_solve`; a cycle is ordered 0, K-1, 1, K-2, ... to stay
block-tridiagonal).

MATLAB ``quinticpolytraj`` sets every velocity and acceleration that is not given to zero, at
every waypoint, so the curve stops at each waypoint. ``mode="smooth"`` (default) frees the
interior values and clamps only the two ends to zero unless given; ``mode="matlab"``
reproduces MATLAB's default exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from biped_pin.errors import TrajectoryError
from biped_pin.gait._block_solve import cyclic_pairs, solve_block_tridiagonal
from biped_pin.gait._quintic import (
    HERMITE,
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
)
from biped_pin.gait.trajectory import PiecewiseQuintic

__all__ = ["QuinticSpline"]


def _jerk_gram() -> FloatArray:
    """G[r, s] = int_0^1 B_r'''(s) B_s'''(s) ds for the quintic Hermite basis B."""
    d3 = np.asarray(HERMITE)[:, 3:] * np.array([6.0, 24.0, 60.0])  # s^0, s^1, s^2 coeffs
    hilb = 1.0 / (np.arange(3)[:, None] + np.arange(3)[None, :] + 1.0)
    return np.asarray(d3 @ hilb @ d3.T)


_KNOTS_PER_BLOCK = 8
"""Knots per block of the elimination (>= 2: a cycle's order keeps neighbours within two
places). Fewer blocks mean fewer Python steps; 8 (16 x 16 blocks) was the fastest measured
for 26 and for 10 000 knots."""


def _min_jerk(
    T: FloatArray, p: FloatArray, x0: FloatArray, free: NDArray[np.bool_], periodic: bool
) -> FloatArray:
    """Fill the free rows of x0 = [v_0, a_0, v_1, a_1, ...] (per joint) by minimum jerk.

    ``T``: segment durations (scaled to mean 1), ``p``: knot positions (K, n). Known entries
    of ``x0`` are kept. Per joint, the Hessian H of the jerk energy in the free values is
    solved as ``P H P + (I - P)`` (P: the free values) with right-hand side ``-P r``: the
    known rows read ``x = 0``, the free ones are ``H_ff x_f = -r_f``. Blocks of
    ``_KNOTS_PER_BLOCK`` knots (cyclic order when periodic) keep it block-tridiagonal; all
    joints are one batched solve.
    """
    K, M, nvar = p.shape[0], T.size, x0.shape[0]
    kv = nvar // 2
    kn = np.arange(K) % (K - 1) if periodic else np.arange(K)
    vi = np.stack([2 * kn[:-1], 2 * kn[:-1] + 1, 2 * kn[1:], 2 * kn[1:] + 1], axis=1)  # (M, 4)
    D = np.stack([np.ones(M), T, T**2, np.ones(M), T, T**2], axis=1)
    Q = _jerk_gram()[None] * D[:, :, None] * D[:, None, :] / T[:, None, None] ** 5
    QVV, QVP = Q[:, [1, 2, 4, 5]][:, :, [1, 2, 4, 5]], Q[:, [1, 2, 4, 5]][:, :, [0, 3]]
    pl = np.stack([p[:-1], p[1:]], axis=1)  # (M, 2, n)
    r = np.zeros(x0.shape)
    np.add.at(r, vi, QVP @ pl + QVV @ x0[vi])
    # variable -> place in blocks of KNOTS_PER_BLOCK knots (v, a, v, a, ...)
    B = _KNOTS_PER_BLOCK
    S, nb = 2 * B, -(-kv // B)
    rank = np.empty(kv, dtype=np.intp)
    rank[cyclic_pairs(kv, periodic)] = np.arange(kv)
    place = ((S * (rank // B) + 2 * (rank % B))[:, None] + np.arange(2)).ravel()
    R, C = np.broadcast_arrays(place[vi][:, :, None], place[vi][:, None, :])  # (M, 4, 4)
    H = np.zeros((3, nb, S, S))  # blocks (b, b-1), (b, b), (b, b+1)
    np.add.at(H, (C // S - R // S + 1, R // S, R % S, C % S), QVV)
    js = np.flatnonzero(free.any(axis=0))
    f = np.zeros((js.size, S * nb))
    f[:, place] = free[:, js].T
    f = f.reshape(js.size, nb, S)
    pad = np.zeros((js.size, 1, S))
    fr, fc = f[..., :, None], f[..., None, :]
    below, above = np.concatenate([pad, f[:, :-1]], 1), np.concatenate([f[:, 1:], pad], 1)
    rhs = np.zeros((js.size, S * nb))
    rhs[:, place] = -np.where(free, r, 0.0)[:, js].T
    try:
        sol = solve_block_tridiagonal(
            H[0] * fr * below[..., None, :],
            H[1] * fr * fc + np.eye(S) * (1.0 - fc),
            H[2] * fr * above[..., None, :],
            rhs.reshape(js.size, nb, S),
        )
    except np.linalg.LinAlgError as exc:
        raise TrajectoryError(
            "free knot values are underdetermined; give at least one end velocity or acceleration"
        ) from exc
    x = x0.copy()
    x[:, js] = np.where(free[:, js], sol.reshape(js.size, -1)[:, place].T, x0[:, js])
    return x


@dataclass(frozen=True, eq=False)
class QuinticSpline(Evaluator):
    """C2 piecewise quintic through ``positions`` (K, n) [unit] at ``times`` (K,) [s].

    ``velocities`` [unit/s] / ``accelerations`` [unit/s^2]: None or (K, n), NaN = free.
    ``mode="smooth"``: None frees the interior knots and clamps both ends to zero (periodic:
    all free); free values minimise integrated squared jerk (see the module docstring), a free
    end gets the natural condition. ``mode="matlab"``: every value not given is zero, as in
    MATLAB ``quinticpolytraj``; NaN is an error. ``periodic=True`` needs
    ``|positions[-1] - positions[0]| <= periodic_tol`` [unit], makes the wrap C4 (smooth mode)
    and wraps time modulo the period. Solved values: ``knot_velocities``/``knot_accelerations``.
    """

    times: FloatArray
    positions: FloatArray
    velocities: FloatArray | None = None
    accelerations: FloatArray | None = None
    periodic: bool = False
    mode: Literal["smooth", "matlab"] = "smooth"
    extrapolate: Extrapolate = "hold"
    periodic_tol: float = 1e-9
    t0: float = field(init=False)
    knot_velocities: FloatArray = field(init=False, repr=False)
    knot_accelerations: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        t = floats("times", self.times)
        if t.ndim != 1 or t.size < 2:
            raise TrajectoryError(f"times has shape {t.shape}; give at least 2 knot times (K,)")
        finite("times", t)
        increasing("times", t)
        p = floats("positions", self.positions)
        p = p[:, None] if p.ndim == 1 else p
        if p.ndim != 2 or p.shape[0] != t.size:
            raise TrajectoryError(f"positions has shape {p.shape}; expected ({t.size}, n)")
        finite("positions", p)
        if self.mode not in ("smooth", "matlab"):
            raise TrajectoryError(f"mode={self.mode!r}; use 'smooth' or 'matlab'")
        tol = self.periodic_tol
        if isinstance(tol, bool) or not isinstance(tol, int | float) or not tol >= 0.0:
            raise TrajectoryError(f"periodic_tol={tol!r}; give a number >= 0")
        if self.periodic:
            gap = np.abs(p[-1] - p[0])
            if gap.max() > self.periodic_tol:
                j = int(np.argmax(gap))
                raise TrajectoryError(
                    f"periodic spline: positions[-1, {j}] = {float(p[-1, j])!r} != "
                    f"positions[0, {j}] = {float(p[0, j])!r} (tolerance {self.periodic_tol}); "
                    "close the loop first"
                )
            p[-1] = p[0]
        K = t.size
        kv = K - 1 if self.periodic else K
        vel = self._knot_values("velocities", self.velocities, p.shape)[:kv]
        acc = self._knot_values("accelerations", self.accelerations, p.shape)[:kv]
        try:
            with np.errstate(over="raise", divide="raise", invalid="raise"):
                h = (t[-1] - t[0]) / (K - 1)  # time scale of the solve [s]
                v, a, c, r = self._solve(t, p, h, vel, acc)
        except FloatingPointError as exc:
            raise overflow(t, exc) from exc
        for name, val in (
            ("times", t),
            ("positions", p),
            ("knot_velocities", v),
            ("knot_accelerations", a),
            ("breaks", t),
            ("coeffs", c),
        ):
            object.__setattr__(self, name, readonly(val))
        for name in ("velocities", "accelerations"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, readonly(getattr(self, name)))
        object.__setattr__(self, "t0", float(t[0]))
        self._init_eval(r)

    def _solve(
        self, t: FloatArray, p: FloatArray, h: float, vel: FloatArray, acc: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Knot velocities, accelerations and the coefficients about the left and the right
        ends of the pieces (free values by min jerk)."""
        K, kv = t.size, vel.shape[0]
        x0 = np.empty((2 * kv, p.shape[1]))
        x0[0::2] = vel * h
        x0[1::2] = acc * h * h
        free = np.isnan(x0)
        if not self.periodic and K == 2 and free.all(axis=0).any():
            raise TrajectoryError(
                "a 2-knot spline with all four end derivatives free is underdetermined; give "
                "at least one end velocity or acceleration"
            )
        if free.any():
            x0 = _min_jerk(np.diff(t) / h, p, np.where(free, 0.0, x0), free, self.periodic)
        k = np.arange(K) % kv
        v, a = x0[0::2][k] / h, x0[1::2][k] / (h * h)
        state = (p[:-1], v[:-1], a[:-1], p[1:], v[1:], a[1:])
        T = np.diff(t)
        return v, a, hermite_coeffs(T, *state), hermite_right(T, *state)

    def _knot_values(self, name: str, given: Any, shape: tuple[int, ...]) -> FloatArray:
        if given is None:
            a = np.full(shape, 0.0 if self.mode == "matlab" else np.nan)
            if not self.periodic:
                a[[0, -1]] = 0.0
            return a
        a = floats(name, given)
        a = a[:, None] if a.ndim == 1 and shape[1] == 1 else a
        if a.shape != shape:
            raise TrajectoryError(f"{name} has shape {a.shape}; expected {shape} (knots x joints)")
        finite(name, np.where(np.isnan(a), 0.0, a))
        if self.mode == "matlab" and np.isnan(a).any():
            raise TrajectoryError(
                f"{name} contains NaN in mode='matlab'; give every value or use mode='smooth'"
            )
        if self.periodic:
            a0, a1 = a[0], a[-1]
            clash = ~np.isnan(a0) & ~np.isnan(a1) & (np.abs(a0 - a1) > self.periodic_tol)
            if clash.any():
                raise TrajectoryError(
                    f"periodic spline: {name}[0] = {float(a0[clash][0])!r} != {name}[-1] = "
                    f"{float(a1[clash][0])!r}; give equal values or NaN at one end"
                )
            a[0] = np.where(np.isnan(a0), a1, a0)
        return a

    def to_piecewise(self) -> PiecewiseQuintic:
        """The same curve as a :class:`PiecewiseQuintic`."""
        return PiecewiseQuintic(
            self.breaks, self.coeffs, self.periodic, self.extrapolate, right_coeffs=self._rc
        )
