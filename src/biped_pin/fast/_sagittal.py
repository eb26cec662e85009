"""Featherstone's planar (sagittal) spatial algebra, written as LLVM IR for one tree with its
constants folded: kinematics, ABA with external forces, gravity and energies of a tree whose
joints all move in the world y-z plane.

The environment scenarios (:func:`biped_pin.environment.build_scenario`) are planar: the leg
joints rotate about the world x axis and the pelvis slides along z (``treadmill``) or y, z
and turns about x (``planar``). Their dynamics are exactly those of planar rigid bodies
(Featherstone 2008, *Rigid Body Dynamics Algorithms*, sec. 2.16 "planar vectors"): 3-vectors
instead of 6-vectors, 3x3 transforms and inertias, about 8x fewer operations than the
spatial (6-D) ABA. Out-of-plane inertia terms and offsets along x only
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

Each function emits the arithmetic for the tree ``tr`` (a :class:`biped_pin.fast.environment.
SagittalTree`: its kinds, parents, placements, inertias, masses and armature become
constants) through :class:`biped_pin.fast._ir_arith.Arith`, unrolled over the bodies, on
values (floats or IR values) per coordinate; :mod:`biped_pin.fast._env_codegen` assembles them
into the environment kernel. Verified against Pinocchio's 6-D ABA by
:mod:`biped_pin.fast.environment` at first use and in ``tests/test_fast_environment.py``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from biped_pin.fast._ir_arith import Arith, Val

__all__ = ["REVOLUTE", "SLIDE_Y", "SLIDE_Z", "aba", "energies", "forward", "gravity", "project"]

REVOLUTE, SLIDE_Y, SLIDE_Z = 0, 1, 2
"""Joint kinds; the kind is also the index of the joint's motion axis in a planar vector."""

V3 = list[Val]
V4 = list[Val]


def _f(x: Any) -> float:
    return float(x)


def forward(
    a: Arith, tr: Any, q: list[Val], v: list[Val], sincos: Callable[[int, Val], tuple[Val, Val]]
) -> tuple[list[V4], list[V4], list[V3], list[V3]]:
    """Placements X_i = (c, s, ry, rz) at q, world poses (cos, sin, y, z) of each body frame,
    body velocities (w, vy, vz) and velocity-product accelerations bias_i = vel_i x (S_i qd_i),
    for joint positions ``q`` and velocities ``v``; ``sincos(i, q_i)`` emits (sin, cos)."""
    X: list[V4] = []
    pose: list[V4] = []
    vel: list[V3] = []
    bias: list[V3] = []
    for i in range(len(q)):
        ct, st = _f(tr.ct[i]), _f(tr.st[i])
        ry, rz = _f(tr.r[i, 0]), _f(tr.r[i, 1])
        kind = int(tr.kind[i])
        c: Val
        s: Val
        if kind == REVOLUTE:
            sq, cq = sincos(i, q[i])
            c = a.sub(a.mul(ct, cq), a.mul(st, sq))
            s = a.add(a.mul(st, cq), a.mul(ct, sq))
        else:
            c, s = ct, st
            if kind == SLIDE_Y:
                ry = a.add(ry, a.mul(q[i], ct))
                rz = a.add(rz, a.mul(q[i], st))
            else:
                ry = a.sub(ry, a.mul(q[i], st))
                rz = a.add(rz, a.mul(q[i], ct))
        X.append([c, s, ry, rz])
        j = int(tr.parent[i])
        if j < 0:
            pose.append([c, s, ry, rz])
            w: Val = 0.0
            vy: Val = 0.0
            vz: Val = 0.0
        else:
            pc, ps, py, pz = pose[j]
            pose.append([
                a.sub(a.mul(pc, c), a.mul(ps, s)),
                a.add(a.mul(ps, c), a.mul(pc, s)),
                a.sub(a.add(py, a.mul(pc, ry)), a.mul(ps, rz)),
                a.add(a.add(pz, a.mul(ps, ry)), a.mul(pc, rz)),
            ])  # fmt: skip
            w, vy, vz = _x_apply(a, X[i], *vel[j])
        out = [w, vy, vz]
        out[kind] = a.add(out[kind], v[i])
        vel.append(out)
        qd = v[i]
        if kind == REVOLUTE:
            bias.append([0.0, a.mul(out[2], qd), a.neg(a.mul(out[1], qd))])
        elif kind == SLIDE_Y:
            bias.append([0.0, 0.0, a.mul(out[0], qd)])
        else:
            bias.append([0.0, a.neg(a.mul(out[0], qd)), 0.0])
    return X, pose, vel, bias


def _x_apply(a: Arith, X: V4, m0: Val, m1: Val, m2: Val) -> tuple[Val, Val, Val]:
    """X m for a motion vector m (parent -> body)."""
    c, s, ry, rz = X
    e1 = a.sub(a.mul(s, ry), a.mul(c, rz))
    e2 = a.add(a.mul(c, ry), a.mul(s, rz))
    return (m0, a.add(a.add(a.mul(m0, e1), a.mul(c, m1)), a.mul(s, m2)),
            a.add(a.sub(a.mul(m0, e2), a.mul(s, m1)), a.mul(c, m2)))  # fmt: skip


