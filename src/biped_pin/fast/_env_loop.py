"""The compiled closed loop of environment runs (:mod:`biped_pin.fast.environment`).

Per RK4 stage: the reference (:func:`biped_pin.fast.kernel.reference`), the torque law on
the leg joints (:func:`~biped_pin.fast.kernel.pd_law`, clipped by
:func:`~biped_pin.fast.kernel.clip`), the environment's forces: foot contact
(:func:`biped_pin.environment.contact.contact_forces`, the very law of the Python path),
body-weight support, guidance, passive moments, joint friction and spasticity
(:func:`~biped_pin.environment.resistance.riener_edrich`, ``joint_friction``,
``stretch_reflex``), then the planar ABA (:mod:`biped_pin.fast._sagittal`) with the contact
forces applied to their bodies. How the terms combine mirrors
:func:`biped_pin.environment.environment_forces` term by term (support at the pelvis
coordinate, resistance mapped onto q by the roles' signs and offsets).

The structures: ``tr`` a :class:`~biped_pin.fast.environment.SagittalTree`, ``en`` an
:class:`~biped_pin.fast.environment.EnvLaw`, ``re`` a :class:`~biped_pin.fast.structs.Curve`,
``grid`` a :class:`~biped_pin.fast.structs.Steps`.

The stage (:func:`_stage`) and the loop (:func:`run`) allocate nothing (their scratch arrays
are made in Python) and are compiled without numba's reference counting (``_nrt=False``, a
numba flag): they only read and write arrays their caller owns. With it, each
of the ~50 arrays in the structures was incremented and decremented atomically per stage,
half of the loop's time (measured with ``perf``: the run's CPU 88 -> 47 ms, the same numbers
bit for bit).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from biped_pin.environment.contact import contact_forces, hertz_energy
from biped_pin.environment.resistance import joint_friction, riener_edrich, stretch_reflex
from biped_pin.fast import kernel as kn
from biped_pin.fast._env_law import feedforward
from biped_pin.fast._sagittal import aba, energies, forward, gravity, project

__all__ = ["N_GRF", "N_SCAL", "N_WORK", "legs_gravity", "loop_scratch", "run", "workspace"]

_NO_REFCOUNT: dict[str, Any] = {"_nrt": False}
"""numba's flag compiling a function without reference counting (module docstring)."""

