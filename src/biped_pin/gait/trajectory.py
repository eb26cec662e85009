"""Vector-valued quintic trajectories: single segments, smooth splines, concatenation.

Every trajectory here is piecewise quintic in local time: on ``[breaks[i], breaks[i+1]]``
``q(t) = sum_k coeffs[i, k] * (t - breaks[i])**k``, ``coeffs`` of shape ``(M, 6, n)``
(ascending powers, ``n`` joints). That layout is all a compiled kernel needs.

Free knot values of a :class:`QuinticSpline` (``mode="smooth"``) minimise the integrated
squared jerk ``int |q'''(t)|^2 dt`` over the whole curve, subject to interpolation and to the
values that are given. The stationarity conditions are exactly: jerk continuous (C3) at a knot
whose acceleration is free, snap continuous (C4) at a knot whose velocity is free, and the
natural conditions jerk = 0 / snap = 0 at a free end. With every interior value free this is
the classical C4 quintic interpolating spline (the same function as
``scipy.interpolate.make_interp_spline(k=5)`` with the same end derivatives). The system is
block-tridiagonal (cyclic when periodic) and is solved by sparse LU.

MATLAB ``quinticpolytraj`` sets every velocity and acceleration that is not given to zero, at
every waypoint, so the curve stops at each waypoint. ``mode="smooth"`` (default) frees the
interior values and clamps only the two ends to zero unless given; ``mode="matlab"``
reproduces MATLAB's default exactly.

Outside ``[t0, t_end]`` periodic curves wrap modulo the period; others hold the end position
with zero derivatives (``extrapolate="hold"``, default) or raise (``"raise"``).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from biped_pin.errors import TrajectoryError

__all__ = ["PiecewiseQuintic", "QuinticSegment", "QuinticSpline", "concatenate"]

FloatArray = NDArray[np.float64]
Extrapolate = Literal["hold", "raise"]

# Quintic Hermite basis on s in [0, 1]: rows p0, T v0, T^2 a0, p1, T v1, T^2 a1; columns s**k.
_HERMITE = (
    (1.0, 0.0, 0.0, -10.0, 15.0, -6.0),
    (0.0, 1.0, 0.0, -6.0, 8.0, -3.0),
    (0.0, 0.0, 0.5, -1.5, 1.5, -0.5),
    (0.0, 0.0, 0.0, 10.0, -15.0, 6.0),
    (0.0, 0.0, 0.0, -4.0, 7.0, -3.0),
    (0.0, 0.0, 0.0, 0.5, -1.0, 0.5),
)


def _floats(name: str, a: Any) -> FloatArray:
    """``a`` as a float array, or TrajectoryError naming it (text, ragged lists, complex)."""
    try:
        return np.array(a, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise TrajectoryError(
            f"{name} = {a!r} is not an array of real numbers ({exc}); give numbers"
        ) from exc


_MAX_VALUE = 1e300  # bound on |q^(d)(t)|: evaluation never overflows


def _readonly(a: ArrayLike, name: str = "value") -> FloatArray:
    out = _floats(name, a).copy()
    out.flags.writeable = False
    return out


def _overflow(times: FloatArray, exc: Exception) -> TrajectoryError:
    with np.errstate(over="ignore"):
        gaps = np.diff(times)
    return TrajectoryError(
        f"knot times from {float(times[0])!r} to {float(times[-1])!r} s with gaps down to "
        f"{float(gaps.min())!r} s overflow the quintic coefficients ({exc}); rescale time to "
        "moderate values, without gaps many orders of magnitude apart"
    )


def _finite(name: str, a: FloatArray) -> None:
    bad = np.argwhere(~np.isfinite(a))
    if bad.size:
        idx = tuple(int(i) for i in bad[0])
        raise TrajectoryError(
            f"{name}{list(idx)} = {float(a[idx])!r} is not finite; give finite values "
            "(NaN marks a free value only in velocities/accelerations)"
        )


def _increasing(name: str, t: FloatArray) -> None:
    bad = np.flatnonzero(t[1:] <= t[:-1])  # not np.diff: it overflows for |t| near 1e308
    if bad.size:
        j = int(bad[0])
        raise TrajectoryError(
            f"{name} must be strictly increasing: {name}[{j + 1}] = {float(t[j + 1])!r} <= "
            f"{name}[{j}] = {float(t[j])!r}; sort them and drop duplicates"
        )


def _hermite_coeffs(T: FloatArray, *state: FloatArray) -> FloatArray:
    """Local-time coefficients (M, 6, n) from end states p0, v0, a0, p1, v1, a1 (M, n)."""
    p0, v0, a0, p1, v1, a1 = state
    Tc = T[:, None]
    y = np.stack([p0, v0 * Tc, a0 * Tc**2, p1, v1 * Tc, a1 * Tc**2], axis=1)
    b = np.einsum("rk,mrn->mkn", np.asarray(_HERMITE), y)
    return np.asarray(b / T[:, None, None] ** np.arange(6)[None, :, None])


def _weights(u: float, derivatives: int) -> list[list[float]]:
    """Rows d = 0..derivatives of d^d/du^d [1, u, ..., u^5]."""
    u2 = u * u
    u3 = u2 * u
    rows = [
        [1.0, u, u2, u3, u3 * u, u3 * u2],
        [0.0, 1.0, 2.0 * u, 3.0 * u2, 4.0 * u3, 5.0 * u3 * u],
        [0.0, 0.0, 2.0, 6.0 * u, 12.0 * u2, 20.0 * u3],
    ]
    for d in range(3, derivatives + 1):
        rows.append([math.perm(k, d) * u ** (k - d) if k >= d else 0.0 for k in range(6)])
    return rows[: derivatives + 1]


class _Evaluator:
    """Evaluation shared by every trajectory class (needs ``breaks`` and ``coeffs``)."""

    breaks: FloatArray
    coeffs: FloatArray
    periodic: bool
    extrapolate: Extrapolate
    _dc: FloatArray  # (6, M, 6, n): local-time coefficients of the d-th derivative
    _blist: list[float]

    def _init_eval(self) -> None:
        if self.extrapolate not in ("hold", "raise"):
            raise TrajectoryError(f"extrapolate={self.extrapolate!r}; use 'hold' or 'raise'")
        dc = np.zeros((6, *self.coeffs.shape))
        with np.errstate(over="ignore", invalid="ignore"):
            for d in range(6):
                fac = np.array([math.perm(j + d, d) for j in range(6 - d)], dtype=float)
                dc[d, :, : 6 - d] = self.coeffs[:, d:] * fac[None, :, None]
            # |q^(d)| <= sum_k |c_dk| T^k on each piece: every value stays a finite float
            powers = np.diff(self.breaks)[:, None] ** np.arange(6)
            bound = np.einsum("dmkn,mk->dmn", np.abs(dc), powers)
        if not np.all(bound < _MAX_VALUE):
            big = float(np.abs(self.coeffs).max())
            raise TrajectoryError(
                f"the curve or its derivatives exceed {_MAX_VALUE:g} (coefficients up to "
                f"{big!r}): the values or the time scale are too large; rescale them"
            )
        dc.flags.writeable = False
        object.__setattr__(self, "_dc", dc)
        object.__setattr__(self, "_blist", [float(b) for b in self.breaks])

    @property
    def t_end(self) -> float:
        """End time [s]."""
        return self._blist[-1]

    @property
    def duration(self) -> float:
        """Length of the time range (the period when periodic) [s]."""
        return self._blist[-1] - self._blist[0]

    @property
    def n_dof(self) -> int:
        """Number of joints (vector components)."""
        return int(self.coeffs.shape[2])

    def __call__(self, t: ArrayLike, derivatives: int = 2) -> tuple[FloatArray, ...]:
        """Position and its first ``derivatives`` (0..5) time derivatives at ``t`` [s].

        Returns ``derivatives + 1`` arrays of shape ``np.shape(t) + (n,)``: position,
        velocity [unit/s], acceleration [unit/s^2], jerk [unit/s^3], ...
        """
        if (
            isinstance(derivatives, bool)
            or not isinstance(derivatives, int | np.integer)
            or not 0 <= derivatives <= 5
        ):
            raise TrajectoryError(f"derivatives={derivatives!r}; use 0..5")
        if isinstance(t, float | int) and not isinstance(t, bool):
            return self._scalar(float(t), derivatives)
        ta = _floats("evaluation time t", t)
        tw, held = self._map_time(ta.ravel())
        i = np.clip(np.searchsorted(self.breaks, tw, side="right") - 1, 0, len(self._blist) - 2)
        tau = (tw - self.breaks[i])[:, None]
        out = []
        for d in range(derivatives + 1):
            c = self._dc[d][i]
            acc = c[:, 5 - d]
            for k in range(4 - d, -1, -1):
                acc = acc * tau + c[:, k]
            if d and held is not None:
                acc = np.where(held[:, None], 0.0, acc)
            out.append(acc.reshape((*ta.shape, self.n_dof)))
        return tuple(out)

    def _map_time(self, t: FloatArray) -> tuple[FloatArray, NDArray[np.bool_] | None]:
        if not np.all(np.isfinite(t)):
            raise TrajectoryError("evaluation time is NaN or infinite; give finite times [s]")
        lo, hi = self._blist[0], self._blist[-1]
        if self.periodic:
            return lo + np.mod(t - lo, hi - lo), None
        held = (t < lo) | (t > hi)
        if held.any() and self.extrapolate == "raise":
            raise TrajectoryError(
                f"t = {float(t[held][0])!r} s is outside [{lo}, {hi}] s; evaluate inside the "
                "range or build with extrapolate='hold'"
            )
        return np.clip(t, lo, hi), (held if held.any() else None)

    def _scalar(self, t: float, derivatives: int) -> tuple[FloatArray, ...]:
        b = self._blist
        held = False
        if not b[0] <= t <= b[-1]:
            if self.periodic and math.isfinite(t):
                t = b[0] + (t - b[0]) % (b[-1] - b[0])
            elif not math.isfinite(t) or self.extrapolate == "raise":
                self._map_time(np.array([t]))  # raises with the message
            else:
                held, t = True, (b[0] if t < b[0] else b[-1])
        i = min(max(bisect.bisect_right(b, t) - 1, 0), len(b) - 2)
        res = np.array(_weights(t - b[i], derivatives)) @ self.coeffs[i]
        if held:
            res[1:] = 0.0
        return tuple(res)


@dataclass(frozen=True, eq=False)
class PiecewiseQuintic(_Evaluator):
    """Piecewise quintic from ``breaks`` (M+1,) [s] and local-time ``coeffs`` (M, 6, n)."""

    breaks: FloatArray
    coeffs: FloatArray
    periodic: bool = False
    extrapolate: Extrapolate = "hold"
    t0: float = field(init=False)

    def __post_init__(self) -> None:
        b, c = _readonly(self.breaks, "breaks"), _readonly(self.coeffs, "coeffs")
        if b.ndim != 1 or b.size < 2 or c.ndim != 3 or c.shape[:2] != (b.size - 1, 6):
            raise TrajectoryError(
                f"breaks {b.shape} / coeffs {c.shape}: need (M+1,) and (M, 6, n), M >= 1"
            )
        _finite("breaks", b)
        _finite("coeffs", c)
        _increasing("breaks", b)
        object.__setattr__(self, "breaks", b)
        object.__setattr__(self, "coeffs", c)
        object.__setattr__(self, "t0", float(b[0]))
        self._init_eval()

    def shifted(self, dt: float) -> PiecewiseQuintic:
        """The same curve delayed by ``dt`` [s]."""
        return PiecewiseQuintic(self.breaks + dt, self.coeffs, self.periodic, self.extrapolate)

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
        return PiecewiseQuintic(b, np.concatenate([self.coeffs] * cycles), False, self.extrapolate)


@dataclass(frozen=True, eq=False)
class QuinticSegment(_Evaluator):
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
        ts = [_floats(k, getattr(self, k)) for k in ("t0", "t1")]
        if any(x.size != 1 for x in ts):
            raise TrajectoryError(f"segment times t0={self.t0!r}, t1={self.t1!r}: give numbers [s]")
        t0, t1 = (float(x.reshape(-1)[0]) for x in ts)
        if not (math.isfinite(t0) and math.isfinite(t1) and t1 > t0):
            raise TrajectoryError(f"segment times t0={t0!r}, t1={t1!r} [s]: need finite t1 > t0")
        names = ("p0", "v0", "a0", "p1", "v1", "a1")
        vals = [np.atleast_1d(_floats(k, getattr(self, k))) for k in names]
        for k, v in zip(names, vals, strict=True):
            if v.ndim != 1 or v.shape != vals[0].shape:
                raise TrajectoryError(f"{k} has shape {v.shape}; every state needs {vals[0].shape}")
            _finite(k, v)
            object.__setattr__(self, k, _readonly(v))
        try:
            with np.errstate(over="raise", divide="raise", invalid="raise"):
                c = _hermite_coeffs(np.array([t1 - t0]), *(v[None] for v in vals))
        except FloatingPointError as exc:
            raise _overflow(np.array([t0, t1]), exc) from exc
        for k, val in (("t0", t0), ("t1", t1), ("periodic", False)):
            object.__setattr__(self, k, val)
        object.__setattr__(self, "breaks", _readonly([t0, t1]))
        object.__setattr__(self, "coeffs", _readonly(c))
        self._init_eval()


def _jerk_gram() -> FloatArray:
    """G[r, s] = int_0^1 B_r'''(s) B_s'''(s) ds for the quintic Hermite basis B."""
    d3 = np.asarray(_HERMITE)[:, 3:] * np.array([6.0, 24.0, 60.0])  # s^0, s^1, s^2 coeffs
    hilb = 1.0 / (np.arange(3)[:, None] + np.arange(3)[None, :] + 1.0)
    return np.asarray(d3 @ hilb @ d3.T)


def _min_jerk(
    T: FloatArray, p: FloatArray, x0: FloatArray, free: NDArray[np.bool_], periodic: bool
) -> FloatArray:
    """Fill the free rows of x0 = [v_0, a_0, v_1, a_1, ...] (per joint) by minimum jerk.

    ``T``: segment durations (scaled to mean 1), ``p``: knot positions (K, n). Known entries
    of ``x0`` are kept; each distinct free pattern is one sparse symmetric solve.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.linalg import splu

    K, M, nvar = p.shape[0], T.size, x0.shape[0]
    kv = np.arange(K) % (K - 1) if periodic else np.arange(K)
    vi = np.stack([2 * kv[:-1], 2 * kv[:-1] + 1, 2 * kv[1:], 2 * kv[1:] + 1], axis=1)  # (M, 4)
    D = np.stack([np.ones(M), T, T**2, np.ones(M), T, T**2], axis=1)
    Q = _jerk_gram()[None] * D[:, :, None] * D[:, None, :] / T[:, None, None] ** 5
    QVV, QVP = Q[:, [1, 2, 4, 5]][:, :, [1, 2, 4, 5]], Q[:, [1, 2, 4, 5]][:, :, [0, 3]]
    rows, cols = np.repeat(vi, 4, axis=1).ravel(), np.tile(vi, 4).ravel()
    H = coo_matrix((QVV.ravel(), (rows, cols)), shape=(nvar, nvar)).tocsr()
    pl = np.stack([p[:-1], p[1:]], axis=1)  # (M, 2, n)
    x = x0.copy()
    for mask in np.unique(free.T, axis=0):
        js = np.flatnonzero((mask == free.T).all(axis=1))
        f = np.flatnonzero(mask)
        if f.size:
            r = np.zeros((nvar, js.size))
            np.add.at(r, vi, QVP @ pl[:, :, js] + QVV @ x0[:, js][vi])
            try:
                lu = splu(H[f][:, f].tocsc())
            except RuntimeError as exc:
                raise TrajectoryError(
                    "free knot values are underdetermined; give at least one end velocity "
                    "or acceleration"
                ) from exc
            x[np.ix_(f, js)] = lu.solve(-r[f])
    return x


