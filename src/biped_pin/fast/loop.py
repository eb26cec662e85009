"""The compiled time loop: RK4 over the closed loop, recording or accumulating samples.

One loop serves single runs (``mode`` :data:`RECORD`: every ``every``-th sample into the
arrays of :class:`~biped_pin.sim.result.SimulationResult`) and batches (``mode``
:data:`ACCUMULATE`: per-run metrics over every sample, optional decimated q, v, tau). The
four RK4 stages of a step run in a loop over the rows of ``X`` (4, 18); stage s starts from
``x + h_s * X[s - 1, 6:]`` exactly like the Pinocchio path (``q2 = q + dt/2 v``, ``v2 = v +
dt/2 a1``, ...), and the sample of time k dt is the first stage of step k (its torque and
acceleration are those the Pinocchio path recomputes at that sample).

Callers go through :func:`step`: a RECORD call of the common run (``general`` None) runs the
model's generated code instead (:mod:`biped_pin.fast._planar_code`, the same operations), so
numba compiles :func:`run` only for the general runs and batches.
"""

from __future__ import annotations

import math

from numba import njit

from biped_pin.fast._loop_args import (  # defined without numba, re-exported
    ACCUMULATE,
    JACOBIAN,
    M_FIELDS,
    NO_REFCOUNT,
    RECORD,
    S_FIELDS,
    general,
    jacobian_outputs,
    record_outputs,
    scratch,
    step,
)
from biped_pin.fast.kernel import (
    COMPUTED_TORQUE,
    W_A1,
    W_AD,
    W_COS,
    W_E,
    W_Q,
    W_QD,
    W_SAT,
    W_SIN,
    W_TAU,
    W_TREF,
    W_V,
    W_VD,
    feedback,
    leg,
    leg_lean,
    reference,
    sample,
)
from biped_pin.fast.trig import stage_sincos

__all__ = [
    "ACCUMULATE",
    "JACOBIAN",
    "M_FIELDS",
    "NO_REFCOUNT",
    "RECORD",
    "S_FIELDS",
    "accumulate",
    "general",
    "jacobian_outputs",
    "record_outputs",
    "run",
    "scratch",
    "step",
]

_SE2, _PE, _PT, _ST2, _PV, _PP, _SP, _SPP, _SAT, _QF, _VF = range(11)
_F0, _L0 = 11, 15  # first / last values of e^2, tau^2, p, max(p, 0)
_ST, _TF, _JF, _TL, _NS, _DV, _VDOT, _V0, _VL = range(9)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _record(t, kin, pot, V, Vdot, W, rec6, rec1, sat, row):
    for i in range(6):
        v, tau = W[W_V, i], W[W_TAU, i]
        rec6[0, row, i] = W[W_Q, i]
        rec6[1, row, i] = v
        rec6[2, row, i] = W[W_A1, i]
        rec6[3, row, i] = tau
        rec6[4, row, i] = W[W_QD, i]
        rec6[5, row, i] = W[W_VD, i]
        rec6[6, row, i] = W[W_AD, i]
        rec6[7, row, i] = W[W_E, i]
        rec6[8, row, i] = tau * v
        if W[W_SAT, i] > 0.0:
            sat[i] += 1
    rec1[0, row] = t
    rec1[1, row] = V
    rec1[2, row] = Vdot
    rec1[3, row] = kin
    rec1[4, row] = pot


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def accumulate(m, s, W, t, V, Vdot, n):
    """One sample (state, torque, error and saturation flags in W) into the metrics m, s."""
    for i in range(6):
        e, tau, v = W[W_E, i], W[W_TAU, i], W[W_V, i]
        p = tau * v
        e2, t2, pp = e * e, tau * tau, max(p, 0.0)
        if n == 0:
            m[_F0, i], m[_F0 + 1, i], m[_F0 + 2, i], m[_F0 + 3, i] = e2, t2, p, pp
        m[_L0, i], m[_L0 + 1, i], m[_L0 + 2, i], m[_L0 + 3, i] = e2, t2, p, pp
        m[_SE2, i] += e2
        m[_ST2, i] += t2
        m[_SP, i] += p
        m[_SPP, i] += pp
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


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _accumulate(m, s, W, t, V, Vdot, n):
    """:func:`accumulate` behind a call: :func:`run` compiles its ACCUMULATE branch for every
    single run too, where it never executes (the lanes of :mod:`biped_pin.fast._lanes`
    inline :func:`accumulate` itself)."""
    accumulate(m, s, W, t, V, Vdot, n)


