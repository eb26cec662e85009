"""Compiled general path: Featherstone ABA and gravity RNEA over a Pinocchio model's tree.

For fixed-base models whose joints are all one-degree-of-freedom revolute joints (``RX``,
``RY``, ``RZ``, ``RevoluteUnaligned``), :func:`try_tree` extracts the tree (parents, joint
placements, axes, spatial inertias, armature, gravity), checks the compiled ABA and
generalized gravity against Pinocchio at seeded random states (max error < 1e-10) and caches
the result per model; :func:`run` integrates the closed loop (PD + gravity or PD, continuous
control, fixed-step RK4) and records q [rad] and v [rad/s] with the same arithmetic as the
Pinocchio path of :func:`biped_pin.simulate`.

Spatial vectors follow Pinocchio: motion ``[linear; angular]``, force ``[force; torque]``,
each expressed in the joint's frame.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numba import njit

from biped_pin.fast import kernel as kn

__all__ = [
    "CONTROLLERS",
    "TOL",
    "TreeModel",
    "TreeRun",
    "aba",
    "clear_cache",
    "gravity",
    "run",
    "terms",
    "try_tree",
]

TOL = 1e-10
"""Largest accepted gap [rad/s^2, N m] between the compiled dynamics and Pinocchio's."""
CONTROLLERS: dict[str, int] = {"pd-gravity": 0, "pd": 1}
"""``BoundController.kind`` -> controller code of :func:`run`."""

_FIXED_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0)}
_FIXED_AXES["JointModelRZ"] = (0.0, 0.0, 1.0)
_N_CHECK = 20
_WS_PER_JOINT, _WS_FIXED = 68, 90  # scratch doubles of _aba / _gravity
_CACHE: dict[int, tuple[Any, TreeModel | None, str]] = {}


@dataclass(frozen=True, eq=False)
class TreeModel:
    """The tree of n revolute joints: ``parent`` (n,) index or -1, placement rotation ``R``
    (n, 3, 3) and translation ``p`` (n, 3) [m] in the parent joint's frame, unit ``axis``
    (n, 3), spatial inertia ``inertia`` (n, 6, 6) [kg, kg m, kg m^2] at the joint frame,
    ``armature`` (n,) [kg m^2], spatial ``gravity`` (6,) [m/s^2]; body ``mass`` (n,) [kg] and
    centre of mass ``lever`` (n, 3) [m] in the joint frame."""

    parent: np.ndarray
    R: np.ndarray
    p: np.ndarray
    axis: np.ndarray
    inertia: np.ndarray
    armature: np.ndarray
    gravity: np.ndarray
    mass: np.ndarray
    lever: np.ndarray

    def args(self) -> tuple[np.ndarray, ...]:
        """Arguments of the compiled functions, in order."""
        return (self.parent, self.R, self.p, self.axis, self.inertia, self.armature, self.gravity)