@dataclass(frozen=True, eq=False)
class QuinticSpline(_Evaluator):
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
        t = _floats("times", self.times)
        if t.ndim != 1 or t.size < 2:
            raise TrajectoryError(f"times has shape {t.shape}; give at least 2 knot times (K,)")
        _finite("times", t)
        _increasing("times", t)
        p = _floats("positions", self.positions)
        p = p[:, None] if p.ndim == 1 else p
        if p.ndim != 2 or p.shape[0] != t.size:
            raise TrajectoryError(f"positions has shape {p.shape}; expected ({t.size}, n)")
        _finite("positions", p)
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
                v, a, c = self._solve(t, p, h, vel, acc)
        except FloatingPointError as exc:
            raise _overflow(t, exc) from exc
        for name, val in (
            ("times", t),
            ("positions", p),
            ("knot_velocities", v),
            ("knot_accelerations", a),
            ("breaks", t),
            ("coeffs", c),
        ):
            object.__setattr__(self, name, _readonly(val))
        for name in ("velocities", "accelerations"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _readonly(getattr(self, name)))
        object.__setattr__(self, "t0", float(t[0]))
        self._init_eval()

    def _solve(
        self, t: FloatArray, p: FloatArray, h: float, vel: FloatArray, acc: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Knot velocities, accelerations and the coefficients (free values by min jerk)."""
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
        c = _hermite_coeffs(np.diff(t), p[:-1], v[:-1], a[:-1], p[1:], v[1:], a[1:])
        return v, a, c

    def _knot_values(self, name: str, given: Any, shape: tuple[int, ...]) -> FloatArray:
        if given is None:
            a = np.full(shape, 0.0 if self.mode == "matlab" else np.nan)
            if not self.periodic:
                a[[0, -1]] = 0.0
            return a
        a = _floats(name, given)
        a = a[:, None] if a.ndim == 1 and shape[1] == 1 else a
        if a.shape != shape:
            raise TrajectoryError(f"{name} has shape {a.shape}; expected {shape} (knots x joints)")
        _finite(name, np.where(np.isnan(a), 0.0, a))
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
        return PiecewiseQuintic(self.breaks, self.coeffs, self.periodic, self.extrapolate)


def _end_state(pc: Any) -> FloatArray:
    """Position, velocity, acceleration (3, n) at the end of a trajectory's last piece."""
    return np.asarray(np.array(_weights(pc._blist[-1] - pc._blist[-2], 2)) @ pc.coeffs[-1])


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
    return PiecewiseQuintic(b, np.concatenate([pc.coeffs for pc in pieces]), False, extrapolate)
