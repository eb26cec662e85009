"""Numba kernels: closed-form leg dynamics, quintic reference, controller, RK4, recording.

Everything in the time loop is compiled (``cache=True``: compiled once per machine, loaded
from ``__pycache__`` afterwards). The arithmetic mirrors the Pinocchio path of
:func:`biped_pin.simulate` operation by operation (RK4 stages, clipping, ZOH ticks, the
sample definitions of ``_assemble``), so both give the same trajectory to rounding.

Inputs are bundled in three tuples (model joint order, n = 6):

* ``mo = (P, idx, offset)``: packed leg constants (2, 12), q indices (2, 3) and the potential
  offset [J] (:class:`~biped_pin.fast.planar.PlanarBiped`);
* ``re = (breaks, coeffs, periodic)``: the piecewise-quintic reference, breaks (M+1,) [s] and
  local-time coeffs (M, 6, 6);
* ``co = (kind, Kp, Kv, lim, diag)``: controller code, gains (6, 6), torque limits (6,) [N m]
  (inf: none), and whether both gains are diagonal (a shortcut with identical results).

The state and every intermediate live in rows of one (_NW, 6) workspace ``W``; ``Mp`` (2, 6)
packs each leg's symmetric 3x3 M as ``m11 m12 m13 m22 m23 m33``. Rows are addressed by index,
never sliced, so the hot loop creates no array views.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "COMPUTED_TORQUE",
    "NW",
    "PD",
    "PD_GRAVITY",
    "R1_KIN",
    "R1_POT",
    "R1_T",
    "R1_V",
    "R1_VDOT",
    "W_A1",
    "W_AD",
    "W_E",
    "W_Q",
    "W_QD",
    "W_SAT",
    "W_TAU",
    "W_TREF",
    "W_V",
    "W_VD",
    "bad_joint",
    "finish",
    "law_at",
    "potential",
    "run_chunk",
    "sample",
    "stage1",
    "state_in",
    "terms",
    "unpack_mass",
    "workspace",
]

PD_GRAVITY, PD, COMPUTED_TORQUE = 0, 1, 2
"""Controller codes of the kernels (``BoundController.kind`` pd-gravity, pd, computed-torque)."""

# Rows of the (_NW, 6) workspace; W[_TREF, 0] is the time of the reference in _QD.._AD.
_Q, _V, _QD, _VD, _AD, _E, _DE, _Y, _RAW, _TAU, _SAT, _H, _G, _RHS = range(14)
_A1, _A2, _A3, _A4, _Q2, _V2, _Q3, _V3, _Q4, _V4, _TREF, _CS = range(14, 26)
_NW = 26
W_Q, W_V, W_QD, W_VD, W_AD, W_E, W_TAU, W_SAT, W_A1 = _Q, _V, _QD, _VD, _AD, _E, _TAU, _SAT, _A1
W_TREF, NW = _TREF, _NW
# Rows of the (9, N, 6) and (5, N) recording arrays.
R6_Q, R6_V, R6_A, R6_TAU, R6_QD, R6_VD, R6_AD, R6_E, R6_P = range(9)
R1_T, R1_V, R1_VDOT, R1_KIN, R1_POT = range(5)


def unpack_mass(m: np.ndarray) -> np.ndarray:
    """A leg's 3x3 M [kg m^2] from its packed row ``m11 m12 m13 m22 m23 m33``."""
    return np.array([[m[0], m[1], m[2]], [m[1], m[3], m[4]], [m[2], m[4], m[5]]])


def workspace() -> tuple[np.ndarray, np.ndarray]:
    """Fresh (W, Mp) work arrays (no reference cached yet)."""
    W = np.zeros((_NW, 6))
    W[_TREF, :] = np.nan
    return W, np.zeros((2, 6))


