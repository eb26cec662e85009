"""The quintic machinery shared by :mod:`biped_pin.gait.trajectory` and
:mod:`biped_pin.gait.spline`: the Hermite basis, argument checks and the evaluator of a piecewise
quintic (``coeffs`` of shape ``(M, 6, n)``, ascending powers in local time).

In the power basis the value at a piece's far end, ``sum_k c_k h^k``, carries a rounding
error up to about ``20 eps sum_k |c_k| h^k`` (Horner's error bound, Higham, *Accuracy and
Stability of Numerical Algorithms*, 2002, section 5.1, plus the coefficients' own rounding).
That is far above the values when a piece starts with huge derivatives (a 250 jump over 1 ms
before a 9 s gap: ``sum_k |c_k| h^k = 5.4e11``, a miss of 4.4e-5 at the knot). Such a piece
(``sum_k |c_k| h^k > FAR_END * S``, S the largest knot value of that joint) is read on its
second half from ``right`` (the same quintic in powers of ``t - breaks[i+1]``), whose error
there is ``eps sum_k |r_k| |t - breaks[i+1]|^k``: zero at the knot, where the value is
``r_0``, the knot's own value when the pieces come from knot states (:func:`hermite_right`).
Every other piece is read from ``coeffs`` alone, as the compiled kernels do (same numbers);
its far end is then within ``20 eps FAR_END S < 3e-13 S`` of the knot.
"""

from __future__ import annotations

import bisect
import math
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from biped_pin.errors import TrajectoryError

__all__ = [
    "FAR_END",
    "HERMITE",
    "MAX_VALUE",
    "Evaluator",
    "Extrapolate",
    "FloatArray",
    "finite",
    "floats",
    "hermite_coeffs",
    "hermite_right",
    "increasing",
    "overflow",
    "readonly",
    "taylor_right",
    "weights",
]

FloatArray = NDArray[np.float64]
Extrapolate = Literal["hold", "raise"]

HERMITE = (
    (1.0, 0.0, 0.0, -10.0, 15.0, -6.0),
    (0.0, 1.0, 0.0, -6.0, 8.0, -3.0),
    (0.0, 0.0, 0.5, -1.5, 1.5, -0.5),
    (0.0, 0.0, 0.0, 10.0, -15.0, 6.0),
    (0.0, 0.0, 0.0, -4.0, 7.0, -3.0),
    (0.0, 0.0, 0.0, 0.5, -1.0, 0.5),
)


_HERMITE_T = np.array(HERMITE).T  # [k, r]: power k of basis function r


