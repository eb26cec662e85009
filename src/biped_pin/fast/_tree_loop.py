"""The compiled closed loop of :mod:`biped_pin.fast.tree`: reference, PD (+ gravity), ABA,
RK4 and the recorded samples, and the sample quantities (torque, acceleration, energies).

The arithmetic mirrors the Pinocchio path of :func:`biped_pin.simulate` operation by
operation (continuous control), so both give the same trajectory to rounding.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from biped_pin.fast import kernel as kn
from biped_pin.fast._spatial import WS_FIXED, WS_PER_JOINT
from biped_pin.fast._spatial import aba as _aba
from biped_pin.fast._spatial import gravity as _gravity
from biped_pin.fast._spatial import placements as _placements

__all__ = ["run", "terms"]


@njit(cache=True, error_model="numpy")
def _accel(
    parent,
    R,
    p,
    axis,
    inertia,
    armature,
    grav,
    code,
    kp,
    kv,
    lim,
    breaks,
    coeffs,
    periodic,
    t,
    q,
    v,
    W,
    hint,
    X,
    S,
    ws,
    tau,
    out,
):  # pragma: no cover - compiled
    """Closed-loop acceleration at (t, q, v); returns the next reference hint."""
    n = q.shape[0]
    hint = kn.reference(breaks, coeffs, periodic, t, W, hint)
    _placements(R, p, axis, q, X, S)
    if code == 0:
        _gravity(parent, X, S, inertia, grav, tau, ws)
    else:
        for i in range(n):
            tau[i] = 0.0
    for i in range(n):
        s = 0.0
        for k in range(n):
            s += kp[i, k] * (W[kn.W_QD, k] - q[k])
        s2 = 0.0
        for k in range(n):
            s2 += kv[i, k] * (W[kn.W_VD, k] - v[k])
        x = s + s2 + tau[i]
        tau[i] = min(max(x, -lim[i]), lim[i])
    _aba(parent, X, S, inertia, armature, grav, v, tau, out, ws)
    return hint


@njit(cache=True, error_model="numpy")
def run(
    parent,
    R,
    p,
    axis,
    inertia,
    armature,
    grav,
    code,
    kp,
    kv,
    lim,
    breaks,
    coeffs,
    periodic,
    q,
    v,
    dt,
    k0,
    k1,
    n_steps,
    every,
    vmax,
    t_rec,
    q_rec,
    v_rec,
    row,
):  # pragma: no cover - compiled
    """Steps k0 <= k < k1 of the RK4 loop of the Pinocchio path (:mod:`biped_pin.
    _pinocchio_path`, continuous control) from the state (q, v) of time k0 dt, updated in
    place; records from ``row`` (the initial sample when k0 == 0). Returns (next row, failed
    step or -1, failed joint)."""
    n = q.shape[0]
    W = np.zeros((kn.NW, max(n, 1)))
    X = np.zeros((n, 6, 6))
    S = np.zeros((n, 6))
    ws = np.zeros(WS_PER_JOINT * n + WS_FIXED)
    tau = np.empty(n)
    Q, V, A = np.empty((4, n)), np.empty((4, n)), np.empty((4, n))  # stage states, accelerations
    half = 0.5 * dt
    sixth = dt / 6.0
    hint = 0
    if k0 == 0:
        t_rec[0] = 0.0
        q_rec[0], v_rec[0] = q, v
        row = 1
    for k in range(k0, k1):
        t = k * dt
        for st in range(4):  # stage st from x + h_st * (stage st-1's derivative)
            hs = 0.0 if st == 0 else (dt if st == 3 else half)
            for i in range(n):
                if st == 0:
                    Q[0, i], V[0, i] = q[i], v[i]
                else:
                    Q[st, i] = q[i] + hs * V[st - 1, i]
                    V[st, i] = v[i] + hs * A[st - 1, i]
            hint = _accel(parent, R, p, axis, inertia, armature, grav, code, kp, kv, lim, breaks,
                          coeffs, periodic, t + hs, Q[st], V[st], W, hint, X, S, ws, tau,
                          A[st])  # fmt: skip
        bad = -1
        for i in range(n):
            q[i] = q[i] + sixth * (V[0, i] + 2.0 * V[1, i] + 2.0 * V[2, i] + V[3, i])
            v[i] = v[i] + sixth * (A[0, i] + 2.0 * A[1, i] + 2.0 * A[2, i] + A[3, i])
        for i in range(n):
            if not (np.isfinite(q[i]) and np.isfinite(v[i]) and abs(v[i]) <= vmax):
                bad = i
                break
        if bad >= 0:
            return row, k, bad
        if (k + 1) % every == 0 or k + 1 == n_steps:
            t_rec[row] = (k + 1) * dt
            q_rec[row], v_rec[row] = q, v
            row += 1
    return row, -1, -1


@njit(cache=True, error_model="numpy")
def terms(parent, R, p, axis, inertia, armature, grav, mass, lever, code, kp, kv, lim,
           qd, vd, q, v, tau, acc, kin, pot, gpow, sat):  # fmt: skip  # pragma: no cover
    N, n = q.shape
    X = np.zeros((n, 6, 6))
    S = np.zeros((n, 6))
    ws = np.zeros(WS_PER_JOINT * n + WS_FIXED)
    g = np.empty(n)
    vel = np.empty((n, 6))
    oR = np.empty((n, 3, 3))
    op = np.empty((n, 3))
    for s_ in range(N):
        qs, vs = q[s_], v[s_]
        _placements(R, p, axis, qs, X, S)
        _gravity(parent, X, S, inertia, grav, g, ws)
        gp = 0.0
        for i in range(n):
            gp += vs[i] * g[i]
        gpow[s_] = gp
        for i in range(n):
            x = 0.0
            for k in range(n):
                x += kp[i, k] * (qd[s_, k] - qs[k])
            x2 = 0.0
            for k in range(n):
                x2 += kv[i, k] * (vd[s_, k] - vs[k])
            raw = x + x2 + (g[i] if code == 0 else 0.0)
            if abs(raw) > lim[i]:
                sat[i] += 1
            tau[s_, i] = min(max(raw, -lim[i]), lim[i])
        _aba(parent, X, S, inertia, armature, grav, vs, tau[s_], acc[s_], ws)
        ke, pe = 0.0, 0.0
        for i in range(n):
            j = parent[i]
            for r in range(6):
                x = S[i, r] * vs[i]
                if j >= 0:
                    for k in range(6):
                        x += X[i, r, k] * vel[j, k]
                vel[i, r] = x
            for r in range(6):
                x = 0.0
                for k in range(6):
                    x += inertia[i, r, k] * vel[i, k]
                ke += vel[i, r] * x
            ke += armature[i] * vs[i] * vs[i]
            for a in range(3):  # world pose: oR_i = oR_j Rt_i, op_i = op_j + oR_j p_i
                for b in range(3):
                    if j >= 0:
                        x = 0.0
                        for k in range(3):
                            x += oR[j, a, k] * X[i, b, k]  # Rt_i[k, b] = X[i, b, k]
                        oR[i, a, b] = x
                    else:
                        oR[i, a, b] = X[i, b, a]
                if j >= 0:
                    x = op[j, a]
                    for k in range(3):
                        x += oR[j, a, k] * p[i, k]
                    op[i, a] = x
                else:
                    op[i, a] = p[i, a]
            for a in range(3):
                c = op[i, a]
                for k in range(3):
                    c += oR[i, a, k] * lever[i, k]
                pe -= mass[i] * grav[a] * c
        kin[s_] = 0.5 * ke
        pot[s_] = pe