@dataclass(frozen=True, eq=False)
class TreeRun:
    """Output of :func:`run`: recorded ``t`` (N,) [s], ``q`` (N, n) [rad], ``v`` (N, n)
    [rad/s]; ``failure`` (time [s], joint index) of a divergence or None; ``wall`` [s]."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    failure: tuple[float, int] | None
    wall: float


def clear_cache() -> None:
    """Forget the verified trees."""
    _CACHE.clear()


def _extract(m: Any) -> tuple[TreeModel | None, str]:
    n = m.njoints - 1
    if n < 1 or m.nq != n or m.nv != n:
        return None, f"nq = {m.nq}, nv = {m.nv} for {n} joints: not all 1-dof joints"
    parent = np.empty(n, dtype=np.int64)
    R, p = np.empty((n, 3, 3)), np.empty((n, 3))
    axis, inertia = np.empty((n, 3)), np.empty((n, 6, 6))
    mass, lever = np.empty(n), np.empty((n, 3))
    for i in range(1, m.njoints):
        joint = m.joints[i]
        name = joint.shortname()
        if joint.idx_v != i - 1 or joint.idx_q != i - 1:
            return None, f"joint {m.names[i]!r} is not stored in tree order"
        if name in _FIXED_AXES:
            axis[i - 1] = _FIXED_AXES[name]
        elif name == "JointModelRevoluteUnaligned":
            axis[i - 1] = np.asarray(joint.extract().axis, dtype=float)
        else:
            return None, f"joint {m.names[i]!r} is a {name}, not a revolute RX/RY/RZ/unaligned"
        parent[i - 1] = int(m.parents[i]) - 1
        placement = m.jointPlacements[i]
        R[i - 1], p[i - 1] = placement.rotation, placement.translation
        inertia[i - 1] = m.inertias[i].matrix()
        mass[i - 1], lever[i - 1] = m.inertias[i].mass, m.inertias[i].lever
    gravity = np.asarray(m.gravity.vector, dtype=float).copy()
    armature = np.asarray(m.armature, dtype=float).copy()
    return TreeModel(parent, R, p, axis, inertia, armature, gravity, mass, lever), ""


def _verify(m: Any, tree: TreeModel) -> str:
    """Empty when ABA and gravity match Pinocchio at seeded random states, else the gap."""
    d = m.createData()
    rng = np.random.default_rng(20141023)
    n = m.nv
    worst = 0.0
    for _ in range(_N_CHECK):
        q, v, tau = rng.uniform(-2.0, 2.0, (3, n))
        tau *= 20.0
        theirs_a = pin.aba(m, d, q, v, tau)
        theirs_g = pin.computeGeneralizedGravity(m, d, q)
        gap_a = np.max(np.abs(aba(tree, q, v, tau) - theirs_a))
        gap_g = np.max(np.abs(gravity(tree, q) - theirs_g))
        M = pin.crba(m, d, q)
        M = np.triu(M) + np.triu(M, 1).T
        kin, pot = 0.5 * v @ M @ v, pin.computePotentialEnergy(m, d, q)
        tr = terms(tree, 1, np.zeros((n, n)), np.zeros((n, n)), np.full(n, np.inf),
                   q[None], v[None], q[None], v[None])  # fmt: skip
        gap_e = max(abs(tr[2][0] - kin), abs(tr[3][0] - pot), abs(tr[4][0] - v @ theirs_g))
        worst = max(worst, float(gap_a), float(gap_g), float(gap_e))
    if not worst < TOL:
        return f"the compiled tree dynamics differ from Pinocchio by {worst:.3g} (> {TOL:g})"
    return ""


def try_tree(bm: Any) -> tuple[TreeModel | None, str]:
    """The verified tree of a loaded model, or ``(None, reason)``; cached per Pinocchio model."""
    m = bm.model
    hit = _CACHE.get(id(m))
    if hit is not None and hit[0] is m:
        return hit[1], hit[2]
    tree, reason = _extract(m)
    if tree is not None:
        reason = _verify(m, tree)
        if reason:
            tree = None
    _CACHE[id(m)] = (m, tree, reason)
    return tree, reason


def aba(tree: TreeModel, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Joint accelerations [rad/s^2] at (q [rad], v [rad/s], tau [N m])."""
    n = tree.parent.size
    X, S, ws = _workspace(n)
    out = np.empty(n)
    _placements(tree.R, tree.p, tree.axis, np.asarray(q, float), X, S)
    _aba(tree.parent, X, S, tree.inertia, tree.armature, tree.gravity,
         np.asarray(v, float), np.asarray(tau, float), out, ws)  # fmt: skip
    return out


def gravity(tree: TreeModel, q: np.ndarray) -> np.ndarray:
    """Generalized gravity g(q) [N m] (RNEA at zero velocity and acceleration)."""
    n = tree.parent.size
    X, S, ws = _workspace(n)
    out = np.empty(n)
    _placements(tree.R, tree.p, tree.axis, np.asarray(q, float), X, S)
    _gravity(tree.parent, X, S, tree.inertia, tree.gravity, out, ws)
    return out