def floats(name: str, a: Any) -> FloatArray:
    """``a`` as a float array, or TrajectoryError naming it (text, ragged lists, complex)."""
    try:
        return np.array(a, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise TrajectoryError(
            f"{name} = {a!r} is not an array of real numbers ({exc}); give numbers"
        ) from exc


MAX_VALUE = 1e300  # bound on |q^(d)(t)|: evaluation never overflows
FAR_END = 64.0
"""A piece whose ``sum_k |c_k| h^k`` exceeds ``FAR_END`` times its joint's largest knot value
is read from its right end on its second half (module docstring)."""


def readonly(a: ArrayLike, name: str = "value") -> FloatArray:
    out = floats(name, a).copy()
    out.flags.writeable = False
    return out


def overflow(times: FloatArray, exc: Exception) -> TrajectoryError:
    with np.errstate(over="ignore"):
        gaps = np.diff(times)
    return TrajectoryError(
        f"knot times from {float(times[0])!r} to {float(times[-1])!r} s with gaps down to "
        f"{float(gaps.min())!r} s overflow the quintic coefficients ({exc}); rescale time to "
        "moderate values, without gaps many orders of magnitude apart"
    )


def finite(name: str, a: FloatArray) -> None:
    if np.isfinite(a).all():
        return
    bad = np.argwhere(~np.isfinite(a))
    if bad.size:
        idx = tuple(int(i) for i in bad[0])
        raise TrajectoryError(
            f"{name}{list(idx)} = {float(a[idx])!r} is not finite; give finite values "
            "(NaN marks a free value only in velocities/accelerations)"
        )


def increasing(name: str, t: FloatArray) -> None:
    bad = np.flatnonzero(t[1:] <= t[:-1])  # not np.diff: it overflows for |t| near 1e308
    if bad.size:
        j = int(bad[0])
        raise TrajectoryError(
            f"{name} must be strictly increasing: {name}[{j + 1}] = {float(t[j + 1])!r} <= "
            f"{name}[{j}] = {float(t[j])!r}; sort them and drop duplicates"
        )


def hermite_coeffs(T: FloatArray, *state: FloatArray) -> FloatArray:
    """Local-time coefficients (M, 6, n) from end states p0, v0, a0, p1, v1, a1 (M, n)."""
    p0, v0, a0, p1, v1, a1 = state
    Tc = T[:, None]
    y = np.stack([p0, v0 * Tc, a0 * Tc**2, p1, v1 * Tc, a1 * Tc**2], axis=1)
    b = _HERMITE_T @ y
    return np.asarray(b / T[:, None, None] ** np.arange(6)[None, :, None])


_SIGNS = (-1.0) ** np.arange(6)
_PERM = np.array([[math.perm(j, d) for j in range(6)] for d in range(6)], dtype=float)
"""``[d, j]``: the d-th derivative of ``x^j`` is ``_PERM[d, j] x^(j - d)``."""
_GAP = np.maximum(np.arange(6)[None, :] - np.arange(6)[:, None], 0)  # [d, j]: j - d (or 0)
_BINOM = np.array([[math.comb(k, j) for k in range(6)] for j in range(6)], dtype=float)


def hermite_right(T: FloatArray, *state: FloatArray) -> FloatArray:
    """The same pieces as :func:`hermite_coeffs` in powers of ``t - t1`` (M, 6, n): the
    Hermite quintic of the time-reversed piece, so ``[0] = p1``, ``[1] = v1``, ``[2] = a1 / 2``."""
    p0, v0, a0, p1, v1, a1 = state
    return hermite_coeffs(T, p1, -v1, a1, p0, -v0, a0) * _SIGNS[None, :, None]


def taylor_right(T: FloatArray, coeffs: FloatArray) -> FloatArray:
    """``coeffs`` (M, 6, n) re-expanded about each piece's right end (durations ``T`` (M,)):
    ``r_j = sum_{k >= j} C(k, j) c_k T^(k - j)``."""
    with np.errstate(over="ignore", invalid="ignore"):
        shift = _BINOM[None] * (T[:, None] ** np.arange(6))[:, _GAP]  # (M, j, k)
        return np.asarray(shift @ coeffs)


def weights(u: float, derivatives: int) -> list[list[float]]:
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


class Evaluator:
    """Evaluation shared by every trajectory class (needs ``breaks`` and ``coeffs``)."""

    breaks: FloatArray
    coeffs: FloatArray
    periodic: bool
    extrapolate: Extrapolate
    _rc: FloatArray  # (M, 6, n): the pieces in powers of t - breaks[i+1]
    _blist: list[float]
    _half: list[float]  # [s] where a piece's right expansion takes over (inf: never)
    _half_a: FloatArray  # the same as an array

    def _init_eval(self, right: FloatArray | None = None) -> None:
        """Checks and lookup lists; ``right``: the pieces about their right ends (None: from
        ``coeffs`` by :func:`taylor_right`, as accurate as ``coeffs`` at the right ends)."""
        if self.extrapolate not in ("hold", "raise"):
            raise TrajectoryError(f"extrapolate={self.extrapolate!r}; use 'hold' or 'raise'")
        T = np.diff(self.breaks)
        rc = taylor_right(T, self.coeffs) if right is None else right
        with np.errstate(over="ignore", invalid="ignore"):
            # |q^(d)| <= sum_k perm(k + d, d) |c_(k+d)| T^k on each piece, from either end:
            # every value and derivative stays a finite float
            weight = _PERM[None] * (T[:, None] ** np.arange(6))[:, _GAP]  # (M, d, j)
            bound = weight @ np.abs(np.concatenate([self.coeffs, rc], axis=2))
        if not np.all(bound < MAX_VALUE):
            big = float(np.abs(self.coeffs).max())
            raise TrajectoryError(
                f"the curve or its derivatives exceed {MAX_VALUE:g} (coefficients up to "
                f"{big!r}): the values or the time scale are too large; rescale them"
            )
        object.__setattr__(self, "_rc", readonly(rc, "right coefficients"))
        object.__setattr__(self, "_blist", self.breaks.tolist())
        with np.errstate(over="ignore", invalid="ignore"):
            size = bound[:, 0]  # (M, 2n): sum_k |c_k| T^k from the left, then from the right
            knot = np.maximum(np.abs(self.coeffs[:, 0]), np.abs(rc[:, 0])).max(axis=0)  # (n,)
            far = (size[:, : knot.size] > FAR_END * knot).any(axis=1)
        half = readonly(np.where(far, 0.5 * T, np.inf))
        object.__setattr__(self, "_half_a", half)
        object.__setattr__(self, "_half", half.tolist())

    def _tables(self) -> FloatArray:
        """(6, 2M, 6, n): coefficients of the d-th derivative, left pieces then right ones
        (built on the first vectorised call)."""
        dc: FloatArray | None = self.__dict__.get("_dc")
        if dc is None:
            both = np.concatenate([self.coeffs, self._rc])
            dc = np.zeros((6, *both.shape))
            with np.errstate(over="ignore", invalid="ignore"):
                for d in range(6):
                    dc[d, :, : 6 - d] = both[:, d:] * _PERM[d, d:][None, :, None]
            dc.flags.writeable = False
            object.__setattr__(self, "_dc", dc)
        return dc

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
        ta = floats("evaluation time t", t)
        tw, held = self._map_time(ta.ravel())
        m = len(self._blist) - 1
        i = np.clip(np.searchsorted(self.breaks, tw, side="right") - 1, 0, m - 1)
        tau = tw - self.breaks[i]
        right = tau > self._half_a[i]  # an ill-conditioned piece's second half
        tau = np.where(right, tw - self.breaks[i + 1], tau)[:, None]
        i = i + m * right
        out = []
        tables = self._tables()
        for d in range(derivatives + 1):
            c = tables[d][i]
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
        if t - b[i] > self._half[i]:
            res = np.array(weights(t - b[i + 1], derivatives)) @ self._rc[i]
        else:
            res = np.array(weights(t - b[i], derivatives)) @ self.coeffs[i]
        if held:
            res[1:] = 0.0
        return tuple(res)
