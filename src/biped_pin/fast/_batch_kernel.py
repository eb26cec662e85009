"""The batched kernel: many runs of one model and reference, threads across runs (prange).

Each run goes through :func:`biped_pin.fast.loop.run` in ACCUMULATE mode: metrics over every
sample of the dt grid (the samples of a ``record_every=1`` single run), and optionally q, v,
tau every ``every`` steps.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from biped_pin.fast.kernel import NW, W_Q, W_TREF, W_V
from biped_pin.fast.loop import ACCUMULATE, M_FIELDS, S_FIELDS, run
from biped_pin.fast.structs import Law, Outputs

__all__ = ["M_FIELDS", "S_FIELDS", "run_batch"]

_QF, _VF = M_FIELDS.index("q_final"), M_FIELDS.index("v_final")
_ST, _TF, _JF = S_FIELDS.index("status"), S_FIELDS.index("fail_time"), S_FIELDS.index("fail_joint")


@njit(cache=True, parallel=True, error_model="numpy", fastmath={"contract"})
def run_batch(mo, re, kind, Kp, Kv, lim, diag, Q0, V0, grid, m_out, s_out, traj):
    """Runs b = 0..B-1 with gains Kp[b], Kv[b] (6, 6) from (Q0[b], V0[b]) on the grid
    (:class:`~biped_pin.fast.structs.Steps`); metrics into m_out (B, len(M_FIELDS), 6), s_out
    (B, len(S_FIELDS)); q, v, tau every ``grid.every`` steps into traj (B, N, 3, 6) when
    ``every > 0`` (rows after a divergence are NaN)."""
    rec6, rec1, sat = np.empty((9, 0, 6)), np.empty((5, 0)), np.zeros(6, dtype=np.int64)
    R, J = np.empty((0, 3, 6)), np.empty((0, 12, 12))  # JACOBIAN only
    dt, n_steps, every = grid.dt, grid.n_steps, grid.every
    for b in prange(Kp.shape[0]):
        W = np.zeros((NW, 6))
        W[W_TREF, 0] = np.nan
        Mp = np.zeros((2, 6))
        S = np.zeros((6, 18))  # the loop's scratch (biped_pin.fast.loop.scratch)
        m = m_out[b]
        s = s_out[b]
        m[:, :] = 0.0
        s[:] = 0.0
        s[_JF] = -1.0
        s[_TF] = np.nan
        for i in range(6):
            W[W_Q, i] = Q0[b, i]
            W[W_V, i] = V0[b, i]
        co = Law(kind, Kp[b], Kv[b], lim, diag[b])
        out = Outputs(ACCUMULATE, rec6, rec1, sat, m, s, traj, b, R, J, 0.0)
        row, fail, joint, _ = run(mo, re, co, True, grid, out, W, Mp, S, 0, n_steps, 0, 0)
        if fail >= 0:
            s[_ST] = 1.0
            s[_TF] = (fail + 1) * dt
            s[_JF] = joint
            if every > 0:
                traj[b, row:] = np.nan
        for i in range(6):
            m[_QF, i] = W[W_Q, i]
            m[_VF, i] = W[W_V, i]