N_GRF = 3
"""Ground reaction per foot: (F_y [N], F_z [N], centre of pressure y [m])."""
N_SCAL = 6
"""Scalars per sample: t [s], support force [N], kinetic, potential, contact elastic energy
[J], contact power [W]."""
N_WORK = 4
"""Work terms (:data:`biped_pin.sim.environment_record.WORK_TERMS`): actuators, support (+
guidance), resistance, contact."""


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _environment(tr, en, q, v, pose, vel, tau, fext, ch, cv, cf, grf):  # pragma: no cover
    """Add the environment's generalised forces to ``tau`` (support, guidance, resistance)
    and its contact forces to ``fext`` (per body, body frame); GRF per foot into ``grf``
    (2, 3). Returns (support force [N], and the power [W] of support + guidance, of the
    resistance and of the contact)."""
    n = q.shape[0]
    # every array field read once: numba counts references per access inside loops
    cbody, cpoint, cside, cstiff, claw = en.cbody, en.cpoint, en.cside, en.cstiff, en.claw
    ground = en.ground
    for i in range(n):
        fext[i, 0], fext[i, 1], fext[i, 2] = 0.0, 0.0, 0.0
    for f in range(2):  # (a name of one type only: numba unifies a reused name's types)
        grf[f, 0], grf[f, 1], grf[f, 2] = 0.0, 0.0, 0.0
    p_con = 0.0
    nc = cbody.shape[0]
    for p in range(nc):
        b = cbody[p]
        c, s = pose[b, 0], pose[b, 1]
        py, pz = cpoint[p, 0], cpoint[p, 1]
        ch[p] = pose[b, 3] + s * py + c * pz - ground
        ly, lz = vel[b, 1] - vel[b, 0] * pz, vel[b, 2] + vel[b, 0] * py
        cv[p, 0], cv[p, 1] = c * ly - s * lz, s * ly + c * lz
    contact_forces(ch, cv, en.belt, cstiff, claw[0], claw[1], claw[2], claw[3], claw[4],
                   claw[5], cf)  # fmt: skip
    for p in range(nc):
        b = cbody[p]
        c, s = pose[b, 0], pose[b, 1]
        fy, fz = cf[p, 0], cf[p, 1]
        ly, lz = c * fy + s * fz, -s * fy + c * fz
        py, pz = cpoint[p, 0], cpoint[p, 1]
        fext[b, 0] += py * lz - pz * ly
        fext[b, 1] += ly
        fext[b, 2] += lz
        p_con += cv[p, 0] * fy + cv[p, 1] * fz
        side = cside[p]
        y = pose[b, 2] + c * py - s * pz
        grf[side, 0] += fy
        grf[side, 1] += fz
        grf[side, 2] += y * fz - ch[p] * fy  # the moment; divided by F_z below
    for f in range(2):
        grf[f, 2] = grf[f, 2] / grf[f, 1] if grf[f, 1] > 0.0 else math.nan
    lift, p_sup = 0.0, 0.0
    iz, iy = en.iz, en.iy
    if iz >= 0:
        lift = max(en.lift0 + en.sk * (en.zref - q[iz]), 0.0)  # a harness never pushes
        tau[iz] += lift
        p_sup += lift * v[iz]
    if iy >= 0:
        fg = -en.gk * q[iy] - en.gd * v[iy]
        tau[iy] += fg
        p_sup += fg * v[iy]
    p_res = 0.0
    pidx, psign, poff, pscale = en.pidx, en.psign, en.poff, en.pscale
    for p in range(pidx.shape[0]):
        i0, i1, i2 = pidx[p, 0], pidx[p, 1], pidx[p, 2]
        s0, s1, s2 = psign[p, 0], psign[p, 1], psign[p, 2]
        m0, m1, m2 = riener_edrich(s0 * (q[i0] - poff[p, 0]), s1 * (q[i1] - poff[p, 1]),
                                   s2 * (q[i2] - poff[p, 2]))  # fmt: skip
        m0, m1, m2 = pscale * s0 * m0, pscale * s1 * m1, pscale * s2 * m2
        tau[i0] += m0
        tau[i1] += m1
        tau[i2] += m2
        p_res += m0 * v[i0] + m1 * v[i1] + m2 * v[i2]
    fidx = en.fidx
    for k in range(fidx.shape[0]):
        i = fidx[k]
        m = joint_friction(v[i], en.fvisc, en.fcoul, en.feps)
        tau[i] += m
        p_res += m * v[i]
    sidx, ssign = en.sidx, en.ssign
    for k in range(sidx.shape[0]):
        i, sg = sidx[k], ssign[k]
        m = sg * stretch_reflex(sg * v[i], en.sgain, en.sthr, en.sdir)
        tau[i] += m
        p_res += m * v[i]
    return lift, p_sup, p_res, p_con


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _legs_gravity(tr, en, pose, g, sub):  # pragma: no cover - compiled
    # the base of the legs turned by (c, s) in the world: R g (branch-free: a branch on the
    # base index here made the inlined gravity loops 10x slower)
    b, w = en.gbase, en.gweight
    c, s = w * pose[b, 0] + (1.0 - w), w * pose[b, 1]
    gy0, gz0 = tr.gravity[1], tr.gravity[2]
    gy, gz = c * gy0 - s * gz0, s * gy0 + c * gz0
    gravity(tr, pose, g, sub, gy, gz)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def legs_gravity(tr, en, q, out, ws):  # pragma: no cover - compiled
    """The controller's g [N m] at q (scenario order; read the leg rows): the legs-only
    (fixed-base) model's g_legs(q_legs), the pelvis's tilt taken out (see
    :func:`biped_pin.fast._sagittal.gravity`)."""
    X, pose, vel, bias, acc = ws[0], ws[1], ws[2], ws[3], ws[6]
    forward(tr, q, q, X, pose, vel, bias)
    _legs_gravity(tr, en, pose, out, acc)