@njit(cache=True, error_model="numpy")
def _terms(P, idx, W, rq, rv, Mp):
    """M(q) into Mp, C(q, v) v into W[_H], g(q) into W[_G] (q = W[rq], v = W[rv])."""
    for leg in range(2):
        i1, i2, i3 = idx[leg, 0], idx[leg, 1], idx[leg, 2]
        s1, c1 = math.sin(W[rq, i1]), math.cos(W[rq, i1])
        s2, c2 = math.sin(W[rq, i2]), math.cos(W[rq, i2])
        s3, c3 = math.sin(W[rq, i3]), math.cos(W[rq, i3])
        c23 = c2 * c3 - s2 * s3
        s23 = s2 * c3 + c2 * s3
        s12 = s1 * c2 + c1 * s2
        c12 = c1 * c2 - s1 * s2
        s123 = s12 * c3 + c12 * s3
        W[_CS, 3 * leg] = c1
        W[_CS, 3 * leg + 1] = c12
        W[_CS, 3 * leg + 2] = c12 * c3 - s12 * s3
        A, B, D = P[leg, 3], P[leg, 4], P[leg, 5]
        Mp[leg, 0] = P[leg, 0] + 2.0 * A * c2 + 2.0 * B * c3 + 2.0 * D * c23 + P[leg, 9]
        Mp[leg, 1] = P[leg, 1] + A * c2 + 2.0 * B * c3 + D * c23
        Mp[leg, 2] = P[leg, 2] + B * c3 + D * c23
        Mp[leg, 3] = P[leg, 1] + 2.0 * B * c3 + P[leg, 10]
        Mp[leg, 4] = P[leg, 2] + B * c3
        Mp[leg, 5] = P[leg, 2] + P[leg, 11]
        d1, d2, d3 = W[rv, i1], W[rv, i2], W[rv, i3]
        d12 = d1 + d2
        d123 = d12 + d3
        h2 = A * s2 + D * s23
        h3 = B * s3 + D * s23
        b3 = B * s3
        W[_H, i1] = (-h2 * d2 - h3 * d3) * d1 + (-h2 * d12 - h3 * d3) * d2 - h3 * d123 * d3
        W[_H, i2] = (h2 * d1 - b3 * d3) * d1 - b3 * d3 * d2 - b3 * d123 * d3
        W[_H, i3] = (h3 * d1 + b3 * d2) * d1 + b3 * d12 * d2
        g3 = P[leg, 8] * s123
        g2 = P[leg, 7] * s12 + g3
        W[_G, i3] = g3
        W[_G, i2] = g2
        W[_G, i1] = P[leg, 6] * s1 + g2


@njit(cache=True, error_model="numpy")
def _potential(P, idx, offset, W, rq):
    u = offset
    for leg in range(2):
        a1 = W[rq, idx[leg, 0]]
        a2 = a1 + W[rq, idx[leg, 1]]
        a3 = a2 + W[rq, idx[leg, 2]]
        u -= P[leg, 6] * math.cos(a1) + P[leg, 7] * math.cos(a2) + P[leg, 8] * math.cos(a3)
    return u


@njit(cache=True, error_model="numpy")
def _solve(idx, Mp, W, rr, ro):
    """W[ro] = M^-1 W[rr], per leg by an LDL^T factorisation of the 3x3 block."""
    for leg in range(2):
        i1, i2, i3 = idx[leg, 0], idx[leg, 1], idx[leg, 2]
        d1 = Mp[leg, 0]
        l21 = Mp[leg, 1] / d1
        l31 = Mp[leg, 2] / d1
        d2 = Mp[leg, 3] - l21 * Mp[leg, 1]
        l32 = (Mp[leg, 4] - l31 * Mp[leg, 1]) / d2
        d3 = Mp[leg, 5] - l31 * Mp[leg, 2] - l32 * l32 * d2
        y1 = W[rr, i1]
        y2 = W[rr, i2] - l21 * y1
        y3 = W[rr, i3] - l31 * y1 - l32 * y2
        x3 = y3 / d3
        x2 = y2 / d2 - l32 * x3
        W[ro, i3] = x3
        W[ro, i2] = x2
        W[ro, i1] = y1 / d1 - l21 * x2 - l31 * x3