def _xt_apply(a: Arith, X: V4, f0: Val, f1: Val, f2: Val) -> tuple[Val, Val, Val]:
    """X^T f for a force vector f (body -> parent)."""
    c, s, ry, rz = X
    e1 = a.sub(a.mul(s, ry), a.mul(c, rz))
    e2 = a.add(a.mul(c, ry), a.mul(s, rz))
    return (a.add(a.add(f0, a.mul(e1, f1)), a.mul(e2, f2)), a.sub(a.mul(c, f1), a.mul(s, f2)),
            a.add(a.mul(s, f1), a.mul(c, f2)))  # fmt: skip


def aba(
    a: Arith, tr: Any, X: list[V4], vel: list[V3], bias: list[V3], v: list[Val],
    tau: list[Val], fext: list[V3],
) -> list[Val]:  # fmt: skip
    """Articulated-body algorithm: M^-1 (tau + sum J^T f_ext - C v - g) [m/s^2, rad/s^2].

    ``X``, ``vel``, ``bias`` from :func:`forward` at (q, v); ``fext``: the external force on
    each body in its own frame (moment about its origin). Armature ``tr.armature`` adds to
    each joint's D; gravity enters as the world's acceleration -g.
    """
    n = len(v)
    g = [0.0, -_f(tr.gravity[1]), -_f(tr.gravity[2])]
    IA: list[list[list[Val]]] = []
    pA: list[list[Val]] = []
    for i in range(n):
        Ib = [[_f(tr.inertia[i, r, k]) for k in range(3)] for r in range(3)]
        w, vy, vz = vel[i]
        h1 = a.sum(a.mul(Ib[1][0], w), a.mul(Ib[1][1], vy), a.mul(Ib[1][2], vz))
        h2 = a.sum(a.mul(Ib[2][0], w), a.mul(Ib[2][1], vy), a.mul(Ib[2][2], vz))
        # pA = vel x* (I vel) - f_ext with crf(vel) = [[0, -vz, vy], [0, 0, -w], [0, w, 0]]
        pA.append([
            a.sub(a.add(a.neg(a.mul(vz, h1)), a.mul(vy, h2)), fext[i][0]),
            a.sub(a.neg(a.mul(w, h2)), fext[i][1]),
            a.sub(a.mul(w, h1), fext[i][2]),
        ])  # fmt: skip
        IA.append([list(row) for row in Ib])
    D: list[Val] = [0.0] * n
    u: list[Val] = [0.0] * n
    for i in range(n - 1, -1, -1):
        k = int(tr.kind[i])  # S = e_k: U = IA[:, k], D = IA[k, k] + armature, u = tau - pA[k]
        A_ = IA[i]
        d = a.add(A_[k][k], _f(tr.armature[i]))
        D[i] = d
        u[i] = a.sub(tau[i], pA[i][k])
        j = int(tr.parent[i])
        if j < 0:
            continue
        U = [A_[0][k], A_[1][k], A_[2][k]]
        rd = a.div(1.0, d)
        Ud = [a.mul(U[r], rd) for r in range(3)]
        Ia = [[a.sub(A_[r][c], a.mul(Ud[r], U[c])) for c in range(3)] for r in range(3)]
        ud = a.mul(u[i], rd)
        b0, b1, b2 = bias[i]
        p = [a.sum(pA[i][r], a.mul(Ia[r][0], b0), a.mul(Ia[r][1], b1), a.mul(Ia[r][2], b2),
                   a.mul(U[r], ud)) for r in range(3)]  # fmt: skip
        f0, f1, f2 = _xt_apply(a, X[i], *p)
        pA[j] = [a.add(pA[j][0], f0), a.add(pA[j][1], f1), a.add(pA[j][2], f2)]
        c, s, ry, rz = X[i]
        e1 = a.sub(a.mul(s, ry), a.mul(c, rz))  # X = [[1, 0, 0], [e1, c, s], [e2, -s, c]]
        e2 = a.add(a.mul(c, ry), a.mul(s, rz))
        Xm = [[1.0, 0.0, 0.0], [e1, c, s], [e2, a.neg(s), c]]
        T = [[a.sum(*(a.mul(Ia[r][m], Xm[m][col]) for m in range(3))) for col in range(3)]
             for r in range(3)]  # fmt: skip
        P = IA[j]
        for r in range(3):
            for col in range(r, 3):
                add = a.sum(*(a.mul(Xm[m][r], T[m][col]) for m in range(3)))
                P[r][col] = a.add(P[r][col], add)
                if col != r:
                    P[col][r] = P[r][col]
    qdd: list[Val] = []
    acc: list[V3] = []
    for i in range(n):
        j = int(tr.parent[i])
        src = g if j < 0 else acc[j]
        a0, a1, a2 = _x_apply(a, X[i], *src)
        a0, a1, a2 = a.add(a0, bias[i][0]), a.add(a1, bias[i][1]), a.add(a2, bias[i][2])
        k = int(tr.kind[i])
        A_ = IA[i]
        num = a.sub(a.sub(a.sub(u[i], a.mul(A_[0][k], a0)), a.mul(A_[1][k], a1)),
                    a.mul(A_[2][k], a2))  # fmt: skip
        x = a.div(num, D[i])
        qdd.append(x)
        out = [a0, a1, a2]
        out[k] = a.add(out[k], x)
        acc.append(out)
    return qdd