def workspace(n: int, nc: int) -> tuple[np.ndarray, ...]:
    """Scratch arrays of a stage for n bodies and nc contact points (made in Python: numba
    spends seconds compiling a tuple of fresh arrays): placements, poses, velocities, bias
    accelerations (n, 4), (n, 4), (n, 3), (n, 3); ABA's IA (n, 3, 3), pA, acc (n, 3), D and u
    (n, 2); external forces (n, 3); contact heights (nc,), velocities and forces (nc, 2)."""
    return (np.zeros((n, 4)), np.zeros((n, 4)), np.zeros((n, 3)), np.zeros((n, 3)),
            np.zeros((n, 3, 3)), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 2)),
            np.zeros((n, 3)), np.zeros(nc), np.zeros((nc, 2)), np.zeros((nc, 2)))  # fmt: skip


@njit(cache=True, error_model="numpy", fastmath={"contract"}, **_NO_REFCOUNT)
def _stage(tr, en, re, t, q, v, W, hint, ws, g, tau, tau0, out, grf, pw):  # pragma: no cover
    """Closed-loop acceleration at (t, q, v) plus the generalised force ``tau0``: reference
    into W, leg torques into W[W_TAU] (law + stance feedforward, clipped; bm order), GRF,
    powers ``pw`` (4,) of :data:`N_WORK`; returns (hint, support force [N])."""
    X, pose, vel, bias, IA, pA, acc, du, fext, ch, cv, cf = ws
    hint = kn.reference(re.breaks, re.coeffs, re.periodic, t, W, hint)  # kernel.py's
    forward(tr, q, v, X, pose, vel, bias)
    for i in range(q.shape[0]):
        tau[i] = tau0[i]
    lift, pw[1], pw[2], pw[3] = _environment(tr, en, q, v, pose, vel, tau, fext, ch, cv, cf,
                                             grf)  # fmt: skip
    _legs_gravity(tr, en, pose, g, acc)  # acc: scratch here; pd_law drops it for PD
    project(tr, X, fext, W[kn.W_G], pA)  # contact's generalised force (stance feedforward)
    legs, kp, kv, lim, stance, kind = en.legs, en.kp, en.kv, en.lim, en.stance, en.kind
    fft, ffh = en.fft, en.ffh
    nl = legs.shape[0]
    for i in range(nl):
        W[kn.W_E, i] = W[kn.W_QD, i] - q[legs[i]]
        W[kn.W_DE, i] = W[kn.W_VD, i] - v[legs[i]]
    p_act = 0.0
    for i in range(nl):
        pe, dv = 0.0, 0.0
        for k in range(nl):
            pe += kp[i, k] * W[kn.W_E, k]
            dv += kv[i, k] * W[kn.W_DE, k]
        # + biped_pin.control.laws.stance_feedforward: -J_legs^T F, when on, weighted by
        # the schedule, + the inertial feedforward (_env_law.feedforward)
        w, ff = feedforward(fft, ffh, t, i)
        raw = kn.pd_law(kind, pe, dv, g[legs[i]]) - stance * w * W[kn.W_G, legs[i]] + ff
        W[kn.W_SAT, i] = 1.0 if abs(raw) > lim[i] else 0.0
        tl = kn.clip(raw, lim[i])
        W[kn.W_TAU, i] = tl
        tau[legs[i]] += tl
        p_act += tl * v[legs[i]]
    pw[0] = p_act
    aba(tr, X, vel, bias, v, tau, fext, out, IA, pA, acc, du)
    return hint, lift


def loop_scratch(n: int) -> tuple[np.ndarray, ...]:
    """Scratch arrays of :func:`run` for n bodies (made in Python: the loop allocates nothing
    and is compiled without reference counting): the workspace W (kn.NW, n), g, tau (n,), the
    stage's GRF (2, 3), q, v (n,), the RK4 stages Q, V, A (4, n), their powers P (4, 4) and the
    work (4,)."""
    return (np.zeros((kn.NW, max(n, 1))), np.zeros(n), np.zeros(n), np.zeros((2, 3)),
            np.zeros(n), np.zeros(n), np.zeros((4, n)), np.zeros((4, n)), np.zeros((4, n)),
            np.zeros((4, N_WORK)), np.zeros(N_WORK))  # fmt: skip