@njit(cache=True, error_model="numpy")
def _mul_mass(idx, Mp, W, rx, ro):
    """W[ro] = M W[rx]."""
    for leg in range(2):
        i1, i2, i3 = idx[leg, 0], idx[leg, 1], idx[leg, 2]
        x1, x2, x3 = W[rx, i1], W[rx, i2], W[rx, i3]
        W[ro, i1] = Mp[leg, 0] * x1 + Mp[leg, 1] * x2 + Mp[leg, 2] * x3
        W[ro, i2] = Mp[leg, 1] * x1 + Mp[leg, 3] * x2 + Mp[leg, 4] * x3
        W[ro, i3] = Mp[leg, 2] * x1 + Mp[leg, 4] * x2 + Mp[leg, 5] * x3


@njit(cache=True, error_model="numpy")
def _reference(breaks, coeffs, periodic, t, W, hint):
    """Reference q, v, a at t [s] into W[_QD.._AD]; returns the segment (the next hint).

    Periodic curves wrap modulo the period, others hold the end position with zero
    derivatives (``extrapolate="hold"``), as :mod:`biped_pin.trajectory` does.
    """
    W[_TREF, 0] = t
    nb = breaks.shape[0]
    lo, hi = breaks[0], breaks[nb - 1]
    held = False
    if not (lo <= t <= hi):
        if periodic:
            t = lo + (t - lo) % (hi - lo)
        else:
            held = True
            t = lo if t < lo else hi
    i = hint
    if not ((i == 0 or breaks[i] <= t) and (i == nb - 2 or t < breaks[i + 1])):
        a, b = 0, nb - 1  # bisect_right(breaks, t) - 1, clipped to [0, nb - 2]
        while a < b:
            mid = (a + b) // 2
            if t < breaks[mid]:
                b = mid
            else:
                a = mid + 1
        i = min(max(a - 1, 0), nb - 2)
    u = t - breaks[i]
    for j in range(coeffs.shape[2]):
        c0, c1, c2 = coeffs[i, 0, j], coeffs[i, 1, j], coeffs[i, 2, j]
        c3, c4, c5 = coeffs[i, 3, j], coeffs[i, 4, j], coeffs[i, 5, j]
        W[_QD, j] = c0 + u * (c1 + u * (c2 + u * (c3 + u * (c4 + u * c5))))
        if held:
            W[_VD, j] = 0.0
            W[_AD, j] = 0.0
        else:
            W[_VD, j] = c1 + u * (2.0 * c2 + u * (3.0 * c3 + u * (4.0 * c4 + u * 5.0 * c5)))
            W[_AD, j] = 2.0 * c2 + u * (6.0 * c3 + u * (12.0 * c4 + u * 20.0 * c5))
    return i


@njit(cache=True, error_model="numpy")
def _law(idx, kind, Kp, Kv, lim, diag, Mp, W, rq, rv):
    """Controller torque at state (W[rq], W[rv]) and the reference in W[_QD.._AD] (terms
    computed): raw W[_RAW], clipped W[_TAU], saturated flags W[_SAT] (1 where |raw| > lim)."""
    for i in range(6):
        W[_E, i] = W[_QD, i] - W[rq, i]
        W[_DE, i] = W[_VD, i] - W[rv, i]
    for i in range(6):
        if diag:
            pe = Kp[i, i] * W[_E, i]
            de = Kv[i, i] * W[_DE, i]
        else:
            pe = 0.0
            de = 0.0
            for j in range(6):
                pe += Kp[i, j] * W[_E, j]
                de += Kv[i, j] * W[_DE, j]
        if kind == COMPUTED_TORQUE:
            W[_Y, i] = W[_AD, i] + de + pe
        elif kind == PD_GRAVITY:
            W[_RAW, i] = pe + de + W[_G, i]
        else:
            W[_RAW, i] = pe + de
    if kind == COMPUTED_TORQUE:
        _mul_mass(idx, Mp, W, _Y, _RAW)
        for i in range(6):
            W[_RAW, i] = W[_RAW, i] + W[_H, i] + W[_G, i]
    for i in range(6):
        raw = W[_RAW, i]
        W[_TAU, i] = min(max(raw, -lim[i]), lim[i])
        W[_SAT, i] = 1.0 if abs(raw) > lim[i] else 0.0


