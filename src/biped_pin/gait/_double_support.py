"""The belt reference's double-support lift (:func:`biped_pin.gait.treadmill.adapt_to_belt`,
``double_support``): the trailing leg's metatarsal head raised by a share of its gap to the
leading heel, its horizontal position kept (docs/environment.md, "The feet in double
support")."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from biped_pin.gait._leg_chain import Leg, perp, point, rot, smooth
from biped_pin.gait.normative import GaitReference
from biped_pin.model.joint_map import SIDES

__all__ = [
    "CROSS_BAND",
    "FD",
    "TRANSITION_FALL",
    "TRANSITION_RISE",
    "double_support_lift",
    "gaps",
    "lift",
    "lifted",
    "mtp_chain",
    "transition_lift",
    "transition_strikes",
    "window",
]

FloatArray = NDArray[np.float64]

FD = 1e-4
"""Central-difference step [s] of the lifted angles' velocity and acceleration."""
CROSS_BAND = 0.01
"""Half-width [fraction of the cycle] of the double-support lift's fade about the crossing."""
TRANSITION_RISE = 0.1
"""Fade-in [fraction of the cycle] of a rest transition's lift before the leading heel strike
(in the transitions the leading foot is already near the belt there: gap 0.8-10 mm)."""
TRANSITION_FALL = 0.1
"""Fade-out [fraction of the cycle] of a rest transition's lift after the feet cross: the
trailing foot, no longer held at the leading heel's height, unloads gradually (measured on
the shipped gait, frictionless belt: over 0.01 of the cycle it unloads abruptly, the swing
knee 121 N m and RK4's energy residual 130 times larger; over 0.1, 73 N m, the steady
cycles' 87)."""


def window(u: FloatArray, rise: tuple[float, float], fall: tuple[float, float]) -> FloatArray:
    """C2 window (3, N) of leg phase u [fraction]: 0 before ``rise[0]``, a quintic smoothstep
    to 1 at ``rise[1]``, 1 up to ``fall[0]``, down to 0 at ``fall[1]``; derivatives per
    phase."""
    up = smooth((u - rise[0]) / (rise[1] - rise[0]))
    dn = smooth((fall[1] - u) / (fall[1] - fall[0]))
    ku, kd = 1.0 / (rise[1] - rise[0]), 1.0 / (fall[1] - fall[0])
    return np.stack([
        up[0] * dn[0],
        ku * up[1] * dn[0] - kd * up[0] * dn[1],
        ku * ku * up[2] * dn[0] - 2 * ku * kd * up[1] * dn[1] + kd * kd * up[0] * dn[2],
    ])  # fmt: skip


def gaps(ref: GaitReference, legs: dict[str, Leg], t: FloatArray, q: FloatArray,
          v: FloatArray, a: FloatArray) -> dict[str, FloatArray]:  # fmt: skip
    """Per side, the other leg's heel height minus this leg's metatarsal head height and
    their two time derivatives (3, N) [m, m/s, m/s^2] at the states q, v, a (N, nq)."""
    out = {}
    for side, leg in legs.items():
        other = legs[SIDES[1 - SIDES.index(side)]]
        mine, heel = (point(g, q[:, list(g.idx)], v[:, list(g.idx)], a[:, list(g.idx)], c)
                      for g, c in ((leg, leg.mtp), (other, other.heel)))  # fmt: skip
        out[side] = np.stack([heel[k][:, 1] - mine[k][:, 1] for k in range(3)])
    return out


