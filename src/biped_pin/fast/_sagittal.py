"""Featherstone's planar (sagittal) spatial algebra, compiled: kinematics, ABA with external
forces, gravity RNEA and energies of a tree whose joints all move in the world y-z plane.

The environment scenarios (:func:`biped_pin.environment.build_scenario`) are planar: the leg
joints rotate about the world x axis and the pelvis slides along z (``treadmill``) or y, z
and turns about x (``planar``). Their dynamics are exactly those of planar rigid bodies
(Featherstone 2008, *Rigid Body Dynamics Algorithms*, sec. 2.16 "planar vectors"): 3-vectors
instead of 6-vectors, 3x3 transforms and inertias, about 8x fewer operations than the 6-D
tree of :mod:`biped_pin.fast._spatial`. Out-of-plane inertia terms and offsets along x only
load the joints' constraint reactions, never the accelerations.

Conventions (one body frame per joint, Pinocchio's joint frames restricted to the plane):
motion ``(w, vy, vz)`` (angular rate about +x [rad/s], linear velocity of the frame origin
[m/s] in the body's y-z axes), force ``(n, fy, fz)`` (moment about +x at the origin [N m],
force [N]). A body's placement in its parent is ``(c, s, ry, rz)``: the cosine and sine of its
angle and its origin [m] in the parent's axes, so the motion transform parent -> body is

    X = [[1, 0, 0], [s ry - c rz, c, s], [c ry + s rz, -s, c]]

and the force transform body -> parent is its transpose. Joint kinds: ``REVOLUTE`` (about
x, S = (1, 0, 0)), ``SLIDE_Y`` and ``SLIDE_Z`` (prismatic along the joint frame's y / z axis,
S = (0, 1, 0) / (0, 0, 1)). The tree is in parent-before-child order; index -1 is the world.
Verified against Pinocchio's 6-D ABA by :mod:`biped_pin.fast.environment` at first use.
"""

from __future__ import annotations

import math

from numba import njit

from biped_pin.fast.trig import FAST_LIMIT, sincos