@njit(cache=True, inline="always", error_model="numpy")
def _leg_stage(P, idx, leg, kind, Kp, Kv, lim, tick, W, Mp, rq, rv, ro):
    """One leg of a stage with diagonal gains, in registers: terms, law (when ``tick``),
    clipping and the LDL^T solve; the sample quantities are stored when ro == _A1."""
    i1, i2, i3 = idx[leg, 0], idx[leg, 1], idx[leg, 2]
    x1, x2, x3 = W[rq, i1], W[rq, i2], W[rq, i3]
    d1, d2, d3 = W[rv, i1], W[rv, i2], W[rv, i3]
    s1, c1 = math.sin(x1), math.cos(x1)
    s2, c2 = math.sin(x2), math.cos(x2)
    s3, c3 = math.sin(x3), math.cos(x3)
    c23 = c2 * c3 - s2 * s3
    s23 = s2 * c3 + c2 * s3
    s12 = s1 * c2 + c1 * s2
    c12 = c1 * c2 - s1 * s2
    s123 = s12 * c3 + c12 * s3
    A, B, D = P[leg, 3], P[leg, 4], P[leg, 5]
    m11 = P[leg, 0] + 2.0 * A * c2 + 2.0 * B * c3 + 2.0 * D * c23 + P[leg, 9]
    m12 = P[leg, 1] + A * c2 + 2.0 * B * c3 + D * c23
    m13 = P[leg, 2] + B * c3 + D * c23
    m22 = P[leg, 1] + 2.0 * B * c3 + P[leg, 10]
    m23 = P[leg, 2] + B * c3
    m33 = P[leg, 2] + P[leg, 11]
    d12 = d1 + d2
    d123 = d12 + d3
    h2 = A * s2 + D * s23
    h3 = B * s3 + D * s23
    b3 = B * s3
    hh1 = (-h2 * d2 - h3 * d3) * d1 + (-h2 * d12 - h3 * d3) * d2 - h3 * d123 * d3
    hh2 = (h2 * d1 - b3 * d3) * d1 - b3 * d3 * d2 - b3 * d123 * d3
    hh3 = (h3 * d1 + b3 * d2) * d1 + b3 * d12 * d2
    g3 = P[leg, 8] * s123
    g2 = P[leg, 7] * s12 + g3
    g1 = P[leg, 6] * s1 + g2
    if tick:
        e1, e2, e3 = W[_QD, i1] - x1, W[_QD, i2] - x2, W[_QD, i3] - x3
        f1, f2, f3 = W[_VD, i1] - d1, W[_VD, i2] - d2, W[_VD, i3] - d3
        p1, p2, p3 = Kp[i1, i1] * e1, Kp[i2, i2] * e2, Kp[i3, i3] * e3
        v1, v2, v3 = Kv[i1, i1] * f1, Kv[i2, i2] * f2, Kv[i3, i3] * f3
        if kind == COMPUTED_TORQUE:
            y1 = W[_AD, i1] + v1 + p1
            y2 = W[_AD, i2] + v2 + p2
            y3 = W[_AD, i3] + v3 + p3
            r1 = m11 * y1 + m12 * y2 + m13 * y3 + hh1 + g1
            r2 = m12 * y1 + m22 * y2 + m23 * y3 + hh2 + g2
            r3 = m13 * y1 + m23 * y2 + m33 * y3 + hh3 + g3
        elif kind == PD_GRAVITY:
            r1, r2, r3 = p1 + v1 + g1, p2 + v2 + g2, p3 + v3 + g3
        else:
            r1, r2, r3 = p1 + v1, p2 + v2, p3 + v3
        t1 = min(max(r1, -lim[i1]), lim[i1])
        t2 = min(max(r2, -lim[i2]), lim[i2])
        t3 = min(max(r3, -lim[i3]), lim[i3])
        if ro == _A1:
            W[_TAU, i1], W[_TAU, i2], W[_TAU, i3] = t1, t2, t3
            W[_SAT, i1] = 1.0 if abs(r1) > lim[i1] else 0.0
            W[_SAT, i2] = 1.0 if abs(r2) > lim[i2] else 0.0
            W[_SAT, i3] = 1.0 if abs(r3) > lim[i3] else 0.0
    else:
        t1, t2, t3 = W[_TAU, i1], W[_TAU, i2], W[_TAU, i3]
    if ro == _A1:
        Mp[leg, 0], Mp[leg, 1], Mp[leg, 2] = m11, m12, m13
        Mp[leg, 3], Mp[leg, 4], Mp[leg, 5] = m22, m23, m33
        W[_G, i1], W[_G, i2], W[_G, i3] = g1, g2, g3
        W[_CS, 3 * leg], W[_CS, 3 * leg + 1] = c1, c12
        W[_CS, 3 * leg + 2] = c12 * c3 - s12 * s3
    q1 = t1 - hh1 - g1
    q2 = t2 - hh2 - g2
    q3 = t3 - hh3 - g3
    l21 = m12 / m11
    l31 = m13 / m11
    e22 = m22 - l21 * m12
    l32 = (m23 - l31 * m12) / e22
    e33 = m33 - l31 * m13 - l32 * l32 * e22
    z2 = q2 - l21 * q1
    z3 = q3 - l31 * q1 - l32 * z2
    a3 = z3 / e33
    a2 = z2 / e22 - l32 * a3
    W[ro, i3] = a3
    W[ro, i2] = a2
    W[ro, i1] = q1 / m11 - l21 * a2 - l31 * a3


