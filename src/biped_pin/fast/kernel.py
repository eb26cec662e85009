"""Numba building blocks: closed-form leg dynamics, quintic reference, controller, samples.

Compiled with ``cache=True`` (once per machine, loaded from numba's cache afterwards:
:mod:`biped_pin.fast._disk_cache`), the numpy error model (a zero division gives inf/NaN,
caught as a divergence) and fused multiply-adds (``fastmath={"contract"}``: rounding only,
no reassociation, NaN/inf kept). The arithmetic mirrors the Pinocchio path of
:func:`biped_pin.simulate` operation by operation, so both give the same trajectory to
rounding (about 1e-11 over 10 s). The time loop itself is :mod:`biped_pin.fast.loop`.

Inputs are the named structures of :mod:`biped_pin.fast.structs` (model joint order, n = 6):
``mo`` a :class:`~biped_pin.fast.structs.Legs` (packed leg constants, q indices, potential
offset), ``re`` a :class:`~biped_pin.fast.structs.Curve` (the piecewise-quintic reference),
``co`` a :class:`~biped_pin.fast.structs.Law` (controller code, gains, torque limits, diag).

The truth of each law is :mod:`biped_pin.control.laws` (evaluated with Pinocchio); its compiled
form is written once here (:func:`pd_law`, :func:`law`) and used by every kernel. The leg
dynamics are written once (:func:`leg_terms`). :func:`leg_lean` is a hand-specialised
:func:`leg` (continuous PD(+g), diagonal gains, no limits); :func:`leg` is the truth it is
tested against on every option (``tests/test_fast.py``).

The common run (continuous PD(+g), diagonal gains, no limits) runs as generated code with
the model's constants folded (:mod:`biped_pin.fast._planar_codegen`): a copy of
:func:`leg_lean`, :func:`leg_terms`, :func:`pd_law`, :func:`ldl_solve`, :func:`reference` and
:func:`sample` operation by operation, tested against these definitions (``py_func``). In
numba's loop, what is inlined (``inline="always"``) is what the lean run steps through: the
lean legs, the reference, the leg terms, the solve and the trigonometry. The general
:func:`leg` and :func:`feedback` (computed torque, full gains, limits, ZOH) are called, and
only from the general specialisation of :func:`biped_pin.fast.loop.run`
(``general=None``, :func:`biped_pin.fast.loop.general`, prunes them). The step check's
Jacobians and the model check run through the run's own code too
(:mod:`biped_pin.fast.points`).

A stage state is a row of ``X`` (4, 18): q (0..5), v (6..11) and the computed acceleration
(12..17). The workspace ``W`` (NW, 6) holds the reference, the state of the current sample
and the sample quantities (torque, saturation flags, g, link cosines); ``Mp`` (2, 6) packs each
leg's M at the sample as ``m11 m12 m13 m22 m23 m33``.
"""

from __future__ import annotations

from numba import njit

from biped_pin.fast._loop_args import (  # the codes and rows, defined without numba
    COMPUTED_TORQUE,
    NW,
    PD,
    PD_GRAVITY,
    W_A1,
    W_AD,
    W_COS,
    W_CS,
    W_DE,
    W_DV,
    W_E,
    W_G,
    W_PE,
    W_Q,
    W_QD,
    W_SAT,
    W_SIN,
    W_TAU,
    W_TREF,
    W_V,
    W_VD,
    W_Y,
    unpack_mass,
    workspace,
)

