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
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from biped_pin.environment.contact import contact_forces, hertz_energy
from biped_pin.environment.resistance import joint_friction, riener_edrich, stretch_reflex
from biped_pin.fast import kernel as kn
from biped_pin.fast._sagittal import aba, energies, forward, gravity, project

__all__ = ["N_GRF", "N_WORK", "accel", "legs_gravity", "run"]

N_GRF = 3
"""Ground reaction per foot: (F_y [N], F_z [N], centre of pressure y [m])."""
N_WORK = 4
"""Work terms (:data:`biped_pin.environment_record.WORK_TERMS`): actuators, support (+
guidance), resistance, contact."""


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _environment(tr, en, q, v, pose, vel, tau, fext, ch, cv, cf, grf):  # pragma: no cover
    """Add the environment's generalised forces to ``tau`` (support, guidance, resistance)
    and its contact forces to ``fext`` (per body, body frame); GRF per foot into ``grf``
    (2, 3). Returns (support force [N], and the power [W] of support + guidance, of the
    resistance and of the contact)."""
    n = q.shape[0]
    for i in range(n):
        fext[i, 0], fext[i, 1], fext[i, 2] = 0.0, 0.0, 0.0
    for s in range(2):
        grf[s, 0], grf[s, 1], grf[s, 2] = 0.0, 0.0, 0.0
    p_con = 0.0
    nc = en.cbody.shape[0]
    if nc:
        for p in range(nc):
            b = en.cbody[p]
            c, s = pose[b, 0], pose[b, 1]
            py, pz = en.cpoint[p, 0], en.cpoint[p, 1]
            ch[p] = pose[b, 3] + s * py + c * pz - en.ground
            ly, lz = vel[b, 1] - vel[b, 0] * pz, vel[b, 2] + vel[b, 0] * py
            cv[p, 0], cv[p, 1] = c * ly - s * lz, s * ly + c * lz
        law = en.claw
        contact_forces(ch, cv, en.belt, en.cstiff, law[0], law[1], law[2], law[3], law[4],
                       law[5], cf)  # fmt: skip
        for p in range(nc):
            b = en.cbody[p]
            c, s = pose[b, 0], pose[b, 1]
            fy, fz = cf[p, 0], cf[p, 1]
            ly, lz = c * fy + s * fz, -s * fy + c * fz
            py, pz = en.cpoint[p, 0], en.cpoint[p, 1]
            fext[b, 0] += py * lz - pz * ly
            fext[b, 1] += ly
            fext[b, 2] += lz
            p_con += cv[p, 0] * fy + cv[p, 1] * fz
            side = en.cside[p]
            y = pose[b, 2] + c * py - s * pz
            grf[side, 0] += fy
            grf[side, 1] += fz
            grf[side, 2] += y * fz - ch[p] * fy  # the moment; divided by F_z below
        for s in range(2):
            grf[s, 2] = grf[s, 2] / grf[s, 1] if grf[s, 1] > 0.0 else math.nan
    lift, p_sup = 0.0, 0.0
    if en.iz >= 0:
        lift = max(en.lift0 + en.sk * (en.zref - q[en.iz]), 0.0)  # a harness never pushes
        tau[en.iz] += lift
        p_sup += lift * v[en.iz]
    if en.iy >= 0:
        fg = -en.gk * q[en.iy] - en.gd * v[en.iy]
        tau[en.iy] += fg
        p_sup += fg * v[en.iy]
    p_res = 0.0
    for p in range(en.pidx.shape[0]):
        i0, i1, i2 = en.pidx[p, 0], en.pidx[p, 1], en.pidx[p, 2]
        s0, s1, s2 = en.psign[p, 0], en.psign[p, 1], en.psign[p, 2]
        m0, m1, m2 = riener_edrich(s0 * (q[i0] - en.poff[p, 0]), s1 * (q[i1] - en.poff[p, 1]),
                                   s2 * (q[i2] - en.poff[p, 2]))  # fmt: skip
        m0, m1, m2 = en.pscale * s0 * m0, en.pscale * s1 * m1, en.pscale * s2 * m2
        tau[i0] += m0
        tau[i1] += m1
        tau[i2] += m2
        p_res += m0 * v[i0] + m1 * v[i1] + m2 * v[i2]
    for i in en.fidx:
        m = joint_friction(v[i], en.fvisc, en.fcoul, en.feps)
        tau[i] += m
        p_res += m * v[i]
    for k in range(en.sidx.shape[0]):
        i, sg = en.sidx[k], en.ssign[k]
        m = sg * stretch_reflex(sg * v[i], en.sgain, en.sthr, en.sdir)
        tau[i] += m
        p_res += m * v[i]
    return lift, p_sup, p_res, p_con


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def accel(tr, en, re, q, v, tau0, out, grf):  # pragma: no cover - compiled
    """Accelerations ``out`` at (q, v), t = 0, of the closed loop plus the generalised force
    ``tau0`` (n,) (the stage of :func:`run`; with zero gains, the dynamics under ``tau0``);
    GRF into ``grf`` (2, 3). Returns (support force [N], contact power [W])."""
    n = q.shape[0]
    ws = _workspace(n, en.cbody.shape[0])
    W = np.zeros((kn.NW, max(n, 1)))
    pw = np.zeros(N_WORK)
    _, lift = _stage(tr, en, re, 0.0, q, v, W, 0, ws, np.zeros(n), np.zeros(n), tau0, out, grf,
                     pw)  # fmt: skip
    return lift, pw[3]


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _legs_gravity(tr, en, pose, g, sub):  # pragma: no cover - compiled
    gy, gz = tr.gravity[1], tr.gravity[2]
    if en.groot >= 0:  # the base of the legs turned by (c, s) in the world: R g
        c, s = pose[en.groot, 0], pose[en.groot, 1]
        gy, gz = c * gy - s * gz, s * gy + c * gz
    gravity(tr, pose, g, sub, gy, gz)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def legs_gravity(tr, en, q, out, ws):  # pragma: no cover - compiled
    """The controller's g [N m] at q (scenario order; read the leg rows): the legs-only
    (fixed-base) model's g_legs(q_legs), the pelvis's tilt taken out (see
    :func:`biped_pin.fast._sagittal.gravity`)."""
    X, pose, vel, bias, IA, pA, acc, du, fext, ch, cv, cf = ws
    forward(tr, q, q, X, pose, vel, bias)
    _legs_gravity(tr, en, pose, out, acc)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _workspace(n, nc):  # pragma: no cover - compiled
    return (np.zeros((n, 4)), np.zeros((n, 4)), np.zeros((n, 3)), np.zeros((n, 3)),
            np.zeros((n, 3, 3)), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 2)),
            np.zeros((n, 3)), np.zeros(nc), np.zeros((nc, 2)), np.zeros((nc, 2)))  # fmt: skip


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _stage(tr, en, re, t, q, v, W, hint, ws, g, tau, tau0, out, grf, pw):  # pragma: no cover
    """Closed-loop acceleration at (t, q, v) plus the generalised force ``tau0``: reference
    into W, leg torques into W[W_TAU] (law + stance feedforward, clipped; bm order), GRF,
    powers ``pw`` (4,) of :data:`N_WORK`; returns (hint, support force [N])."""
    X, pose, vel, bias, IA, pA, acc, du, fext, ch, cv, cf = ws
    hint = kn.reference(re.breaks, re.coeffs, re.periodic, t, W, hint)
    forward(tr, q, v, X, pose, vel, bias)
    for i in range(q.shape[0]):
        tau[i] = tau0[i]
    lift, pw[1], pw[2], pw[3] = _environment(tr, en, q, v, pose, vel, tau, fext, ch, cv, cf,
                                             grf)  # fmt: skip
    if en.kind == kn.PD_GRAVITY:
        _legs_gravity(tr, en, pose, g, acc)  # acc: scratch here
    if en.stance:  # the contact's generalised force into W[W_G] (scenario order)
        project(tr, X, fext, W[kn.W_G], pA)
    legs = en.legs
    nl = legs.shape[0]
    for i in range(nl):
        W[kn.W_E, i] = W[kn.W_QD, i] - q[legs[i]]
        W[kn.W_DE, i] = W[kn.W_VD, i] - v[legs[i]]
    p_act = 0.0
    for i in range(nl):
        pe, dv = 0.0, 0.0
        for k in range(nl):
            pe += en.kp[i, k] * W[kn.W_E, k]
            dv += en.kv[i, k] * W[kn.W_DE, k]
        raw = kn.pd_law(en.kind, pe, dv, g[legs[i]])
        if en.stance:
            raw -= W[kn.W_G, legs[i]]  # biped_pin.control.laws.stance_feedforward: -J_legs^T F
        W[kn.W_SAT, i] = 1.0 if abs(raw) > en.lim[i] else 0.0
        tl = kn.clip(raw, en.lim[i])
        W[kn.W_TAU, i] = tl
        tau[legs[i]] += tl
        p_act += tl * v[legs[i]]
    pw[0] = p_act
    aba(tr, X, vel, bias, v, tau, fext, out, IA, pA, acc, du)
    return hint, lift


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def run(tr, en, re, q, v, grid, rec, scal, grf_rec, work_rec, sat):  # pragma: no cover
    """RK4 from (q, v) at t = 0 over ``grid`` (continuous control), recording every
    ``grid.every``-th sample and the last: ``rec`` (7, N, nv) = q, v, a, tau (leg torques in
    their scenario slots, zero on the root), q_des, v_des, a_des (legs in their slots);
    ``scal`` (5, N) = t, support force [N], kinetic, potential, contact elastic energy [J];
    ``grf_rec`` (N, 2, 3) per foot (right, left); ``work_rec`` (N, 4) cumulative work [J] of
    :data:`N_WORK` (RK4-weighted stage powers); ``sat`` (n_legs,) saturated-sample counts.
    Returns (rows written, failed step or -1, failed coordinate)."""
    dt, n_steps, every, vmax = grid.dt, grid.n_steps, grid.every, grid.vmax
    n = q.shape[0]
    nl = en.legs.shape[0]
    nc = en.cbody.shape[0]
    ws = _workspace(n, nc)
    W = np.zeros((kn.NW, max(n, 1)))
    g = np.zeros(n)
    tau = np.zeros(n)
    grf = np.zeros((2, 3))
    Q, V, A = np.empty((4, n)), np.empty((4, n)), np.empty((4, n))
    P = np.zeros((4, N_WORK))
    work = np.zeros(N_WORK)
    tau0 = np.zeros(n)
    half, sixth = 0.5 * dt, dt / 6.0
    hint, row = 0, 0
    for k in range(n_steps + 1):
        t = k * dt
        for i in range(n):
            Q[0, i], V[0, i] = q[i], v[i]
        hint, lift = _stage(tr, en, re, t, Q[0], V[0], W, hint, ws, g, tau, tau0, A[0], grf,
                            P[0])  # fmt: skip
        if k % every == 0 or k == n_steps:
            kin, pot = energies(tr, ws[1], ws[2], v)
            elastic = 0.0
            for p in range(nc):
                elastic += hertz_energy(-ws[9][p], en.cstiff[p], en.claw[0])
            for i in range(n):
                rec[0, row, i], rec[1, row, i], rec[2, row, i] = q[i], v[i], A[0, i]
            for i in range(nl):
                j = en.legs[i]
                rec[3, row, j] = W[kn.W_TAU, i]
                rec[4, row, j] = W[kn.W_QD, i]
                rec[5, row, j] = W[kn.W_VD, i]
                rec[6, row, j] = W[kn.W_AD, i]
                if W[kn.W_SAT, i] > 0.0:
                    sat[i] += 1
            scal[0, row], scal[1, row], scal[2, row] = t, lift, kin
            scal[3, row], scal[4, row] = pot, elastic
            for s in range(2):
                for c in range(3):
                    grf_rec[row, s, c] = grf[s, c]
            for c in range(N_WORK):
                work_rec[row, c] = work[c]
            row += 1
        if k == n_steps:
            break
        for st in range(1, 4):
            hs = dt if st == 3 else half
            for i in range(n):
                Q[st, i] = q[i] + hs * V[st - 1, i]
                V[st, i] = v[i] + hs * A[st - 1, i]
            hint, lift = _stage(tr, en, re, t + hs, Q[st], V[st], W, hint, ws, g, tau, tau0,
                                A[st], grf, P[st])  # fmt: skip
        for i in range(n):
            q[i] = q[i] + sixth * (V[0, i] + 2.0 * V[1, i] + 2.0 * V[2, i] + V[3, i])
            v[i] = v[i] + sixth * (A[0, i] + 2.0 * A[1, i] + 2.0 * A[2, i] + A[3, i])
        for c in range(N_WORK):
            work[c] = work[c] + sixth * (P[0, c] + 2.0 * P[1, c] + 2.0 * P[2, c] + P[3, c])
        for i in range(n):
            if not (np.isfinite(q[i]) and np.isfinite(v[i]) and abs(v[i]) <= vmax):
                return row, k, i
    return row, -1, -1