def double_support_lift(ref: GaitReference, legs: dict[str, Leg], t: FloatArray, q: FloatArray,
                    v: FloatArray, a: FloatArray, fade: FloatArray, share: float,
                    lead_in: float) -> dict[str, FloatArray]:  # fmt: skip
    """The trailing leg's lift h, h', h'' (3, N) [m, m/s, m/s^2] per side (module
    docstring): ``share`` of the gap between the leading heel and its metatarsal head, from
    the leading heel strike to where the two cross, faded in over ``lead_in`` [fraction]
    before the strike and out over +-``CROSS_BAND`` about the crossing; q, v, a the
    belt-adapted states at t."""
    T = ref.period
    gap_of = gaps(ref, legs, t, q, v, a)
    phase = {"right": np.mod((t - ref.cycle_start) / T, 1.0)}
    phase["left"] = np.mod(phase["right"] - ref.phase_shift, 1.0)
    strike = {"right": ref.phase_shift, "left": 1.0 - ref.phase_shift}
    # the steady right cycles (the gait is symmetric): the gap at the strike and the crossing
    u, gap = phase["right"], gap_of["right"]
    steady = np.flatnonzero((fade[0] == 1.0) & (u >= strike["right"]) & (u < 0.95))
    steady = steady[np.argsort(u[steady], kind="stable")]
    anchor = gap[:, steady[0]]
    neg = np.flatnonzero(gap[0, steady] <= 0.0)
    if anchor[0] <= 0.0 or neg.size == 0:  # the feet already agree: nothing to lift
        return {side: np.zeros((3, t.size)) for side in SIDES}
    k0, k1 = steady[neg[0] - 1], steady[neg[0]]
    cross = u[k0] - gap[0, k0] * (u[k1] - u[k0]) / (gap[0, k1] - gap[0, k0])
    out = {}
    for side in SIDES:
        u, gap = phase[side], gap_of[side].copy()
        # before the strike the other foot swings: the gap there is its Taylor extension at
        # the strike (orders 1 and 2 fading over CROSS_BAND), so the lift is C2 at the strike
        before = u < strike[side]
        tau = (u[before] - strike[side]) * T
        tg = CROSS_BAND * T
        g0, g1, g2 = smooth(np.abs(tau) / tg)
        g = (1.0 - g0, g1 / tg, -g2 / tg**2)  # tau < 0: d|tau|/dtau = -1
        poly = (anchor[1] * tau + 0.5 * anchor[2] * tau**2, anchor[1] + anchor[2] * tau,
                anchor[2])  # fmt: skip
        gap[:, before] = np.stack([
            anchor[0] + g[0] * poly[0],
            g[1] * poly[0] + g[0] * poly[1],
            g[2] * poly[0] + 2 * g[1] * poly[1] + g[0] * poly[2],
        ])  # fmt: skip
        rise = (strike[side] - lead_in, strike[side])
        w = window(u, rise, (cross - CROSS_BAND, cross + CROSS_BAND))
        w[1] /= T
        w[2] /= T * T
        # strikes of the cycles only: a rest transition's strike has its own lift
        # (transition_lift); the window spans less than a cycle about its strike
        t_strike = t - (u - strike[side]) * T
        w *= (t_strike > ref.cycle_start - 1e-9 * T) & (t_strike < ref.cycle_end + 1e-9 * T)
        f = share * np.stack([  # the rest transitions' fade times the window
            fade[0] * w[0], fade[1] * w[0] + fade[0] * w[1],
            fade[2] * w[0] + 2 * fade[1] * w[1] + fade[0] * w[2],
        ])  # fmt: skip
        out[side] = np.stack([
            f[0] * gap[0], f[1] * gap[0] + f[0] * gap[1],
            f[2] * gap[0] + 2 * f[1] * gap[1] + f[0] * gap[2],
        ])  # fmt: skip
    return out


def transition_strikes(ref: GaitReference) -> list[tuple[float, str]]:
    """Heel strikes inside the rest transitions (the reference's fade strictly between 0 and
    1): (time [s], the striking side), in time order."""
    T, out = ref.period, []
    eps = 1e-9 * T
    n = math.ceil(ref.transition_time / T) + 1
    for side, shift in (("right", 0.0), ("left", ref.phase_shift)):
        for k in range(-n, ref.cycles + n + 1):
            ts = ref.cycle_start + (k + shift) * T
            start = ref.t0 + eps < ts < ref.cycle_start - eps
            if start or ref.cycle_end + eps < ts < ref.t_end - eps:
                out.append((ts, side))
    return sorted(out)


