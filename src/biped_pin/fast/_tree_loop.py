"""The compiled closed loop of :mod:`biped_pin.fast.tree`: reference, PD (+ gravity), clipping,
RK4 and the recorded samples, calling a model's generated dynamics through their addresses.

One compiled loop serves every model (cached by numba with the package); a model's gravity,
ABA and potential energy are machine code generated for it (:mod:`biped_pin.fast.
_tree_codegen`) and reached by :func:`_call` (an indirect call to an address passed in
``fns``). The arithmetic mirrors the Pinocchio path of :func:`biped_pin.simulate` operation by
operation (continuous control), so both give the same trajectory to rounding.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit, types
from numba.extending import intrinsic

from biped_pin.fast import kernel as kn
from biped_pin.fast._ir_writer import signature
from biped_pin.fast.trig import FAST_LIMIT, sincos

__all__ = ["run", "terms"]

GRAVITY, ABA, POTENTIAL = 0, 1, 2
"""Index of each generated function's address in ``fns`` (:data:`biped_pin.fast.
_tree_codegen.FUNCTIONS`)."""


def _call_at(typingctx, addr, sc, V, A, st):  # pragma: no cover - compile time
    """``double f(sc, V, A, st)`` at the address ``addr`` (the arrays' data pointers): an
    indirect call emitted into the caller (numba ``intrinsic``)."""
    sig = types.float64(addr, sc, V, A, st)

    def codegen(context, builder, signature_, args):
        ptrs = [
            context.make_array(ty)(context, builder, value).data
            for ty, value in zip(signature_.args[1:4], args[1:4], strict=True)
        ]
        fn = builder.inttoptr(args[0], signature().as_pointer())
        return builder.call(fn, [*ptrs, args[4]])

    return sig, codegen


_call: Any = intrinsic(_call_at)


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _closed(fns, co, W, Q, V, A, st, sc, rec):  # pragma: no cover - compiled
    """The closed loop at the state (Q[st], V[st]) and the reference in W: sin q and cos q
    into sc[0], sc[1], unclipped torque into sc[2], clipped sc[3], gravity sc[4] (PD + gravity,
    or ``rec``: a recorded sample), acceleration into A[st]; returns the kinetic energy [J]."""
    n = sc.shape[1]
    big = 0.0
    for i in range(n):
        sc[0, i], sc[1, i] = sincos(Q[st, i])
        big = max(big, abs(Q[st, i]))
    if big > FAST_LIMIT:  # a runaway state: libm's full range reduction
        for i in range(n):
            sc[0, i] = math.sin(Q[st, i])
            sc[1, i] = math.cos(Q[st, i])
    if co.kind == kn.PD_GRAVITY or rec:
        _call(fns[GRAVITY], sc, V, A, st)
    for i in range(n):
        if co.diag:
            pe = co.kp[i, i] * (W[kn.W_QD, i] - Q[st, i])
            dv = co.kv[i, i] * (W[kn.W_VD, i] - V[st, i])
        else:
            pe, dv = 0.0, 0.0
            for k in range(n):
                pe += co.kp[i, k] * (W[kn.W_QD, k] - Q[st, k])
            for k in range(n):
                dv += co.kv[i, k] * (W[kn.W_VD, k] - V[st, k])
        sc[2, i] = kn.pd_law(co.kind, pe, dv, sc[4, i])  # PD: g unused
        sc[3, i] = kn.clip(sc[2, i], co.lim[i])
    return _call(fns[ABA], sc, V, A, st)


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _sample(fns, co, W, Q, V, A, st, sc, ke, t, row, rec_x, rec_e, sat):  # pragma: no cover
    """Record sample ``row`` (time t [s]) of :func:`_closed`'s state, reference and outputs:
    ``rec_x[:, row]`` q, v, a, tau, q_des, v_des, a_des, error, power (tau v) and
    ``rec_e[:, row]`` t, V, dV/dt, kinetic and potential energy, gravity power v'g; counts the
    joints whose unclipped torque exceeds the limit. V = kinetic + e'Kp e / 2 and dV/dt =
    v'tau - v'g + e'Kp de/dt are :func:`biped_pin.sim._job.package`'s (eq. 29 of the paper)."""
    n = sc.shape[1]
    gp, vt, ekp, ekd = 0.0, 0.0, 0.0, 0.0
    for i in range(n):
        e = W[kn.W_QD, i] - Q[st, i]
        rec_x[0, row, i] = Q[st, i]
        rec_x[1, row, i] = V[st, i]
        rec_x[2, row, i] = A[st, i]
        rec_x[3, row, i] = sc[3, i]
        rec_x[4, row, i] = W[kn.W_QD, i]
        rec_x[5, row, i] = W[kn.W_VD, i]
        rec_x[6, row, i] = W[kn.W_AD, i]
        rec_x[7, row, i] = e
        rec_x[8, row, i] = sc[3, i] * V[st, i]
        gp += V[st, i] * sc[4, i]
        vt += V[st, i] * sc[3, i]
        for j in range(n):
            ek = e * co.kp[i, j]
            ekp += ek * (W[kn.W_QD, j] - Q[st, j])
            ekd += ek * (W[kn.W_VD, j] - V[st, j])
        if abs(sc[2, i]) > co.lim[i]:
            sat[i] += 1
    rec_e[0, row] = t
    rec_e[1, row] = ke + 0.5 * ekp
    rec_e[2, row] = vt - gp + ekd
    rec_e[3, row] = ke
    rec_e[4, row] = _call(fns[POTENTIAL], sc, V, A, st)
    rec_e[5, row] = gp


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def run(fns, co, re, q, v, grid, k0, k1, rec_x, rec_e, sat, W, sc, Q, V, A):  # pragma: no cover
    """Steps k0 <= k < k1 of the RK4 loop of the Pinocchio path (:mod:`biped_pin.
    _pinocchio_path`, continuous control) of the model whose generated functions are at
    ``fns`` under the law ``co`` tracking ``re`` (:mod:`biped_pin.fast.structs`) on ``grid``,
    from (q, v) at k0 dt, updated in place. Records the sample of every ``grid.every``-th step
    and the last (:func:`_sample`: ``rec_x`` (9, R, n), ``rec_e`` (6, R), ``sat`` (n,)); a
    sample's torque and acceleration are its step's first stage. Scratch: ``W`` (kn.NW, n),
    ``sc`` (5, n) zero, ``Q``, ``V``, ``A`` (4, n). Returns (failed step or -1, failed joint)."""
    dt, n_steps, every, vmax = grid.dt, grid.n_steps, grid.every, grid.vmax
    n = q.shape[0]
    W[kn.W_TREF, 0] = np.nan
    half, sixth = 0.5 * dt, dt / 6.0
    hint = np.int64(0)
    last = rec_e.shape[1] - 1
    for k in range(k0, k1 + 1 if k1 == n_steps else k1):  # k = n_steps: the last sample
        t = k * dt
        for st in range(4):
            hs = 0.0 if st == 0 else (dt if st == 3 else half)
            for i in range(n):
                if st == 0:
                    Q[0, i] = q[i]
                    V[0, i] = v[i]
                else:
                    Q[st, i] = q[i] + hs * V[st - 1, i]
                    V[st, i] = v[i] + hs * A[st - 1, i]
            if W[kn.W_TREF, 0] != t + hs:
                hint = kn.reference(re.breaks, re.coeffs, re.periodic, t + hs, W, hint)
            rec = st == 0 and (k % every == 0 or k == n_steps)
            ke = _closed(fns, co, W, Q, V, A, st, sc, rec)
            if rec:
                row = last if k == n_steps else k // every
                _sample(fns, co, W, Q, V, A, 0, sc, ke, t, row, rec_x, rec_e, sat)
                if k == n_steps:
                    return -1, -1
        for i in range(n):
            q[i] = q[i] + sixth * (V[0, i] + 2.0 * V[1, i] + 2.0 * V[2, i] + V[3, i])
            v[i] = v[i] + sixth * (A[0, i] + 2.0 * A[1, i] + 2.0 * A[2, i] + A[3, i])
        for i in range(n):
            if not (np.isfinite(q[i]) and np.isfinite(v[i]) and abs(v[i]) <= vmax):
                return k, i
    return -1, -1


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def terms(fns, co, qd, vd, q, v, rec_x, rec_e, sat, W, sc, A):  # pragma: no cover - compiled
    """At the samples (rows of qd, vd, q, v): what :func:`run` records (time and a_des 0),
    into rec_x, rec_e and sat; scratch as for :func:`run`, ``A`` (samples, n)."""
    for s_ in range(q.shape[0]):
        for i in range(q.shape[1]):
            W[kn.W_QD, i] = qd[s_, i]
            W[kn.W_VD, i] = vd[s_, i]
            W[kn.W_AD, i] = 0.0
        ke = _closed(fns, co, W, q, v, A, s_, sc, True)
        _sample(fns, co, W, q, v, A, s_, sc, ke, 0.0, s_, rec_x, rec_e, sat)