@njit(cache=True, inline="always", error_model="numpy")
def _stage(mo, re, co, t, rq, rv, tick, Mp, W, hint, ro):
    """One RK4 stage: acceleration W[ro] at (W[rq], W[rv]); with ``tick`` the law runs at t,
    else the torque held in W[_TAU] is applied. Returns the reference hint."""
    P, idx = mo[0], mo[1]
    if tick and t != W[_TREF, 0]:
        hint = _reference(re[0], re[1], re[2], t, W, hint)
    if co[4]:  # diagonal gains: both legs straight in registers
        _leg_stage(P, idx, 0, co[0], co[1], co[2], co[3], tick, W, Mp, rq, rv, ro)
        _leg_stage(P, idx, 1, co[0], co[1], co[2], co[3], tick, W, Mp, rq, rv, ro)
        return hint
    _terms(P, idx, W, rq, rv, Mp)
    if tick:
        _law(idx, co[0], co[1], co[2], co[3], co[4], Mp, W, rq, rv)
    for i in range(6):
        W[_RHS, i] = W[_TAU, i] - W[_H, i] - W[_G, i]
    _solve(mo[1], Mp, W, _RHS, ro)
    return hint


@njit(cache=True, inline="always", error_model="numpy")
def stage1(mo, re, co, k, dt, hold, Mp, W, hint):
    """First RK4 stage of step k (t = k dt) from the state W[W_Q], W[W_V]: W[W_A1], W[W_TAU]
    are then the sample's acceleration and torque. With ``hold > 1`` (ZOH) the law runs only
    when ``k % hold == 0``; otherwise the last tick's torque stays. Returns the hint."""
    tick = hold == 1 or k % hold == 0
    return _stage(mo, re, co, k * dt, _Q, _V, tick, Mp, W, hint, _A1)


