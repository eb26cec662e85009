"""The batched kernel with runs stepped together: LANES runs per group share every step and
stage, groups spread over threads (for diagonal gains, the common sweep).

A group's state is laid out with the run last (``X[stage, i, lane]``). Per stage the
reference, the same for every run, is evaluated once; the six sines and cosines and both
legs run in loops over the lanes with the single-run arithmetic
(:func:`~biped_pin.fast.kernel.leg_terms`, :func:`~biped_pin.fast.kernel.law`,
:func:`~biped_pin.fast.kernel.ldl_solve`), so the results equal the one-run-at-a-time
kernel's to rounding (the compiler may fuse multiply-adds differently; 1e-12 relative
asserted in ``tests/test_fast.py``, bit-identical for PD + gravity there). Each sample goes
per lane through the single-run code (:func:`~biped_pin.fast.kernel.sample`,
:func:`~biped_pin.fast.loop.accumulate`). A lane whose state blows up stops accumulating (its
trajectory rows after that are NaN) and computes on zeros from then on; the others go on.
Padding lanes of the last group repeat its last run and are not written back.

A hand-specialised copy of the one-run-at-a-time loop (:func:`biped_pin.fast.loop.run`
through :func:`biped_pin.fast._batch_kernel.run_batch`), which is the truth:
``tests/test_fast.py`` compares the two on every law, control mode and saturation setting.

Measured on the 2-core benchmark machine: 0.40 us per run-step on one thread against 0.51
for runs one at a time (shared reference, independent lanes interleaved by the core). LLVM
does not vectorise the lane loops (it would need more runtime pointer checks between the
arrays than it accepts), so this is not yet SIMD across runs.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from biped_pin.fast.kernel import (
    NW,
    W_A1,
    W_AD,
    W_CS,
    W_G,
    W_Q,
    W_QD,
    W_SAT,
    W_TAU,
    W_TREF,
    W_V,
    W_VD,
    clip,
    law,
    ldl_solve,
    leg_terms,
    reference,
    sample,
)
from biped_pin.fast.loop import M_FIELDS, S_FIELDS, accumulate
from biped_pin.fast.structs import Law
from biped_pin.fast.trig import FAST_LIMIT, sincos

__all__ = ["LANES", "run_lanes"]

LANES = 8
"""Runs stepped together in a group."""

_QF, _VF = M_FIELDS.index("q_final"), M_FIELDS.index("v_final")
_ST, _TF, _JF = S_FIELDS.index("status"), S_FIELDS.index("fail_time"), S_FIELDS.index("fail_joint")


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _stage(P, idx, kind, kp, kv, lim, R, X, st, S, C, tick, first, tau, sat, Mp, gq, cs):
    """Both legs of every lane at the stage state X[st] (reference R = (q, v, a)_des rows):
    accelerations into X[st, 12:18]; with ``first`` the sample quantities per lane."""
    big = 0.0
    for i in range(6):
        for ln in range(LANES):
            x = X[st, i, ln]
            S[i, ln], C[i, ln] = sincos(x)
            big = max(big, abs(x))
    if big > FAST_LIMIT:  # a runaway lane: libm's full range reduction for all
        for i in range(6):
            for ln in range(LANES):
                S[i, ln], C[i, ln] = math.sin(X[st, i, ln]), math.cos(X[st, i, ln])
    for lg in range(2):
        i1, i2, i3 = idx[lg, 0], idx[lg, 1], idx[lg, 2]
        for ln in range(LANES):
            d1, d2, d3 = X[st, 6 + i1, ln], X[st, 6 + i2, ln], X[st, 6 + i3, ln]
            m11, m12, m13, m22, m23, m33, hh1, hh2, hh3, g1, g2, g3, c12, c123 = leg_terms(
                P, lg, S[i1, ln], C[i1, ln], S[i2, ln], C[i2, ln], S[i3, ln], C[i3, ln],
                d1, d2, d3,
            )  # fmt: skip
            if tick:
                p1 = kp[i1, ln] * (R[0, i1] - X[st, i1, ln])
                p2 = kp[i2, ln] * (R[0, i2] - X[st, i2, ln])
                p3 = kp[i3, ln] * (R[0, i3] - X[st, i3, ln])
                v1 = kv[i1, ln] * (R[1, i1] - d1)
                v2 = kv[i2, ln] * (R[1, i2] - d2)
                v3 = kv[i3, ln] * (R[1, i3] - d3)
                M = (m11, m12, m13, m22, m23, m33)
                r1, r2, r3 = law(kind, p1, p2, p3, v1, v2, v3, R[2, i1] + v1 + p1,
                                 R[2, i2] + v2 + p2, R[2, i3] + v3 + p3, M, hh1, hh2, hh3,
                                 g1, g2, g3)  # fmt: skip
                t1, t2, t3 = clip(r1, lim[i1]), clip(r2, lim[i2]), clip(r3, lim[i3])
                if first:
                    tau[i1, ln], tau[i2, ln], tau[i3, ln] = t1, t2, t3
                    sat[i1, ln] = 1.0 if abs(r1) > lim[i1] else 0.0
                    sat[i2, ln] = 1.0 if abs(r2) > lim[i2] else 0.0
                    sat[i3, ln] = 1.0 if abs(r3) > lim[i3] else 0.0
            else:
                t1, t2, t3 = tau[i1, ln], tau[i2, ln], tau[i3, ln]
            if first:
                Mp[ln, lg, 0], Mp[ln, lg, 1], Mp[ln, lg, 2] = m11, m12, m13
                Mp[ln, lg, 3], Mp[ln, lg, 4], Mp[ln, lg, 5] = m22, m23, m33
                gq[i1, ln], gq[i2, ln], gq[i3, ln] = g1, g2, g3
                cs[3 * lg, ln], cs[3 * lg + 1, ln], cs[3 * lg + 2, ln] = C[i1, ln], c12, c123
            a1, a2, a3 = ldl_solve(
                m11, m12, m13, m22, m23, m33, t1 - hh1 - g1, t2 - hh2 - g2, t3 - hh3 - g3
            )
            X[st, 12 + i1, ln], X[st, 12 + i2, ln], X[st, 12 + i3, ln] = a1, a2, a3


@njit(cache=True, parallel=True, error_model="numpy", fastmath={"contract"})
def run_lanes(mo, re, kind, Kp, Kv, lim, Q0, V0, grid, m_out, s_out, traj):
    """Runs b = 0..B-1 with diagonal gains Kp[b], Kv[b] (6, 6) from (Q0[b], V0[b]) on the grid
    (:class:`~biped_pin.fast.structs.Steps`), LANES at a time; metrics into m_out (B,
    len(M_FIELDS), 6), s_out (B, len(S_FIELDS)); q, v, tau every ``every`` steps into traj
    (B, N, 3, 6) when ``every > 0`` (NaN after a divergence). The same outputs as
    :func:`biped_pin.fast._batch_kernel.run_batch`."""
    P, idx = mo.P, mo.idx
    dt, n_steps, hold, every, vmax = grid
    B = Kp.shape[0]
    for g in prange((B + LANES - 1) // LANES):
        runs = np.empty(LANES, dtype=np.int64)
        kp, kv = np.empty((6, LANES)), np.empty((6, LANES))
        x = np.empty((12, LANES))
        for ln in range(LANES):
            b = min(g * LANES + ln, B - 1)
            runs[ln] = b
            for i in range(6):
                kp[i, ln], kv[i, ln] = Kp[b, i, i], Kv[b, i, i]
                x[i, ln], x[6 + i, ln] = Q0[b, i], V0[b, i]
        X = np.zeros((4, 18, LANES))
        S, C = np.empty((6, LANES)), np.empty((6, LANES))
        tau, sat = np.zeros((6, LANES)), np.zeros((6, LANES))
        gq, cs = np.zeros((6, LANES)), np.zeros((6, LANES))
        Mp = np.zeros((LANES, 2, 6))
        Wr = np.zeros((NW, 6))  # the shared reference
        Wr[W_TREF, 0] = np.nan
        R = np.zeros((3, 6))
        W = np.zeros((LANES, NW, 6))  # per-lane sample workspace
        m = np.zeros((LANES, len(M_FIELDS), 6))
        s = np.zeros((LANES, len(S_FIELDS)))
        alive = np.ones(LANES, dtype=np.bool_)
        fail_row = np.zeros(LANES, dtype=np.int64)
        for ln in range(LANES):
            s[ln, _JF] = -1.0
            s[ln, _TF] = np.nan
        hint = 0
        half = 0.5 * dt
        c6 = dt / 6.0
        cont = hold == 0
        kh = 0
        ke = 0
        row = 0
        for k in range(n_steps + 1):
            last = k == n_steps
            t0 = k * dt
            for st in range(4):
                if st == 0:
                    for i in range(12):
                        for ln in range(LANES):
                            X[0, i, ln] = x[i, ln]
                    t = t0
                else:
                    hs = dt if st == 3 else half
                    for i in range(12):
                        for ln in range(LANES):
                            X[st, i, ln] = x[i, ln] + hs * X[st - 1, 6 + i, ln]
                    t = t0 + hs
                tick = cont or (st == 0 and kh == 0)
                if tick and t != Wr[W_TREF, 0]:
                    hint = reference(re.breaks, re.coeffs, re.periodic, t, Wr, hint)
                    for i in range(6):
                        R[0, i], R[1, i], R[2, i] = Wr[W_QD, i], Wr[W_VD, i], Wr[W_AD, i]
                _stage(P, idx, kind, kp, kv, lim, R, X, st, S, C, tick, st == 0, tau, sat,
                       Mp, gq, cs)  # fmt: skip
                if st == 0:
                    if t0 != Wr[W_TREF, 0]:  # ZOH between ticks: the sample's own reference
                        hint = reference(re.breaks, re.coeffs, re.periodic, t0, Wr, hint)
                    keep = every > 0 and (ke == 0 or last)
                    for ln in range(LANES):
                        if not alive[ln]:
                            continue
                        w = W[ln]
                        for r in (W_QD, W_VD, W_AD):
                            for i in range(6):
                                w[r, i] = Wr[r, i]
                        w[W_TREF, 0] = t0
                        for i in range(6):
                            w[W_Q, i], w[W_V, i] = x[i, ln], x[6 + i, ln]
                            w[W_A1, i] = X[0, 12 + i, ln]
                            w[W_TAU, i], w[W_SAT, i], w[W_G, i] = tau[i, ln], sat[i, ln], gq[i, ln]
                            w[W_CS, i] = cs[i, ln]
                        co = Law(kind, Kp[runs[ln]], Kv[runs[ln]], lim, True)
                        _, _, V, Vdot = sample(mo, co, Mp[ln], w)
                        accumulate(m[ln], s[ln], w, t0, V, Vdot, k)
                        if keep and ln < B - g * LANES:
                            b = runs[ln]
                            for i in range(6):
                                traj[b, row, 0, i] = x[i, ln]
                                traj[b, row, 1, i] = x[6 + i, ln]
                                traj[b, row, 2, i] = tau[i, ln]
                    if keep:
                        row += 1
                    if last:
                        break
            if last:
                break
            for i in range(12):
                for ln in range(LANES):
                    a, b2 = X[0, 6 + i, ln] + 2.0 * X[1, 6 + i, ln], 2.0 * X[2, 6 + i, ln]
                    x[i, ln] = x[i, ln] + c6 * (a + b2 + X[3, 6 + i, ln])
            kh = kh + 1 if kh + 1 < hold else 0
            ke = ke + 1 if ke + 1 < every else 0
            for ln in range(LANES):
                if not alive[ln]:
                    continue
                for i in range(6):
                    q, v = x[i, ln], x[6 + i, ln]
                    if not (math.isfinite(q) and math.isfinite(v)) or abs(v) > vmax:
                        alive[ln] = False
                        fail_row[ln] = row
                        s[ln, _ST] = 1.0
                        s[ln, _TF] = (k + 1) * dt
                        s[ln, _JF] = i
                        for j in range(6):
                            m[ln, _QF, j], m[ln, _VF, j] = x[j, ln], x[6 + j, ln]
                        for j in range(12):  # benign values from now on: no NaN, no libm
                            x[j, ln] = 0.0
                        break
        for ln in range(min(LANES, B - g * LANES)):
            b = runs[ln]
            if alive[ln]:
                for j in range(6):
                    m[ln, _QF, j], m[ln, _VF, j] = x[j, ln], x[6 + j, ln]
            elif every > 0:
                traj[b, fail_row[ln] :] = np.nan
            m_out[b] = m[ln]
            s_out[b] = s[ln]