__all__ = [
    "COMPUTED_TORQUE",
    "NW",
    "PD",
    "PD_GRAVITY",
    "W_A1",
    "W_AD",
    "W_COS",
    "W_E",
    "W_Q",
    "W_QD",
    "W_SAT",
    "W_SIN",
    "W_TAU",
    "W_TREF",
    "W_V",
    "W_VD",
    "clip",
    "feedback",
    "law",
    "ldl_solve",
    "leg",
    "leg_lean",
    "leg_terms",
    "pd_law",
    "reference",
    "sample",
    "unpack_mass",
    "workspace",
]


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def reference(breaks, coeffs, periodic, t, W, hint):
    """Reference q, v, a at t [s] into W[W_QD..W_AD]; returns the segment (the next hint).

    Periodic curves wrap modulo the period, others hold the end position with zero
    derivatives (``extrapolate="hold"``), as :mod:`biped_pin.gait.trajectory` does.
    """
    W[W_TREF, 0] = t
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
        W[W_QD, j] = c0 + u * (c1 + u * (c2 + u * (c3 + u * (c4 + u * c5))))
        if held:
            W[W_VD, j] = 0.0
            W[W_AD, j] = 0.0
        else:
            W[W_VD, j] = c1 + u * (2.0 * c2 + u * (3.0 * c3 + u * (4.0 * c4 + u * 5.0 * c5)))
            W[W_AD, j] = 2.0 * c2 + u * (6.0 * c3 + u * (12.0 * c4 + u * 20.0 * c5))
    return i


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def feedback(co, X, s, W):
    """Kp e into W[W_PE] and Kv de into W[W_DV] for the state X[s] and the reference in W."""
    Kp, Kv, diag = co.kp, co.kv, co.diag
    for i in range(6):
        W[W_E, i] = W[W_QD, i] - X[s, i]
        W[W_DE, i] = W[W_VD, i] - X[s, 6 + i]
    for i in range(6):
        if diag:
            W[W_PE, i] = Kp[i, i] * W[W_E, i]
            W[W_DV, i] = Kv[i, i] * W[W_DE, i]
        else:
            pe = 0.0
            dv = 0.0
            for j in range(6):
                pe += Kp[i, j] * W[W_E, j]
                dv += Kv[i, j] * W[W_DE, j]
            W[W_PE, i] = pe
            W[W_DV, i] = dv


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def leg_terms(P, lg, s1, c1, s2, c2, s3, c3, d1, d2, d3):
    """Closed-form terms of leg ``lg`` from its joint sines, cosines and velocities [rad/s]:
    (m11 m12 m13 m22 m23 m33 [kg m^2] with armature, (C v)_1..3, g_1..3 [N m], and the link
    cosines c1, c12, c123 of the potential energy)."""
    c23 = c2 * c3 - s2 * s3
    s23 = s2 * c3 + c2 * s3
    s12 = s1 * c2 + c1 * s2
    c12 = c1 * c2 - s1 * s2
    s123 = s12 * c3 + c12 * s3
    A, B, D = P[lg, 3], P[lg, 4], P[lg, 5]
    m11 = P[lg, 0] + 2.0 * A * c2 + 2.0 * B * c3 + 2.0 * D * c23 + P[lg, 9]
    m12 = P[lg, 1] + A * c2 + 2.0 * B * c3 + D * c23
    m13 = P[lg, 2] + B * c3 + D * c23
    m22 = P[lg, 1] + 2.0 * B * c3 + P[lg, 10]
    m23 = P[lg, 2] + B * c3
    m33 = P[lg, 2] + P[lg, 11]
    d12 = d1 + d2
    d123 = d12 + d3
    h2 = A * s2 + D * s23
    h3 = B * s3 + D * s23
    b3 = B * s3
    hh1 = (-h2 * d2 - h3 * d3) * d1 + (-h2 * d12 - h3 * d3) * d2 - h3 * d123 * d3
    hh2 = (h2 * d1 - b3 * d3) * d1 - b3 * d3 * d2 - b3 * d123 * d3
    hh3 = (h3 * d1 + b3 * d2) * d1 + b3 * d12 * d2
    g3 = P[lg, 8] * s123
    g2 = P[lg, 7] * s12 + g3
    g1 = P[lg, 6] * s1 + g2
    c123 = c12 * c3 - s12 * s3
    return m11, m12, m13, m22, m23, m33, hh1, hh2, hh3, g1, g2, g3, c12, c123


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def ldl_solve(m11, m12, m13, m22, m23, m33, q1, q2, q3):
    """M a = q for one leg's symmetric positive definite 3x3 M (LDL^T): (a1, a2, a3)."""
    l21 = m12 / m11
    l31 = m13 / m11
    e22 = m22 - l21 * m12
    l32 = (m23 - l31 * m12) / e22
    e33 = m33 - l31 * m13 - l32 * l32 * e22
    z2 = q2 - l21 * q1
    z3 = q3 - l31 * q1 - l32 * z2
    a3 = z3 / e33
    a2 = z2 / e22 - l32 * a3
    return q1 / m11 - l21 * a2 - l31 * a3, a2, a3


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def pd_law(kind, pe, dv, g):
    """Unclipped PD (+ gravity) torque of one joint [N m] from pe = (Kp e)_i, dv = (Kv de)_i
    and g_i: ``pe + dv + g`` for PD_GRAVITY, ``pe + dv`` for PD. The compiled form of
    :class:`biped_pin.control.laws.PDGravity` / ``PD`` (the truth, evaluated with Pinocchio), used
    by every kernel (planar legs, lean legs, lanes, tree)."""
    if kind == PD_GRAVITY:
        return pe + dv + g
    return pe + dv


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def clip(tau, lim):
    """``tau`` [N m] clipped to [-lim, lim] (lim = inf: no limit), as ``np.clip`` does."""
    return min(max(tau, -lim), lim)


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def law(kind, p1, p2, p3, v1, v2, v3, y1, y2, y3, M, hh1, hh2, hh3, g1, g2, g3):
    """Unclipped torque [N m] of one leg: p = Kp e, v = Kv de/dt, y = a_des + v + p (used
    by computed torque: M y + C v + g, :class:`biped_pin.control.laws.ComputedTorque`), M = (m11
    m12 m13 m22 m23 m33); PD (+ gravity) through :func:`pd_law`."""
    m11, m12, m13, m22, m23, m33 = M
    if kind == COMPUTED_TORQUE:  # rnea(q, v, a_des + Kv de + Kp e)
        r1 = m11 * y1 + m12 * y2 + m13 * y3 + hh1 + g1
        r2 = m12 * y1 + m22 * y2 + m23 * y3 + hh2 + g2
        r3 = m13 * y1 + m23 * y2 + m33 * y3 + hh3 + g3
        return r1, r2, r3
    return pd_law(kind, p1, v1, g1), pd_law(kind, p2, v2, g2), pd_law(kind, p3, v3, g3)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def leg(P, idx, leg, co, tick, first, X, s, W, Mp):
    """One leg at the stage state X[s] (its sines and cosines in W[W_SIN], W[W_COS], from
    :func:`~biped_pin.fast.trig.stage_sincos`): closed-form M, C v, g in registers, the law
    (when ``tick``; with full gains :func:`feedback` done) or the held torque W[W_TAU],
    clipping, and the LDL^T solve into X[s, 12 + i]. With ``first`` the sample quantities are
    stored."""
    kind, Kp, Kv, lim, diag = co
    i1, i2, i3 = idx[leg, 0], idx[leg, 1], idx[leg, 2]
    x1, x2, x3 = X[s, i1], X[s, i2], X[s, i3]
    d1, d2, d3 = X[s, 6 + i1], X[s, 6 + i2], X[s, 6 + i3]
    m11, m12, m13, m22, m23, m33, hh1, hh2, hh3, g1, g2, g3, c12, c123 = leg_terms(
        P, leg, W[W_SIN, i1], W[W_COS, i1], W[W_SIN, i2], W[W_COS, i2], W[W_SIN, i3],
        W[W_COS, i3], d1, d2, d3,
    )  # fmt: skip
    if tick:
        if diag:  # Kp e and Kv de in registers (the same products as the matrix path)
            p1 = Kp[i1, i1] * (W[W_QD, i1] - x1)
            p2 = Kp[i2, i2] * (W[W_QD, i2] - x2)
            p3 = Kp[i3, i3] * (W[W_QD, i3] - x3)
            v1 = Kv[i1, i1] * (W[W_VD, i1] - d1)
            v2 = Kv[i2, i2] * (W[W_VD, i2] - d2)
            v3 = Kv[i3, i3] * (W[W_VD, i3] - d3)
        else:
            p1, p2, p3 = W[W_PE, i1], W[W_PE, i2], W[W_PE, i3]
            v1, v2, v3 = W[W_DV, i1], W[W_DV, i2], W[W_DV, i3]
        y1 = W[W_AD, i1] + v1 + p1
        y2 = W[W_AD, i2] + v2 + p2
        y3 = W[W_AD, i3] + v3 + p3
        M = (m11, m12, m13, m22, m23, m33)
        r1, r2, r3 = law(kind, p1, p2, p3, v1, v2, v3, y1, y2, y3, M, hh1, hh2, hh3, g1, g2, g3)
        t1, t2, t3 = clip(r1, lim[i1]), clip(r2, lim[i2]), clip(r3, lim[i3])
        if first:
            W[W_TAU, i1], W[W_TAU, i2], W[W_TAU, i3] = t1, t2, t3
            W[W_SAT, i1] = 1.0 if abs(r1) > lim[i1] else 0.0
            W[W_SAT, i2] = 1.0 if abs(r2) > lim[i2] else 0.0
            W[W_SAT, i3] = 1.0 if abs(r3) > lim[i3] else 0.0
    else:
        t1, t2, t3 = W[W_TAU, i1], W[W_TAU, i2], W[W_TAU, i3]
    if first:
        Mp[leg, 0], Mp[leg, 1], Mp[leg, 2] = m11, m12, m13
        Mp[leg, 3], Mp[leg, 4], Mp[leg, 5] = m22, m23, m33
        W[W_G, i1], W[W_G, i2], W[W_G, i3] = g1, g2, g3
        W[W_CS, 3 * leg], W[W_CS, 3 * leg + 1] = W[W_COS, i1], c12
        W[W_CS, 3 * leg + 2] = c123
    a1, a2, a3 = ldl_solve(
        m11, m12, m13, m22, m23, m33, t1 - hh1 - g1, t2 - hh2 - g2, t3 - hh3 - g3
    )
    X[s, 12 + i1], X[s, 12 + i2], X[s, 12 + i3] = a1, a2, a3


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def leg_lean(P, idx, leg, kind, kp, kv, first, X, s, W, Mp):
    """:func:`leg` for continuous PD or PD + gravity with diagonal gains ``kp``, ``kv`` (6,)
    and no torque limits: the same operations without the branches, loads and clipping that
    do nothing there (the common case). About 9 % faster per step. A hand-specialised copy:
    :func:`leg` is the truth, and tests/test_fast.py asserts both give the same run to
    rounding for every law, gain pattern and reference it takes. Its last lines repeat
    :func:`leg`'s on purpose: passing the terms to a shared helper cost 3 % per step."""
    i1, i2, i3 = idx[leg, 0], idx[leg, 1], idx[leg, 2]
    d1, d2, d3 = X[s, 6 + i1], X[s, 6 + i2], X[s, 6 + i3]
    m11, m12, m13, m22, m23, m33, hh1, hh2, hh3, g1, g2, g3, c12, c123 = leg_terms(
        P, leg, W[W_SIN, i1], W[W_COS, i1], W[W_SIN, i2], W[W_COS, i2], W[W_SIN, i3],
        W[W_COS, i3], d1, d2, d3,
    )  # fmt: skip
    p1 = kp[i1] * (W[W_QD, i1] - X[s, i1])
    p2 = kp[i2] * (W[W_QD, i2] - X[s, i2])
    p3 = kp[i3] * (W[W_QD, i3] - X[s, i3])
    v1 = kv[i1] * (W[W_VD, i1] - d1)
    v2 = kv[i2] * (W[W_VD, i2] - d2)
    v3 = kv[i3] * (W[W_VD, i3] - d3)
    t1, t2, t3 = pd_law(kind, p1, v1, g1), pd_law(kind, p2, v2, g2), pd_law(kind, p3, v3, g3)
    if first:
        W[W_TAU, i1], W[W_TAU, i2], W[W_TAU, i3] = t1, t2, t3
        W[W_SAT, i1] = W[W_SAT, i2] = W[W_SAT, i3] = 0.0
        Mp[leg, 0], Mp[leg, 1], Mp[leg, 2] = m11, m12, m13
        Mp[leg, 3], Mp[leg, 4], Mp[leg, 5] = m22, m23, m33
        W[W_G, i1], W[W_G, i2], W[W_G, i3] = g1, g2, g3
        W[W_CS, 3 * leg], W[W_CS, 3 * leg + 1] = W[W_COS, i1], c12
        W[W_CS, 3 * leg + 2] = c123
    a1, a2, a3 = ldl_solve(
        m11, m12, m13, m22, m23, m33, t1 - hh1 - g1, t2 - hh2 - g2, t3 - hh3 - g3
    )
    X[s, 12 + i1], X[s, 12 + i2], X[s, 12 + i3] = a1, a2, a3


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def sample(mo, co, Mp, W):
    """Sample quantities after the first stage stored its part (state in W[W_Q], W[W_V], the
    reference of the sample's time in W[W_QD..W_AD]): error into W[W_E]; returns (kinetic
    [J], potential [J], V [J], Vdot [W]) with the Pinocchio path's definitions."""
    Kp, diag = co.kp, co.diag
    P, idx = mo.P, mo.idx
    for i in range(6):
        W[W_E, i] = W[W_QD, i] - W[W_Q, i]
        W[W_DE, i] = W[W_VD, i] - W[W_V, i]
    for lg in range(2):
        i1, i2, i3 = idx[lg, 0], idx[lg, 1], idx[lg, 2]
        x1, x2, x3 = W[W_V, i1], W[W_V, i2], W[W_V, i3]
        W[W_Y, i1] = Mp[lg, 0] * x1 + Mp[lg, 1] * x2 + Mp[lg, 2] * x3
        W[W_Y, i2] = Mp[lg, 1] * x1 + Mp[lg, 3] * x2 + Mp[lg, 4] * x3
        W[W_Y, i3] = Mp[lg, 2] * x1 + Mp[lg, 4] * x2 + Mp[lg, 5] * x3
    kin = 0.0
    power = 0.0
    grav = 0.0
    ekp = 0.0
    ekd = 0.0
    for i in range(6):
        kin += W[W_V, i] * W[W_Y, i]
        power += W[W_V, i] * W[W_TAU, i]
        grav += W[W_V, i] * W[W_G, i]
        if diag:
            ke = Kp[i, i] * W[W_E, i]
        else:
            ke = 0.0
            for j in range(6):
                ke += Kp[i, j] * W[W_E, j]
        ekp += W[W_E, i] * ke
        ekd += W[W_DE, i] * ke
    kin *= 0.5
    pot = mo.offset
    for lg in range(2):  # the link cosines stored by the first stage
        pot -= P[lg, 6] * W[W_CS, 3 * lg] + P[lg, 7] * W[W_CS, 3 * lg + 1]
        pot -= P[lg, 8] * W[W_CS, 3 * lg + 2]
    return kin, pot, kin + 0.5 * ekp, power - grav + ekd