@njit(cache=True, error_model="numpy", fastmath={"contract"}, **NO_REFCOUNT)
def run(mo, re, co, general, grid, out, W, Mp, S, k0, k1, row, hint):
    """Steps k0 <= k < k1 of the grid ``grid`` (:class:`~biped_pin.fast.structs.Steps`) from
    the state in W[W_Q], W[W_V] (and the held torque W[W_TAU]); the sample of k1 ==
    grid.n_steps closes the run. ``mo``, ``re``, ``co``: :class:`~biped_pin.fast.structs.Legs`,
    ``Curve``, ``Law``.

    ``general`` (from :func:`general`): ``None`` compiles a loop of the lean legs only (numba
    prunes the general legs, :func:`~biped_pin.fast.kernel.leg` and
    :func:`~biped_pin.fast.kernel.feedback`, before typing them: the common run's first use
    compiles about half the code); ``True`` a loop of both, chosen per run as before (computed
    torque, full gains, limits, ZOH; the batch kernel).

    ``out`` (:class:`~biped_pin.fast.structs.Outputs`) RECORD: samples with k % every == 0
    (and the last) into rec6 (9, N, 6) / rec1 (5, N) from ``row``, saturated samples counted
    in ``sat``. ACCUMULATE: every sample into m (len(M_FIELDS), 6) / s (len(S_FIELDS),), and
    with every > 0 q, v, tau into traj[b, row]. JACOBIAN (:func:`jacobian_outputs`): step k
    is an evaluation of the first stage alone, at the reference row t = k // 24 with
    coordinate (k // 2) % 12 moved by +h (k even) or -h (k odd), the central differences
    into J[t] (the step check's linearisation: the run's own legs and law; dt = 0, k0 = 0,
    k1 = n_steps = 24 T - 1). ``S``: the scratch of :func:`scratch`.
    Returns (next row, failed step or -1, bad joint or -1, hint); after a failed step k the
    non-finite or runaway state of time (k + 1) dt is in W.
    """
    dt, n_steps, hold, every, vmax = grid
    mode, rec6, rec1, sat, m, s, traj, b, R, J, h = out
    P, idx = mo.P, mo.idx
    diag = co.diag
    X = S[0:4]  # the stage rows: q (0..5), v (6..11), a (12..17)
    x = S[4, 0:12]
    for i in range(6):
        x[i] = W[W_Q, i]
        x[6 + i] = W[W_V, i]
    half = 0.5 * dt
    c = dt / 6.0
    cont = hold == 0  # 0: continuous control; n >= 1: torque held over n steps (ZOH)
    lim = co.lim
    lean = cont and diag and co.kind != COMPUTED_TORQUE
    for i in range(6):
        lean = lean and not (abs(lim[i]) < math.inf)
    kpd, kvd = S[5, 0:6], S[5, 6:12]
    for i in range(6):
        kpd[i], kvd[i] = co.kp[i, i], co.kv[i, i]
    kh = k0 % hold if hold > 0 else 0
    ke = k0 % every if every > 0 else 1
    for k in range(k0, k1 + 1):
        last = k == k1
        if last and k1 != n_steps:
            break
        t0 = k * dt
        for st in range(4):
            if st == 0:
                if mode == JACOBIAN:  # evaluation k: the reference row and the moved state
                    rt, kk = k // 24, (k // 2) % 12
                    W[W_TREF, 0] = t0
                    for i in range(6):
                        W[W_QD, i], W[W_VD, i], W[W_AD, i] = R[rt, 0, i], R[rt, 1, i], R[rt, 2, i]
                        x[i], x[6 + i] = R[rt, 0, i], R[rt, 1, i]
                    x[kk] += h if k % 2 == 0 else -h
                for i in range(12):
                    X[0, i] = x[i]
                t = t0
            else:
                hs = dt if st == 3 else half
                for i in range(12):
                    X[st, i] = x[i] + hs * X[st - 1, 6 + i]
                t = t0 + hs
            tick = cont or (st == 0 and kh == 0)
            # the reference of every tick and of every sample (ZOH between ticks)
            if (tick or st == 0) and t != W[W_TREF, 0]:
                hint = reference(re.breaks, re.coeffs, re.periodic, t, W, hint)
            stage_sincos(X, st, W, W_SIN, W_COS)
            if general is None or lean:  # `general is None`: pruned to the lean legs
                for lg in range(2):  # one inlined copy
                    leg_lean(P, idx, lg, co.kind, kpd, kvd, st == 0, X, st, W, Mp)
            else:
                if tick and not diag:
                    feedback(co, X, st, W)
                for lg in range(2):  # one specialisation of leg (not one per literal leg)
                    leg(P, idx, lg, co, tick, st == 0, X, st, W, Mp)
            if st == 0 and mode == JACOBIAN:  # f(x + h e_kk), then the central difference
                rt, kk = k // 24, (k // 2) % 12
                for i in range(12):
                    if k % 2 == 0:
                        J[rt, i, kk] = X[0, 6 + i]
                    else:
                        J[rt, i, kk] = (J[rt, i, kk] - X[0, 6 + i]) / (2.0 * h)
                break
            if st == 0:
                keep = ke == 0 or last
                if mode == ACCUMULATE or keep:
                    for i in range(6):
                        W[W_Q, i] = x[i]
                        W[W_V, i] = x[6 + i]
                        W[W_A1, i] = X[0, 12 + i]
                    kin, pot, V, Vdot = sample(mo, co, Mp, W)
                    if general is None or mode == RECORD:  # lean: RECORD (accumulate pruned)
                        _record(t0, kin, pot, V, Vdot, W, rec6, rec1, sat, row)
                        row += 1
                    else:
                        _accumulate(m, s, W, t0, V, Vdot, k)
                        if every > 0 and keep:
                            for i in range(6):
                                traj[b, row, 0, i] = x[i]
                                traj[b, row, 1, i] = x[6 + i]
                                traj[b, row, 2, i] = W[W_TAU, i]
                            row += 1
                if last:
                    break
        if last:
            break
        if mode == JACOBIAN:
            continue
        for i in range(12):
            x[i] = x[i] + c * (X[0, 6 + i] + 2.0 * X[1, 6 + i] + 2.0 * X[2, 6 + i] + X[3, 6 + i])
        kh = kh + 1 if kh + 1 < hold else 0
        ke = ke + 1 if ke + 1 < every else 0
        for i in range(6):
            q, v = x[i], x[6 + i]
            if not (math.isfinite(q) and math.isfinite(v)) or abs(v) > vmax:
                for j in range(6):
                    W[W_Q, j] = x[j]
                    W[W_V, j] = x[6 + j]
                return row, k, i, hint
    for i in range(6):
        W[W_Q, i] = x[i]
        W[W_V, i] = x[6 + i]
    return row, -1, -1, hint