def _workspace(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return np.zeros((n, 6, 6)), np.zeros((n, 6)), np.zeros(_WS_PER_JOINT * n + _WS_FIXED)


@njit(cache=True, error_model="numpy")
def _placements(R, p, axis, q, X, S):  # pragma: no cover - compiled
    """X[i]: parent -> joint i motion transform at q; S[i] = [0; axis] motion subspace."""
    for i in range(q.shape[0]):
        kx, ky, kz = axis[i, 0], axis[i, 1], axis[i, 2]
        s, c = np.sin(q[i]), np.cos(q[i])
        t = 1.0 - c
        Rq = X[i, 3:, :3]  # scratch, zeroed below
        Rq[0, 0] = c + t * kx * kx
        Rq[0, 1] = t * kx * ky - s * kz
        Rq[0, 2] = t * kx * kz + s * ky
        Rq[1, 0] = t * kx * ky + s * kz
        Rq[1, 1] = c + t * ky * ky
        Rq[1, 2] = t * ky * kz - s * kx
        Rq[2, 0] = t * kx * kz - s * ky
        Rq[2, 1] = t * ky * kz + s * kx
        Rq[2, 2] = c + t * kz * kz
        for a in range(3):  # X[:3, :3] = Rt^T, Rt = R Rq (parent <- child rotation)
            for b in range(3):
                x = 0.0
                for k in range(3):
                    x += R[i, b, k] * Rq[k, a]
                X[i, a, b] = x
        px, py, pz = p[i, 0], p[i, 1], p[i, 2]
        for a in range(3):
            for b in range(3):
                X[i, a + 3, b + 3] = X[i, a, b]
                X[i, a + 3, b] = 0.0
            # row a of -Rt^T [p]x
            r0, r1, r2 = X[i, a, 0], X[i, a, 1], X[i, a, 2]
            X[i, a, 3] = -(r1 * pz - r2 * py)
            X[i, a, 4] = -(r2 * px - r0 * pz)
            X[i, a, 5] = -(r0 * py - r1 * px)
        S[i, 0], S[i, 1], S[i, 2] = 0.0, 0.0, 0.0
        S[i, 3], S[i, 4], S[i, 5] = kx, ky, kz


@njit(cache=True, inline="always", error_model="numpy")
def _crm(x, m, out):  # pragma: no cover - compiled
    """out = x cross m (motion-motion)."""
    out[0] = x[4] * m[2] - x[5] * m[1] + x[1] * m[5] - x[2] * m[4]
    out[1] = x[5] * m[0] - x[3] * m[2] + x[2] * m[3] - x[0] * m[5]
    out[2] = x[3] * m[1] - x[4] * m[0] + x[0] * m[4] - x[1] * m[3]
    out[3] = x[4] * m[5] - x[5] * m[4]
    out[4] = x[5] * m[3] - x[3] * m[5]
    out[5] = x[3] * m[4] - x[4] * m[3]


@njit(cache=True, inline="always", error_model="numpy")
def _crf(x, f, out):  # pragma: no cover - compiled
    """out = x cross* f (motion-force)."""
    out[0] = x[4] * f[2] - x[5] * f[1]
    out[1] = x[5] * f[0] - x[3] * f[2]
    out[2] = x[3] * f[1] - x[4] * f[0]
    out[3] = x[4] * f[5] - x[5] * f[4] + x[1] * f[2] - x[2] * f[1]
    out[4] = x[5] * f[3] - x[3] * f[5] + x[2] * f[0] - x[0] * f[2]
    out[5] = x[3] * f[4] - x[4] * f[3] + x[0] * f[1] - x[1] * f[0]


@njit(cache=True, error_model="numpy")
def _aba(parent, X, S, inertia, armature, grav, v, tau, out, ws):  # pragma: no cover
    """Featherstone's articulated-body algorithm: out = M(q)^-1 (tau - h(q, v)) [rad/s^2].

    ``X``, ``S`` from :func:`_placements`; ``ws`` (68 n + 90,) scratch.
    """
    n = parent.shape[0]
    IA = ws[: 36 * n].reshape((n, 6, 6))
    o = 36 * n
    Ia = ws[o : o + 36].reshape((6, 6))
    tmp = ws[o + 36 : o + 72].reshape((6, 6))
    o += 72
    vel = ws[o : o + 6 * n].reshape((n, 6))
    cor = ws[o + 6 * n : o + 12 * n].reshape((n, 6))
    pA = ws[o + 12 * n : o + 18 * n].reshape((n, 6))
    U = ws[o + 18 * n : o + 24 * n].reshape((n, 6))
    acc = ws[o + 24 * n : o + 30 * n].reshape((n, 6))
    o += 30 * n
    D = ws[o : o + n]
    u = ws[o + n : o + 2 * n]
    o += 2 * n
    sv = ws[o : o + 6]
    h = ws[o + 6 : o + 12]
    pa = ws[o + 12 : o + 18]
    for i in range(n):
        j = parent[i]
        for r in range(6):
            acc_r = S[i, r] * v[i]
            if j >= 0:
                for k in range(6):
                    acc_r += X[i, r, k] * vel[j, k]
            vel[i, r] = acc_r
            sv[r] = S[i, r] * v[i]
        _crm(vel[i], sv, cor[i])
        for r in range(6):
            s = 0.0
            for k in range(6):
                IA[i, r, k] = inertia[i, r, k]
                s += inertia[i, r, k] * vel[i, k]
            h[r] = s
        _crf(vel[i], h, pA[i])
    for i in range(n - 1, -1, -1):
        d = armature[i]
        ui = tau[i]
        for r in range(6):
            s = 0.0
            for k in range(6):
                s += IA[i, r, k] * S[i, k]
            U[i, r] = s
        for r in range(6):
            d += S[i, r] * U[i, r]
            ui -= S[i, r] * pA[i, r]
        D[i], u[i] = d, ui
        j = parent[i]
        if j < 0:
            continue
        for r in range(6):
            for k in range(6):
                Ia[r, k] = IA[i, r, k] - U[i, r] * U[i, k] / d
        for r in range(6):
            s = pA[i, r] + U[i, r] * ui / d
            for k in range(6):
                s += Ia[r, k] * cor[i, k]
            pa[r] = s
        for r in range(6):  # tmp = Ia X
            for k in range(6):
                s = 0.0
                for m in range(6):
                    s += Ia[r, m] * X[i, m, k]
                tmp[r, k] = s
        for r in range(6):  # IA[j] += X^T tmp, pA[j] += X^T pa
            s2 = 0.0
            for m in range(6):
                s2 += X[i, m, r] * pa[m]
            pA[j, r] += s2
            for k in range(6):
                s = 0.0
                for m in range(6):
                    s += X[i, m, r] * tmp[m, k]
                IA[j, r, k] += s
    for i in range(n):
        j = parent[i]
        for r in range(6):
            s = cor[i, r]
            for k in range(6):
                s += X[i, r, k] * (acc[j, k] if j >= 0 else -grav[k])
            acc[i, r] = s
        s = u[i]
        for r in range(6):
            s -= U[i, r] * acc[i, r]
        qdd = s / D[i]
        out[i] = qdd
        for r in range(6):
            acc[i, r] += S[i, r] * qdd


@njit(cache=True, error_model="numpy")
def _gravity(parent, X, S, inertia, grav, out, ws):  # pragma: no cover - compiled
    """Generalized gravity [N m]: RNEA with zero velocity and acceleration."""
    n = parent.shape[0]
    acc = ws[: 6 * n].reshape((n, 6))
    f = ws[6 * n : 12 * n].reshape((n, 6))
    for i in range(n):
        j = parent[i]
        for r in range(6):
            s = 0.0
            for k in range(6):
                s += X[i, r, k] * (acc[j, k] if j >= 0 else -grav[k])
            acc[i, r] = s
        for r in range(6):
            s = 0.0
            for k in range(6):
                s += inertia[i, r, k] * acc[i, k]
            f[i, r] = s
    for i in range(n - 1, -1, -1):
        s = 0.0
        for r in range(6):
            s += S[i, r] * f[i, r]
        out[i] = s
        j = parent[i]
        if j >= 0:
            for r in range(6):
                s = 0.0
                for m in range(6):
                    s += X[i, m, r] * f[i, m]
                f[j, r] += s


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
def _run(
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
    q0,
    v0,
    dt,
    n_steps,
    every,
    vmax,
    t_rec,
    q_rec,
    v_rec,
):  # pragma: no cover - compiled
    """RK4 loop of the Pinocchio path (:mod:`biped_pin._pinocchio_path`, continuous control);
    returns (recorded rows, failed step or -1, failed joint)."""
    n = q0.shape[0]
    W = np.zeros((kn.NW, max(n, 1)))
    X = np.zeros((n, 6, 6))
    S = np.zeros((n, 6))
    ws = np.zeros(_WS_PER_JOINT * n + _WS_FIXED)
    tau = np.empty(n)
    a1, a2, a3, a4 = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    q2, v2, q3, v3, q4, v4 = (np.empty(n), np.empty(n), np.empty(n),
                              np.empty(n), np.empty(n), np.empty(n))  # fmt: skip
    q, v = q0.copy(), v0.copy()
    half = 0.5 * dt
    sixth = dt / 6.0
    hint = 0
    t_rec[0] = 0.0
    q_rec[0], v_rec[0] = q, v
    row = 1
    for k in range(n_steps):
        t = k * dt
        hint = _accel(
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
            a1,
        )
        for i in range(n):
            q2[i] = q[i] + half * v[i]
            v2[i] = v[i] + half * a1[i]
        hint = _accel(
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
            t + half,
            q2,
            v2,
            W,
            hint,
            X,
            S,
            ws,
            tau,
            a2,
        )
        for i in range(n):
            q3[i] = q[i] + half * v2[i]
            v3[i] = v[i] + half * a2[i]
        hint = _accel(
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
            t + half,
            q3,
            v3,
            W,
            hint,
            X,
            S,
            ws,
            tau,
            a3,
        )
        for i in range(n):
            q4[i] = q[i] + dt * v3[i]
            v4[i] = v[i] + dt * a3[i]
        hint = _accel(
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
            t + dt,
            q4,
            v4,
            W,
            hint,
            X,
            S,
            ws,
            tau,
            a4,
        )
        bad = -1
        for i in range(n):
            q[i] = q[i] + sixth * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i])
            v[i] = v[i] + sixth * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i])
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


