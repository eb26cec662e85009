"""The batched kernel: many runs of one model and reference, threads across runs (prange).

Each run accumulates its metrics over every sample of the dt grid (the samples of a
``record_every=1`` single run), and optionally writes q, v, tau every ``every`` steps.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from biped_pin.fast.kernel import (
    NW,
    W_E,
    W_Q,
    W_SAT,
    W_TAU,
    W_TREF,
    W_V,
    bad_joint,
    finish,
    sample,
    stage1,
)

__all__ = ["M_FIELDS", "S_FIELDS", "run_batch"]

M_FIELDS: tuple[str, ...] = (
    "sum_e2", "peak_e", "peak_tau", "sum_tau2", "peak_v", "peak_p", "sum_p", "sum_pos_p",
    "saturated", "q_final", "v_final", "first_e2", "first_tau2", "first_p", "first_pos_p",
    "last_e2", "last_tau2", "last_p", "last_pos_p",
)  # fmt: skip
"""Per-joint accumulators (B, len(M_FIELDS), 6): sums over samples, peaks, counts, ends."""
S_FIELDS: tuple[str, ...] = (
    "status", "fail_time", "fail_joint", "t_last", "n_samples", "dV_max", "Vdot_max", "V_first",
    "V_last",
)  # fmt: skip
"""Per-run scalars (B, len(S_FIELDS)): 0 complete / 1 diverged, time [s], joint, last sample
time [s], samples, largest V increase between samples [J], largest Vdot [W], V ends [J]."""

_SE2, _PE, _PT, _ST2, _PV, _PP, _SP, _SPP, _SAT, _QF, _VF = range(11)
_F0, _L0 = 11, 15  # first / last values of e^2, tau^2, p, max(p, 0)
_ST, _TF, _JF, _TL, _NS, _DV, _VDOT, _V0, _VL = range(9)


@njit(cache=True, inline="always")
def _accumulate(m, s, W, t, V, Vdot, n):
    for i in range(6):
        e, tau, v = W[W_E, i], W[W_TAU, i], W[W_V, i]
        p = tau * v
        vals = (e * e, tau * tau, p, max(p, 0.0))
        if n == 0:
            for f in range(4):
                m[_F0 + f, i] = vals[f]
        for f in range(4):
            m[_L0 + f, i] = vals[f]
        m[_SE2, i] += vals[0]
        m[_ST2, i] += vals[1]
        m[_SP, i] += vals[2]
        m[_SPP, i] += vals[3]
        m[_PE, i] = max(m[_PE, i], abs(e))
        m[_PT, i] = max(m[_PT, i], abs(tau))
        m[_PV, i] = max(m[_PV, i], abs(v))
        m[_PP, i] = max(m[_PP, i], abs(p))
        if W[W_SAT, i] > 0.0:
            m[_SAT, i] += 1.0
    if n == 0:
        s[_V0] = V
        s[_DV] = -math.inf
        s[_VDOT] = Vdot
    else:
        s[_DV] = max(s[_DV], V - s[_VL])
        s[_VDOT] = max(s[_VDOT], Vdot)
    s[_VL] = V
    s[_TL] = t
    s[_NS] = n + 1


@njit(cache=True, inline="always")
def _write(traj, b, row, W):
    for i in range(6):
        traj[b, row, 0, i] = W[W_Q, i]
        traj[b, row, 1, i] = W[W_V, i]
        traj[b, row, 2, i] = W[W_TAU, i]


@njit(cache=True, parallel=True)
def run_batch(
    mo, re, kind, Kp, Kv, lim, diag, Q0, V0, dt, n_steps, hold, every, vmax, m_out, s_out, traj
):
    """Runs b = 0..B-1 with gains Kp[b], Kv[b] (6, 6) from (Q0[b], V0[b]); metrics into
    m_out (B, 19, 6), s_out (B, 9); q, v, tau every ``every`` steps into traj (B, N, 3, 6)
    when ``every > 0`` (rows after a divergence are NaN)."""
    B = Kp.shape[0]
    for b in prange(B):
        W = np.zeros((NW, 6))
        W[W_TREF, 0] = np.nan
        Mp = np.zeros((2, 6))
        co = (kind, Kp[b], Kv[b], lim, diag[b])
        m = m_out[b]
        s = s_out[b]
        m[:, :] = 0.0
        s[:] = 0.0
        s[_JF] = -1.0
        s[_TF] = np.nan
        for i in range(6):
            W[W_Q, i] = Q0[b, i]
            W[W_V, i] = V0[b, i]
        hint = 0
        row = 0
        failed = False
        for k in range(n_steps + 1):
            hint = stage1(mo, re, co, k, dt, hold, Mp, W, hint)
            hint, _kin, _pot, V, Vdot = sample(mo, re, Kp[b], diag[b], k * dt, Mp, W, hint)
            _accumulate(m, s, W, k * dt, V, Vdot, k)
            if every > 0 and (k % every == 0 or k == n_steps):
                _write(traj, b, row, W)
                row += 1
            if k == n_steps:
                break
            hint = finish(mo, re, co, k, dt, hold, Mp, W, hint)
            bad = bad_joint(W, vmax)
            if bad >= 0:
                s[_ST] = 1.0
                s[_TF] = (k + 1) * dt
                s[_JF] = bad
                failed = True
                break
        for i in range(6):
            m[_QF, i] = W[W_Q, i]
            m[_VF, i] = W[W_V, i]
        if every > 0 and failed:
            for r in range(row, traj.shape[1]):
                for j in range(3):
                    for i in range(6):
                        traj[b, r, j, i] = np.nan