@njit(cache=True, inline="always", error_model="numpy")
def finish(mo, re, co, k, dt, hold, Mp, W, hint):
    """Stages 2-4 of step k and the RK4 update of the state rows (after :func:`stage1`)."""
    half = 0.5 * dt
    t = k * dt
    cont = hold == 1
    for i in range(6):
        W[_Q2, i] = W[_Q, i] + half * W[_V, i]
        W[_V2, i] = W[_V, i] + half * W[_A1, i]
    hint = _stage(mo, re, co, t + half, _Q2, _V2, cont, Mp, W, hint, _A2)
    for i in range(6):
        W[_Q3, i] = W[_Q, i] + half * W[_V2, i]
        W[_V3, i] = W[_V, i] + half * W[_A2, i]
    hint = _stage(mo, re, co, t + half, _Q3, _V3, cont, Mp, W, hint, _A3)
    for i in range(6):
        W[_Q4, i] = W[_Q, i] + dt * W[_V3, i]
        W[_V4, i] = W[_V, i] + dt * W[_A3, i]
    hint = _stage(mo, re, co, t + dt, _Q4, _V4, cont, Mp, W, hint, _A4)
    c = dt / 6.0
    for i in range(6):
        W[_Q, i] = W[_Q, i] + c * (W[_V, i] + 2.0 * W[_V2, i] + 2.0 * W[_V3, i] + W[_V4, i])
        W[_V, i] = W[_V, i] + c * (W[_A1, i] + 2.0 * W[_A2, i] + 2.0 * W[_A3, i] + W[_A4, i])
    return hint


@njit(cache=True, error_model="numpy")
def bad_joint(W, vmax):
    """First joint whose state is non-finite or faster than vmax [rad/s], else -1."""
    for i in range(6):
        q, v = W[_Q, i], W[_V, i]
        if not (math.isfinite(q) and math.isfinite(v)) or abs(v) > vmax:
            return i
    return -1


@njit(cache=True, inline="always", error_model="numpy")
def sample(mo, re, Kp, diag, t, Mp, W, hint):
    """Sample quantities at t after :func:`stage1`: reference in W[W_QD..W_AD], error in
    W[W_E]; returns (hint, kinetic [J], potential [J], V [J], Vdot [W])."""
    if t != W[_TREF, 0]:
        hint = _reference(re[0], re[1], re[2], t, W, hint)
    for i in range(6):
        W[_E, i] = W[_QD, i] - W[_Q, i]
        W[_DE, i] = W[_VD, i] - W[_V, i]
    _mul_mass(mo[1], Mp, W, _V, _Y)
    kin = 0.0
    power = 0.0
    grav = 0.0
    ekp = 0.0
    ekd = 0.0
    for i in range(6):
        kin += W[_V, i] * W[_Y, i]
        power += W[_V, i] * W[_TAU, i]
        grav += W[_V, i] * W[_G, i]
        if diag:
            ke = Kp[i, i] * W[_E, i]
        else:
            ke = 0.0
            for j in range(6):
                ke += Kp[i, j] * W[_E, j]
        ekp += W[_E, i] * ke
        ekd += W[_DE, i] * ke
    kin *= 0.5
    P = mo[0]
    pot = mo[2]
    for leg in range(2):  # the link cosines of the last _terms call, at this state
        pot -= P[leg, 6] * W[_CS, 3 * leg] + P[leg, 7] * W[_CS, 3 * leg + 1]
        pot -= P[leg, 8] * W[_CS, 3 * leg + 2]
    return hint, kin, pot, kin + 0.5 * ekp, power - grav + ekd