def run(
    tree: TreeModel,
    code: int,
    kp: np.ndarray,
    kv: np.ndarray,
    lim: np.ndarray,
    re: tuple[np.ndarray, np.ndarray, bool],
    q0: np.ndarray,
    v0: np.ndarray,
    dt: float,
    n_steps: int,
    every: int,
    vmax: float,
) -> TreeRun:
    """Integrate n_steps RK4 steps of size dt [s] from (q0 [rad], v0 [rad/s]) under
    ``tau = clip(Kp e + Kv de/dt [+ g(q)], -lim, lim)`` [N m] (``code`` from
    :data:`CONTROLLERS`); ``re = (breaks [s], coeffs, periodic)`` is the piecewise-quintic
    reference; records every ``every``-th step and the last."""
    n = tree.parent.size
    n_rec = -(-n_steps // every) + 1
    t_rec, q_rec, v_rec = np.empty(n_rec), np.empty((n_rec, n)), np.empty((n_rec, n))
    breaks, coeffs, periodic = re
    wall = time.perf_counter()
    row, fail, joint = _run(  # type: ignore[call-arg]
        *tree.args(), int(code), np.ascontiguousarray(kp, float), np.ascontiguousarray(kv, float),
        np.ascontiguousarray(lim, float), breaks, coeffs, bool(periodic),
        np.array(q0, float), np.array(v0, float), float(dt), int(n_steps), int(every),
        float(vmax), t_rec, q_rec, v_rec,
    )  # fmt: skip
    wall = time.perf_counter() - wall
    failure = None if fail < 0 else ((fail + 1) * dt, int(joint))
    return TreeRun(t_rec[:row], q_rec[:row], v_rec[:row], failure, wall)


def terms(
    tree: TreeModel,
    code: int,
    kp: np.ndarray,
    kv: np.ndarray,
    lim: np.ndarray,
    qd: np.ndarray,
    vd: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """At N samples (N, n) of reference qd [rad], vd [rad/s] and state q, v: torque tau
    [N m] (clipped at ``lim``), acceleration a [rad/s^2], kinetic energy 1/2 v'Mv (with
    armature) and potential energy [J], gravity power v'g(q) [W], and per joint the number of
    samples whose unclipped torque exceeded ``lim``."""
    N, n = q.shape
    tau, acc = np.empty((N, n)), np.empty((N, n))
    kin, pot, gpow = np.empty(N), np.empty(N), np.empty(N)
    sat = np.zeros(n, dtype=np.int64)
    _terms(  # type: ignore[call-arg]
        *tree.args(), tree.mass, tree.lever, int(code), np.ascontiguousarray(kp, float),
        np.ascontiguousarray(kv, float), np.ascontiguousarray(lim, float),
        np.ascontiguousarray(qd, float), np.ascontiguousarray(vd, float),
        np.ascontiguousarray(q, float), np.ascontiguousarray(v, float),
        tau, acc, kin, pot, gpow, sat,
    )  # fmt: skip
    return tau, acc, kin, pot, gpow, sat


@njit(cache=True, error_model="numpy")
def _terms(parent, R, p, axis, inertia, armature, grav, mass, lever, code, kp, kv, lim,
           qd, vd, q, v, tau, acc, kin, pot, gpow, sat):  # fmt: skip  # pragma: no cover
    N, n = q.shape
    X = np.zeros((n, 6, 6))
    S = np.zeros((n, 6))
    ws = np.zeros(_WS_PER_JOINT * n + _WS_FIXED)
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