@njit(cache=True, error_model="numpy", fastmath={"contract"}, **_NO_REFCOUNT)
def run(
    tr, en, re, T0, Q0, V0, TAU0, grid, rec, scal, grf_rec, work_rec, sat, ws, sc
):  # pragma: no cover
    """RK4 from each initial state (T0[s] [s], Q0[s], V0[s]) in turn over ``grid``
    (continuous control) under the law plus the constant generalised force ``TAU0[s]`` (zero
    for a run), recording every ``grid.every``-th sample and the last of each, one after the
    other: ``rec`` (7, N, nv) = q, v, a, tau (leg torques in their scenario slots, zero on
    the root), q_des, v_des, a_des (legs in their slots); ``scal`` (:data:`N_SCAL`, N) = t,
    support force [N], kinetic, potential, contact elastic energy [J], contact power [W];
    ``grf_rec`` (N, 2, 3) per foot (right, left); ``work_rec`` (N, 4) cumulative work [J] of
    :data:`N_WORK` (RK4-weighted stage powers); ``sat`` (n_legs,) saturated-sample counts;
    ``ws`` from :func:`workspace`, ``sc`` from :func:`loop_scratch`. With ``grid.n_steps`` =
    0 each state gives its one sample: the closed loop's stage at m states (the verification
    and the step check). Returns (rows written, failed step or -1, failed coordinate)."""
    dt, n_steps, every, vmax = grid.dt, grid.n_steps, grid.every, grid.vmax
    n = Q0.shape[1]
    nl = en.legs.shape[0]
    nc = en.cbody.shape[0]
    ch, cstiff, exponent, legs = ws[9], en.cstiff, en.claw[0], en.legs
    W, g, tau, grf, q, v, Q, V, A, P, work = sc
    half, sixth = 0.5 * dt, dt / 6.0
    hint, row = np.int64(0), 0  # int64, not Literal[int](0): one compiled _stage
    for s0 in range(Q0.shape[0]):
        t0, tau0 = T0[s0], TAU0[s0]
        for i in range(n):
            q[i], v[i] = Q0[s0, i], V0[s0, i]
        for c in range(N_WORK):
            work[c] = 0.0
        for k in range(n_steps + 1):
            t = t0 + k * dt
            for st in range(4):  # one call site of the stage: compiled once, inlined by LLVM
                if st == 0:
                    hs = 0.0
                    for i in range(n):
                        Q[0, i], V[0, i] = q[i], v[i]
                else:
                    hs = dt if st == 3 else half
                    for i in range(n):
                        Q[st, i] = q[i] + hs * V[st - 1, i]
                        V[st, i] = v[i] + hs * A[st - 1, i]
                hint, lift = _stage(tr, en, re, t + hs, Q[st], V[st], W, hint, ws, g, tau,
                                    tau0, A[st], grf, P[st])  # fmt: skip
                if st > 0:
                    continue
                if k % every == 0 or k == n_steps:
                    kin, pot = energies(tr, ws[1], ws[2], v)
                    elastic = 0.0
                    for p in range(nc):
                        elastic += hertz_energy(-ch[p], cstiff[p], exponent)
                    for i in range(n):
                        rec[0, row, i], rec[1, row, i], rec[2, row, i] = q[i], v[i], A[0, i]
                    for i in range(nl):
                        j = legs[i]
                        rec[3, row, j] = W[kn.W_TAU, i]
                        rec[4, row, j] = W[kn.W_QD, i]
                        rec[5, row, j] = W[kn.W_VD, i]
                        rec[6, row, j] = W[kn.W_AD, i]
                        if W[kn.W_SAT, i] > 0.0:
                            sat[i] += 1
                    scal[0, row], scal[1, row], scal[2, row] = t, lift, kin
                    scal[3, row], scal[4, row], scal[5, row] = pot, elastic, P[0, 3]
                    for f in range(2):
                        for c in range(3):
                            grf_rec[row, f, c] = grf[f, c]
                    for c in range(N_WORK):
                        work_rec[row, c] = work[c]
                    row += 1
                if k == n_steps:
                    break
            if k == n_steps:
                break
            for i in range(n):
                q[i] = q[i] + sixth * (V[0, i] + 2.0 * V[1, i] + 2.0 * V[2, i] + V[3, i])
                v[i] = v[i] + sixth * (A[0, i] + 2.0 * A[1, i] + 2.0 * A[2, i] + A[3, i])
            for c in range(N_WORK):
                work[c] = work[c] + sixth * (P[0, c] + 2.0 * P[1, c] + 2.0 * P[2, c] + P[3, c])
            for i in range(n):
                if not (np.isfinite(q[i]) and np.isfinite(v[i]) and abs(v[i]) <= vmax):
                    return row, k, i
    return row, -1, -1
