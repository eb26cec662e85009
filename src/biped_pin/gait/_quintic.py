"""The quintic machinery shared by :mod:`biped_pin.gait.trajectory` and
:mod:`biped_pin.gait.spline`: the Hermite basis, argument checks and the evaluator of a piecewise
quintic (``coeffs`` of shape ``(M, 6, n)``, ascending powers in local time).

The evaluator reads each piece from its nearer end: ``coeffs`` in ``t - breaks[i]`` on the first
half, ``right`` (the same quintic in powers of ``t - breaks[i+1]``) on the second. In the power
basis, the value at the far end ``sum_k c_k h^k`` carries a rounding error of about
``eps sum_k |c_k| h^k`` (Horner's error bound: Higham, *Accuracy and Stability of Numerical
Algorithms*, 2002, section 5.1), which is far above the value
itself when a piece starts with huge derivatives (a 250 jump over 1 ms before a 9 s gap:
``sum_k |c_k| h^k ~ 3e11``, a miss of 4e-5 at the knot). From the nearer end the error is
``eps sum_k |r_k| |t - breaks[i+1]|^k``: zero at the knot, where the value is ``r_0``, the
knot's own value when the pieces come from knot states (:func:`hermite_right`).
"""

from __future__ import annotations

import bisect
import math
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from biped_pin.errors import TrajectoryError

__all__ = [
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


def floats(name: str, a: Any) -> FloatArray:
    """``a`` as a float array, or TrajectoryError naming it (text, ragged lists, complex)."""
    try:
        return np.array(a, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise TrajectoryError(
            f"{name} = {a!r} is not an array of real numbers ({exc}); give numbers"
        ) from exc


MAX_VALUE = 1e300  # bound on |q^(d)(t)|: evaluation never overflows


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
    b = np.einsum("rk,mrn->mkn", np.asarray(HERMITE), y)
    return np.asarray(b / T[:, None, None] ** np.arange(6)[None, :, None])


_SIGNS = (-1.0) ** np.arange(6)


def hermite_right(T: FloatArray, *state: FloatArray) -> FloatArray:
    """The same pieces as :func:`hermite_coeffs` in powers of ``t - t1`` (M, 6, n): the
    Hermite quintic of the time-reversed piece, so ``[0] = p1``, ``[1] = v1``, ``[2] = a1 / 2``."""
    p0, v0, a0, p1, v1, a1 = state
    return hermite_coeffs(T, p1, -v1, a1, p0, -v0, a0) * _SIGNS[None, :, None]


def taylor_right(T: FloatArray, coeffs: FloatArray) -> FloatArray:
    """``coeffs`` (M, 6, n) re-expanded about each piece's right end (durations ``T`` (M,)):
    ``r_j = sum_{k >= j} C(k, j) c_k T^(k - j)``."""
    k = np.arange(6)
    binom = np.array([[math.comb(int(b), int(a)) for b in k] for a in k], dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        power = T[:, None, None] ** np.maximum(k[None, :] - k[:, None], 0)[None]
        shift = np.where(k[None, :] >= k[:, None], binom, 0.0)[None] * power  # (M, j, k)
        return np.asarray(np.einsum("mjk,mkn->mjn", shift, coeffs))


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
    _dc: FloatArray  # (6, 2M, 6, n): coefficients of the d-th derivative, left then right
    _rc: FloatArray  # (M, 6, n): the pieces in powers of t - breaks[i+1]
    _blist: list[float]
    _half: list[float]  # half the length of each piece [s]

    def _init_eval(self, right: FloatArray | None = None) -> None:
        """Derivative tables; ``right``: the pieces about their right ends (None: from
        ``coeffs`` by :func:`taylor_right`, as accurate as ``coeffs`` at the right ends)."""
        if self.extrapolate not in ("hold", "raise"):
            raise TrajectoryError(f"extrapolate={self.extrapolate!r}; use 'hold' or 'raise'")
        T = np.diff(self.breaks)
        rc = taylor_right(T, self.coeffs) if right is None else right
        both = np.concatenate([self.coeffs, rc])
        dc = np.zeros((6, *both.shape))
        with np.errstate(over="ignore", invalid="ignore"):
            for d in range(6):
                fac = np.array([math.perm(j + d, d) for j in range(6 - d)], dtype=float)
                dc[d, :, : 6 - d] = both[:, d:] * fac[None, :, None]
            # |q^(d)| <= sum_k |c_dk| T^k on each piece: every value stays a finite float
            powers = np.tile(T, 2)[:, None] ** np.arange(6)
            bound = np.einsum("dmkn,mk->dmn", np.abs(dc), powers)
        if not np.all(bound < MAX_VALUE):
            big = float(np.abs(self.coeffs).max())
            raise TrajectoryError(
                f"the curve or its derivatives exceed {MAX_VALUE:g} (coefficients up to "
                f"{big!r}): the values or the time scale are too large; rescale them"
            )
        dc.flags.writeable = False
        object.__setattr__(self, "_dc", dc)
        object.__setattr__(self, "_rc", readonly(rc, "right coefficients"))
        object.__setattr__(self, "_blist", [float(b) for b in self.breaks])
        object.__setattr__(self, "_half", [float(h) for h in 0.5 * T])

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
        right = tau > 0.5 * (self.breaks[i + 1] - self.breaks[i])  # the nearer end's expansion
        tau = np.where(right, tw - self.breaks[i + 1], tau)[:, None]
        i = i + m * right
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
        if t - b[i] > self._half[i]:
            res = np.array(weights(t - b[i + 1], derivatives)) @ self._rc[i]
        else:
            res = np.array(weights(t - b[i], derivatives)) @ self.coeffs[i]
        if held:
            res[1:] = 0.0
        return tuple(res)