def gravity(a: Arith, tr: Any, pose: list[V4], gy: Val, gz: Val) -> list[Val]:
    """Generalized gravity g(q) = dV/dq [N, N m] under the world gravity (0, gy, gz) [m/s^2]
    from the world poses of :func:`forward`.

    With the subtree sums (M, sum m c_y, sum m c_z) of mass and first mass moments [kg, kg m]:
    a revolute joint at o turns every centre of mass below it about x, g_i = g_y (M_z - M o_z)
    - g_z (M_y - M o_y); a slide along the world direction u moves them all, g_i = -M (g . u)
    (V = -sum m g . c, Pinocchio's potential). The revolute rows depend on the bodies'
    orientation only through g x d (d = M_c - M o): the rows of a subtree hanging from a body
    turned by R in the world equal those of the same subtree on a level base under the
    gravity R g (how the controller's legs-only g is evaluated).
    """
    n = len(pose)
    sub: list[list[Val]] = []
    for i in range(n):
        c, s, y, z = pose[i]
        m, cy, cz = _f(tr.mass[i]), _f(tr.com[i, 0]), _f(tr.com[i, 1])
        sub.append([m, a.mul(m, a.sub(a.add(y, a.mul(c, cy)), a.mul(s, cz))),
                    a.mul(m, a.add(a.add(z, a.mul(s, cy)), a.mul(c, cz)))])  # fmt: skip
    out: list[Val] = [0.0] * n
    for i in range(n - 1, -1, -1):
        m, my, mz = sub[i]
        c, s, y, z = pose[i]
        k = int(tr.kind[i])
        if k == REVOLUTE:
            out[i] = a.sub(a.mul(gy, a.sub(mz, a.mul(m, z))), a.mul(gz, a.sub(my, a.mul(m, y))))
        elif k == SLIDE_Y:  # the body frame's y axis in the world: (c, s)
            out[i] = a.neg(a.mul(m, a.add(a.mul(gy, c), a.mul(gz, s))))
        else:  # its z axis: (-s, c)
            out[i] = a.neg(a.mul(m, a.add(a.neg(a.mul(gy, s)), a.mul(gz, c))))
        j = int(tr.parent[i])
        if j >= 0:
            sub[j] = [a.add(sub[j][0], m), a.add(sub[j][1], my), a.add(sub[j][2], mz)]
    return out


def project(a: Arith, tr: Any, X: list[V4], fext: list[V3]) -> list[Val]:
    """Generalized force [N, N m] of the external body forces ``fext``: out_i = S_i^T (sum
    over i's subtree of the forces moved to body i), i.e. sum J^T f."""
    n = len(fext)
    f = [list(x) for x in fext]
    out: list[Val] = [0.0] * n
    for i in range(n - 1, -1, -1):
        out[i] = f[i][int(tr.kind[i])]
        j = int(tr.parent[i])
        if j >= 0:
            f0, f1, f2 = _xt_apply(a, X[i], *f[i])
            f[j] = [a.add(f[j][0], f0), a.add(f[j][1], f1), a.add(f[j][2], f2)]
    return out


def energies(a: Arith, tr: Any, pose: list[V4], vel: list[V3], v: list[Val]) -> tuple[Val, Val]:
    """Kinetic (1/2 v'Mv with armature) and potential energy [J] from :func:`forward`'s poses
    and velocities; the potential is Pinocchio's, -sum m g . c (zero at the world origin)."""
    ke: Val = 0.0
    pe: Val = 0.0
    gy, gz = _f(tr.gravity[1]), _f(tr.gravity[2])
    for i in range(len(v)):
        Ib = [[_f(tr.inertia[i, r, k]) for k in range(3)] for r in range(3)]
        for r in range(3):
            row = a.sum(*(a.mul(Ib[r][k], vel[i][k]) for k in range(3)))
            ke = a.add(ke, a.mul(vel[i][r], row))
        ke = a.add(ke, a.mul(_f(tr.armature[i]), a.mul(v[i], v[i])))
        c, s, y, z = pose[i]
        cy = a.sub(a.add(y, a.mul(c, _f(tr.com[i, 0]))), a.mul(s, _f(tr.com[i, 1])))
        cz = a.add(a.add(z, a.mul(s, _f(tr.com[i, 0]))), a.mul(c, _f(tr.com[i, 1])))
        pe = a.sub(pe, a.mul(_f(tr.mass[i]), a.add(a.mul(gy, cy), a.mul(gz, cz))))
    return a.mul(0.5, ke), pe