def transition_lift(ref: GaitReference, legs: dict[str, Leg], t: FloatArray, q: FloatArray,
                    v: FloatArray, a: FloatArray, share: float
                    ) -> dict[str, FloatArray]:  # fmt: skip
    """The rest transitions' lift h, h', h'' (3, N) [m, m/s, m/s^2] per side: at each heel
    strike inside a transition (:func:`transition_strikes`) the trailing leg's metatarsal head
    raised by ``share`` of its gap to the leading heel, the window rising over
    :data:`TRANSITION_RISE` of a cycle before the strike and falling over
    :data:`TRANSITION_FALL` after the two cross (the gap's first zero after the strike), so
    the body is lowered onto both feet before the trailing one lifts off; q, v, a the
    belt-adapted states at t (sorted)."""
    T = ref.period
    gap_of = gaps(ref, legs, t, q, v, a)
    out = {side: np.zeros((3, t.size)) for side in SIDES}
    for ts, leading in transition_strikes(ref):
        trailing = SIDES[1 - SIDES.index(leading)]
        gap = gap_of[trailing]
        after = np.flatnonzero((t > ts) & (gap[0] <= 0.0))
        if after.size == 0 or after[0] == 0:
            continue  # the feet never cross after the strike: nothing to hand over
        k1 = int(after[0])
        k0 = k1 - 1
        cross = t[k0] - gap[0, k0] * (t[k1] - t[k0]) / (gap[0, k1] - gap[0, k0])
        w = window(t, (ts - TRANSITION_RISE * T, ts), (cross, cross + TRANSITION_FALL * T))
        out[trailing] += share * np.stack([
            w[0] * gap[0], w[1] * gap[0] + w[0] * gap[1],
            w[2] * gap[0] + 2 * w[1] * gap[1] + w[0] * gap[2],
        ])  # fmt: skip
    return out


def mtp_chain(leg: Leg, x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Metatarsal head from the hip (N, 2) [m] and its Jacobian (N, 2, 3) in hip, knee,
    ankle at leg angles x (N, 3) [rad]."""
    r1, r2 = rot(x[:, 0], leg.d1), rot(x[:, 0] + x[:, 1], leg.d2)
    r3 = rot(x.sum(1), leg.mtp)
    return r1 + r2 + r3, np.stack([perp(r1 + r2 + r3), perp(r2 + r3), perp(r3)], -1)


def lifted(leg: Leg, x0: FloatArray, h: FloatArray) -> FloatArray:
    """Leg angles (N, 3) [rad] with the metatarsal head raised by h (N,) [m] from its place at
    x0 (N, 3): the change J0^T lam along the rows of the Jacobian J0 at x0 (the smallest
    change to first order), lam by Newton."""
    p0, jac0 = mtp_chain(leg, x0)
    target = p0.copy()
    target[:, 1] += h
    rows = np.swapaxes(jac0, 1, 2)  # (N, 3, 2)
    lam = np.zeros((x0.shape[0], 2))
    for _ in range(40):
        x = x0 + (rows @ lam[..., None])[..., 0]
        p, jac = mtp_chain(leg, x)
        res = target - p
        if np.abs(res).max() < 1e-14:
            break
        lam += np.linalg.solve(jac @ rows, res[..., None])[..., 0]
    return x0 + (rows @ lam[..., None])[..., 0]


def lift(leg: Leg, t: FloatArray, q: FloatArray, v: FloatArray, a: FloatArray, h: FloatArray,
         belt_spline: Callable[[FloatArray], Sequence[FloatArray]]) -> None:  # fmt: skip
    """Raise the metatarsal head of ``leg`` by h (3, N) [m] (h, h', h'') in place, its
    horizontal position kept (so its velocity along the belt too): :func:`lifted`; velocity
    and acceleration by central differences (step ``FD``) of the lifted angles of the
    belt-adapted curve ``belt_spline``."""
    on = np.flatnonzero(h[0] != 0.0)
    if on.size == 0:
        return
    i = np.array(leg.idx, dtype=np.intp)
    e = FD
    x = []
    for s in (-1.0, 0.0, 1.0):
        q0 = np.asarray(belt_spline(t[on] + s * e)[0])[:, i]
        hs = h[0, on] + s * e * h[1, on] + 0.5 * (s * e) ** 2 * h[2, on]
        x.append(lifted(leg, q0, hs))
    q[np.ix_(on, i)] = x[1]
    v[np.ix_(on, i)] = (x[2] - x[0]) / (2 * e)
    a[np.ix_(on, i)] = (x[2] - 2 * x[1] + x[0]) / (e * e)