REVOLUTE, SLIDE_Y, SLIDE_Z = 0, 1, 2
"""Joint kinds; the kind is also the index of the joint's motion axis in a planar vector."""


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def forward(tr, q, v, X, pose, vel, bias):  # pragma: no cover - compiled
    """Placements ``X`` (n, 4) = (c, s, ry, rz) at q, world poses ``pose`` (n, 4) = (cos,
    sin, y, z) of each body frame, body velocities ``vel`` (n, 3) and velocity-product
    accelerations ``bias`` (n, 3) = vel x (S qd), for joint positions q and velocities v."""
    tct, tst, tr_r, tkind, tparent = tr.ct, tr.st, tr.r, tr.kind, tr.parent  # hoisted: no
    for i in range(q.shape[0]):  # reference counting per access in the loop
        ct, st, ry, rz = tct[i], tst[i], tr_r[i, 0], tr_r[i, 1]
        kind = tkind[i]
        if kind == REVOLUTE:
            if abs(q[i]) <= FAST_LIMIT:  # the kernels' polynomial sine and cosine
                sq, cq = sincos(q[i])
            else:
                sq, cq = math.sin(q[i]), math.cos(q[i])
            c, s = ct * cq - st * sq, st * cq + ct * sq
        else:
            c, s = ct, st
            if kind == SLIDE_Y:
                ry += q[i] * ct
                rz += q[i] * st
            else:
                ry -= q[i] * st
                rz += q[i] * ct
        X[i, 0], X[i, 1], X[i, 2], X[i, 3] = c, s, ry, rz
        j = tparent[i]
        if j < 0:
            pose[i, 0], pose[i, 1], pose[i, 2], pose[i, 3] = c, s, ry, rz
            w, vy, vz = 0.0, 0.0, 0.0
        else:
            pc, ps = pose[j, 0], pose[j, 1]
            pose[i, 0] = pc * c - ps * s
            pose[i, 1] = ps * c + pc * s
            pose[i, 2] = pose[j, 2] + pc * ry - ps * rz
            pose[i, 3] = pose[j, 3] + ps * ry + pc * rz
            w = vel[j, 0]
            vy = w * (s * ry - c * rz) + c * vel[j, 1] + s * vel[j, 2]
            vz = w * (c * ry + s * rz) - s * vel[j, 1] + c * vel[j, 2]
        vel[i, 0], vel[i, 1], vel[i, 2] = w, vy, vz
        vel[i, kind] += v[i]
        # bias = vel x (S qd): crm(vel) e_kind qd
        qd = v[i]
        if kind == REVOLUTE:
            bias[i, 0], bias[i, 1], bias[i, 2] = 0.0, vel[i, 2] * qd, -vel[i, 1] * qd
        elif kind == SLIDE_Y:
            bias[i, 0], bias[i, 1], bias[i, 2] = 0.0, 0.0, vel[i, 0] * qd
        else:
            bias[i, 0], bias[i, 1], bias[i, 2] = 0.0, -vel[i, 0] * qd, 0.0


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _x_apply(X, i, m0, m1, m2):  # pragma: no cover - compiled
    """X_i m for a motion vector m (parent -> body i)."""
    c, s, ry, rz = X[i, 0], X[i, 1], X[i, 2], X[i, 3]
    return m0, m0 * (s * ry - c * rz) + c * m1 + s * m2, m0 * (c * ry + s * rz) - s * m1 + c * m2


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _xt_apply(X, i, f0, f1, f2):  # pragma: no cover - compiled
    """X_i^T f for a force vector f (body i -> parent)."""
    c, s, ry, rz = X[i, 0], X[i, 1], X[i, 2], X[i, 3]
    return f0 + (s * ry - c * rz) * f1 + (c * ry + s * rz) * f2, c * f1 - s * f2, s * f1 + c * f2


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def aba(tr, X, vel, bias, v, tau, fext, out, IA, pA, acc, du):  # pragma: no cover - compiled
    """Articulated-body algorithm: out = M^-1 (tau + sum J^T f_ext - C v - g) [m/s^2, rad/s^2].

    ``X``, ``vel``, ``bias`` from :func:`forward` at (q, v); ``fext`` (n, 3): the external
    force on each body in its own frame (moment about its origin). Scratch: ``IA`` (n, 3, 3),
    ``pA``, ``acc`` (n, 3), ``du`` (n, 2). Armature ``tr.armature`` adds to each joint's D.
    """
    n = v.shape[0]
    Ib, kind, parent, arm = tr.inertia, tr.kind, tr.parent, tr.armature
    g0, g1, g2 = -tr.gravity[0], -tr.gravity[1], -tr.gravity[2]
    for i in range(n):
        w, vy, vz = vel[i, 0], vel[i, 1], vel[i, 2]
        h1 = Ib[i, 1, 0] * w + Ib[i, 1, 1] * vy + Ib[i, 1, 2] * vz
        h2 = Ib[i, 2, 0] * w + Ib[i, 2, 1] * vy + Ib[i, 2, 2] * vz
        # pA = vel x* (I vel) - f_ext with crf(vel) = [[0, -vz, vy], [0, 0, -w], [0, w, 0]]
        pA[i, 0] = -vz * h1 + vy * h2 - fext[i, 0]
        pA[i, 1] = -w * h2 - fext[i, 1]
        pA[i, 2] = w * h1 - fext[i, 2]
        for r in range(3):
            for k in range(3):
                IA[i, r, k] = Ib[i, r, k]
    for i in range(n - 1, -1, -1):
        k = kind[i]  # S = e_k: U = IA[:, k], D = IA[k, k] + armature, u = tau - pA[k]
        d = IA[i, k, k] + arm[i]
        u = tau[i] - pA[i, k]
        du[i, 0], du[i, 1] = d, u
        j = parent[i]
        if j < 0:
            continue
        U0, U1, U2 = IA[i, 0, k], IA[i, 1, k], IA[i, 2, k]
        a00 = IA[i, 0, 0] - U0 * U0 / d
        a01 = IA[i, 0, 1] - U0 * U1 / d
        a02 = IA[i, 0, 2] - U0 * U2 / d
        a11 = IA[i, 1, 1] - U1 * U1 / d
        a12 = IA[i, 1, 2] - U1 * U2 / d
        a22 = IA[i, 2, 2] - U2 * U2 / d
        b0, b1, b2 = bias[i, 0], bias[i, 1], bias[i, 2]
        ud = u / d
        p0 = pA[i, 0] + a00 * b0 + a01 * b1 + a02 * b2 + U0 * ud
        p1 = pA[i, 1] + a01 * b0 + a11 * b1 + a12 * b2 + U1 * ud
        p2 = pA[i, 2] + a02 * b0 + a12 * b1 + a22 * b2 + U2 * ud
        f0, f1, f2 = _xt_apply(X, i, p0, p1, p2)
        pA[j, 0] += f0
        pA[j, 1] += f1
        pA[j, 2] += f2
        c, s, ry, rz = X[i, 0], X[i, 1], X[i, 2], X[i, 3]
        e1, e2 = s * ry - c * rz, c * ry + s * rz  # X = [[1, 0, 0], [e1, c, s], [e2, -s, c]]
        t00 = a00 + a01 * e1 + a02 * e2  # T = Ia X, then IA[j] += X^T T
        t10 = a01 + a11 * e1 + a12 * e2
        t20 = a02 + a12 * e1 + a22 * e2
        t01 = a01 * c - a02 * s
        t11 = a11 * c - a12 * s
        t21 = a12 * c - a22 * s
        t02 = a01 * s + a02 * c
        t12 = a11 * s + a12 * c
        t22 = a12 * s + a22 * c
        IA[j, 0, 0] += t00 + e1 * t10 + e2 * t20
        IA[j, 0, 1] += t01 + e1 * t11 + e2 * t21
        IA[j, 0, 2] += t02 + e1 * t12 + e2 * t22
        IA[j, 1, 1] += c * t11 - s * t21
        IA[j, 1, 2] += c * t12 - s * t22
        IA[j, 2, 2] += s * t12 + c * t22
        IA[j, 1, 0] = IA[j, 0, 1]
        IA[j, 2, 0] = IA[j, 0, 2]
        IA[j, 2, 1] = IA[j, 1, 2]
    for i in range(n):
        j = parent[i]
        if j < 0:  # the world's acceleration: -gravity (gravity as a fictitious lift)
            a0, a1, a2 = _x_apply(X, i, g0, g1, g2)
        else:
            a0, a1, a2 = _x_apply(X, i, acc[j, 0], acc[j, 1], acc[j, 2])
        a0 += bias[i, 0]
        a1 += bias[i, 1]
        a2 += bias[i, 2]
        k = kind[i]
        qdd = (du[i, 1] - IA[i, 0, k] * a0 - IA[i, 1, k] * a1 - IA[i, 2, k] * a2) / du[i, 0]
        out[i] = qdd
        acc[i, 0], acc[i, 1], acc[i, 2] = a0, a1, a2
        acc[i, k] += qdd


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def gravity(tr, pose, out, sub, gy, gz):  # pragma: no cover - compiled
    """Generalized gravity g(q) = dV/dq [N, N m] under the world gravity (0, gy, gz) [m/s^2]
    from the world poses of :func:`forward`.

    With the subtree sums ``sub`` (n, 3) = (M, sum m c_y, sum m c_z) of mass and first mass
    moments [kg, kg m]: a revolute joint at o turns every centre of mass below it about x,
    g_i = g_y (M_z - M o_z) - g_z (M_y - M o_y); a slide along the world direction u moves
    them all, g_i = -M (g . u) (V = -sum m g . c, Pinocchio's potential). The revolute rows
    depend on the bodies' orientation only through g x d (d = M_c - M o): the rows of a
    subtree hanging from a body turned by R in the world equal those of the same subtree on a
    level base under the gravity R g (how the controller's legs-only g is evaluated).
    """
    n = out.shape[0]
    mass, com, kind, parent = tr.mass, tr.com, tr.kind, tr.parent
    for i in range(n):
        c, s, m = pose[i, 0], pose[i, 1], mass[i]
        sub[i, 0] = m
        sub[i, 1] = m * (pose[i, 2] + c * com[i, 0] - s * com[i, 1])
        sub[i, 2] = m * (pose[i, 3] + s * com[i, 0] + c * com[i, 1])
    for i in range(n - 1, -1, -1):
        m, my, mz = sub[i, 0], sub[i, 1], sub[i, 2]
        k = kind[i]
        if k == REVOLUTE:
            out[i] = gy * (mz - m * pose[i, 3]) - gz * (my - m * pose[i, 2])
        elif k == SLIDE_Y:  # the body frame's y axis in the world: (c, s)
            out[i] = -m * (gy * pose[i, 0] + gz * pose[i, 1])
        else:  # its z axis: (-s, c)
            out[i] = -m * (-gy * pose[i, 1] + gz * pose[i, 0])
        j = parent[i]
        if j >= 0:
            sub[j, 0] += m
            sub[j, 1] += my
            sub[j, 2] += mz


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def project(tr, X, fext, out, f):  # pragma: no cover - compiled
    """Generalized force [N, N m] of the external body forces ``fext`` (n, 3): out_i = S_i^T
    (sum over i's subtree of the forces moved to body i), i.e. sum J^T f; scratch ``f``."""
    n = out.shape[0]
    kind, parent = tr.kind, tr.parent
    for i in range(n):
        f[i, 0], f[i, 1], f[i, 2] = fext[i, 0], fext[i, 1], fext[i, 2]
    for i in range(n - 1, -1, -1):
        out[i] = f[i, kind[i]]
        j = parent[i]
        if j >= 0:
            f0, f1, f2 = _xt_apply(X, i, f[i, 0], f[i, 1], f[i, 2])
            f[j, 0] += f0
            f[j, 1] += f1
            f[j, 2] += f2


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def energies(tr, pose, vel, v):  # pragma: no cover - compiled
    """Kinetic (1/2 v'Mv with armature) and potential energy [J] from :func:`forward`'s poses
    and velocities; the potential is Pinocchio's, -sum m g . c (zero at the world origin)."""
    ke, pe = 0.0, 0.0
    Ib, arm, mass, com = tr.inertia, tr.armature, tr.mass, tr.com
    gy, gz = tr.gravity[1], tr.gravity[2]
    for i in range(v.shape[0]):
        for r in range(3):
            ke += vel[i, r] * (Ib[i, r, 0] * vel[i, 0] + Ib[i, r, 1] * vel[i, 1]
                               + Ib[i, r, 2] * vel[i, 2])  # fmt: skip
        ke += arm[i] * v[i] * v[i]
        c, s = pose[i, 0], pose[i, 1]
        cy = pose[i, 2] + c * com[i, 0] - s * com[i, 1]
        cz = pose[i, 3] + s * com[i, 0] + c * com[i, 1]
        pe -= mass[i] * (gy * cy + gz * cz)
    return 0.5 * ke, pe