@njit(cache=True, inline="always", error_model="numpy")
def _record(mo, re, Kp, diag, t, Mp, W, hint, rec6, rec1, sat, row):
    hint, kin, pot, V, Vdot = sample(mo, re, Kp, diag, t, Mp, W, hint)
    for i in range(6):
        rec6[R6_Q, row, i] = W[_Q, i]
        rec6[R6_V, row, i] = W[_V, i]
        rec6[R6_A, row, i] = W[_A1, i]
        rec6[R6_TAU, row, i] = W[_TAU, i]
        rec6[R6_QD, row, i] = W[_QD, i]
        rec6[R6_VD, row, i] = W[_VD, i]
        rec6[R6_AD, row, i] = W[_AD, i]
        rec6[R6_E, row, i] = W[_E, i]
        rec6[R6_P, row, i] = W[_TAU, i] * W[_V, i]
        if W[_SAT, i] > 0.0:
            sat[i] += 1
    rec1[R1_T, row] = t
    rec1[R1_V, row] = V
    rec1[R1_VDOT, row] = Vdot
    rec1[R1_KIN, row] = kin
    rec1[R1_POT, row] = pot
    return hint


@njit(cache=True, error_model="numpy")
def run_chunk(
    mo, re, co, W, Mp, dt, k0, k1, n_steps, hold, every, vmax, rec6, rec1, sat, row, hint
):
    """Steps k0 <= k < k1 of one run from the state in W, recording every ``every``-th
    sample (and the last one when k1 == n_steps) from ``row`` on, counting saturated samples.

    Returns (next row, failed step or -1, bad joint or -1, hint); a failed step k leaves the
    non-finite or runaway state of time (k + 1) dt in W.
    """
    Kp, diag = co[1], co[4]
    for k in range(k0, k1):
        hint = stage1(mo, re, co, k, dt, hold, Mp, W, hint)
        if k % every == 0:
            hint = _record(mo, re, Kp, diag, k * dt, Mp, W, hint, rec6, rec1, sat, row)
            row += 1
        hint = finish(mo, re, co, k, dt, hold, Mp, W, hint)
        bad = bad_joint(W, vmax)
        if bad >= 0:
            return row, k, bad, hint
    if k1 == n_steps:
        hint = stage1(mo, re, co, n_steps, dt, hold, Mp, W, hint)
        hint = _record(mo, re, Kp, diag, n_steps * dt, Mp, W, hint, rec6, rec1, sat, row)
        row += 1
    return row, -1, -1, hint


def state_in(W: np.ndarray, q: np.ndarray, v: np.ndarray) -> None:
    """Put the state q [rad], v [rad/s] into the workspace."""
    W[_Q], W[_V] = q, v


def terms(
    P: np.ndarray, idx: np.ndarray, q: np.ndarray, v: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closed-form (M (6, 6) [kg m^2], C(q, v) v [N m], g [N m]) at one state (checks)."""
    W, Mp = workspace()
    state_in(W, q, v)
    P, idx = np.array(P, dtype=float), np.array(idx, dtype=np.int64)
    _terms(P, idx, W, _Q, _V, Mp)
    M = np.zeros((6, 6))
    for leg in range(2):
        M[np.ix_(idx[leg], idx[leg])] = unpack_mass(Mp[leg])
    return M, W[_H].copy(), W[_G].copy()


def potential(P: np.ndarray, idx: np.ndarray, offset: float, q: np.ndarray) -> float:
    """Gravitational potential energy [J] at q (Pinocchio's, given its ``offset``)."""
    W, _ = workspace()
    W[_Q] = q
    P, idx = np.array(P, dtype=float), np.array(idx, dtype=np.int64)
    return float(_potential(P, idx, float(offset), W, _Q))


def law_at(
    mo: tuple[np.ndarray, np.ndarray, float],
    co: tuple[int, np.ndarray, np.ndarray, np.ndarray, bool],
    q: np.ndarray,
    v: np.ndarray,
    qd: np.ndarray,
    vd: np.ndarray,
    ad: np.ndarray,
) -> np.ndarray:
    """The controller's unsaturated torque [N m] at one state (checks and tests)."""
    W, Mp = workspace()
    state_in(W, q, v)
    W[_QD], W[_VD], W[_AD] = qd, vd, ad
    _terms(mo[0], mo[1], W, _Q, _V, Mp)
    _law(mo[1], co[0], co[1], co[2], np.full(6, np.inf), co[4], Mp, W, _Q, _V)
    return W[_RAW].copy()
