"""Machine code of one model's tree dynamics, its constants folded: the tree kernel's core.

:func:`compile_dynamics` writes three functions of straight-line arithmetic for the tree of a
:class:`biped_pin.fast.tree.TreeModel` as LLVM IR and compiles them with numba's code
generator (no Python front end: about 0.1 s for a six-joint model); the compiled loop
:mod:`biped_pin.fast._tree_loop` calls them through their addresses. All three have the
signature of :func:`biped_pin.fast._ir_writer.signature` and read sin q, cos q from rows 0
and 1 of ``sc`` (5, n):

* ``gravity``: generalized gravity g(q) [N m] into ``sc[4]`` (RNEA at zero velocity and
  acceleration; Featherstone 2008, table 5.1, the base accelerating at -gravity);
* ``aba``: Featherstone's articulated-body algorithm (2008, table 7.1) at v = ``V[st]``
  [rad/s] and tau = ``sc[3]`` [N m], accelerations [rad/s^2] into ``A[st]``; returns the
  kinetic energy 1/2 v'M v [J] (armature included) from the body velocities and momenta of
  its first pass;
* ``potential``: returns the potential energy -sum m_i g . c_i [J] (Pinocchio's).

Every quantity is a float known when the code is written (placements, inertias, armature,
gravity, joint axes) or a named intermediate; products with an exact 0 and factors of exactly
1 are dropped while writing (:class:`biped_pin.fast._ir_writer.Writer`), so the code holds
only the arithmetic this model needs: a joint turning about a coordinate axis rotates with
four products, a body hanging from the fixed base has zero velocity bias, a leaf body's
articulated inertia is a constant. Spatial vectors follow Pinocchio: motion ``[v; w]``,
force ``[f; n]``, each in its joint's frame; the 6 x 6 inertias are kept as the blocks
``[[A, B], [B', C]]`` (A, C symmetric).
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from biped_pin.fast._ir_writer import Mat, Val, Vec, Writer, render

__all__ = ["FUNCTIONS", "compile_dynamics"]


def _skew(p: np.ndarray) -> list[list[float]]:
    x, y, z = (float(a) for a in p)
    return [[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]]


def _const(M: np.ndarray) -> Mat:
    return [[float(M[r, c]) for c in range(3)] for r in range(3)]


def _joint_rotation(w: Writer, axis: np.ndarray, s: str, c: str) -> Mat:
    """Rotation about the unit ``axis`` k by q (sin ``s``, cos ``c``), Rodrigues' formula
    c I + s [k]x + (1 - c) k k'; about a coordinate axis +-e_j the entries are exact (1 on
    the axis, c and +-s in the plane)."""
    k = [float(a) for a in axis]
    K = _skew(np.asarray(k))
    R: Mat = [[0.0] * 3 for _ in range(3)]
    if sorted(abs(x) for x in k) == [0.0, 0.0, 1.0]:
        j = int(np.argmax(np.abs(k)))
        ns = w.lin([(-1.0, 1.0, s)])
        for a in range(3):
            for b in range(3):
                if a == j or b == j:
                    R[a][b] = 1.0 if a == b else 0.0
                else:
                    R[a][b] = c if a == b else (s if K[a][b] > 0.0 else ns)
        return R
    t = w.lin([(-1.0, 1.0, c)], 1.0)
    for a in range(3):
        for b in range(3):
            rot = (1.0, 1.0, c) if a == b else (1.0, K[a][b], s)  # c I + s [k]x
            R[a][b] = w.lin([(k[a] * k[b], 1.0, t), rot])
    return R


_SERIAL = itertools.count()
FUNCTIONS = ("gravity", "aba", "potential")
"""The generated functions, in the order of :func:`compile_dynamics`'s addresses."""


def compile_dynamics(tree: Any, prefix: str = "biped_pin_tree") -> tuple[Any, tuple[int, int, int]]:
    """Compile the model's ``gravity``, ``aba`` and ``potential`` (module docstring) with
        numba's LLVM code generator (the host CPU's instructions, optimised at numba's level,
        products and sums contracted to FMA); returns the code library (keep it alive: it owns
        the machine code) and the three functions' addresses. Symbols are ``prefix``, a serial
    number unique in the process (numba's JIT has one symbol table) and the function's name."""
    from numba.core.compiler_lock import global_compiler_lock
    from numba.core.registry import cpu_target

    name = f"{prefix}_{next(_SERIAL)}"
    codegen = cpu_target.target_context.codegen()
    module = codegen._create_empty_module(name)
    n = int(tree.parent.size)
    for fname, writer in zip(
        FUNCTIONS, (_gravity(tree), _aba(tree), _potential(tree)), strict=True
    ):
        render(module, f"{name}_{fname}", writer, n)
    with global_compiler_lock:
        library = codegen.create_library(name)
        library.add_ir_module(module)
        library.finalize()
        addresses = tuple(library.get_pointer_to_function(f"{name}_{f}") for f in FUNCTIONS)
    return library, (addresses[0], addresses[1], addresses[2])


def _prologue(w: Writer, tree: Any) -> list[tuple[Mat, Vec]]:
    """Per joint: the parent <- joint rotation R = R_placement R_joint(q) and translation p."""
    out: list[tuple[Mat, Vec]] = []
    for i in range(tree.parent.size):
        s, c = w.load("sc", 0, i), w.load("sc", 1, i)
        Rq = _joint_rotation(w, tree.axis[i], s, c)
        Rp = _const(tree.R[i])
        R = Rq if np.array_equal(tree.R[i], np.eye(3)) else w.mm(Rp, Rq)
        out.append((R, [float(x) for x in tree.p[i]]))
    return out


def _blocks(I6: np.ndarray) -> tuple[Mat, Mat, Mat]:
    return _const(I6[:3, :3]), _const(I6[:3, 3:]), _const(I6[3:, 3:])


def _motion_in(w: Writer, R: Mat, p: Vec, v: Vec, om: Vec) -> tuple[Vec, Vec]:
    """A parent-frame motion (v, om) at the child joint, in its frame: R' (v + om x p), R' om."""
    return w.mtv(R, w.vadd(v, w.cross(om, p))), w.mtv(R, om)


def _force_out(w: Writer, R: Mat, p: Vec, f: Vec, n: Vec) -> tuple[Vec, Vec]:
    """A child-frame force (f, n) in the parent frame: R f, R n + p x R f."""
    fp = w.mv(R, f)
    return fp, w.vadd(w.mv(R, n), w.cross(p, fp))


def _inertia_mv(w: Writer, A: Mat, B: Mat, C: Mat, v: Vec, om: Vec) -> tuple[Vec, Vec]:
    """[A B; B' C] [v; om]."""
    f = [
        w.dot([(A[r][k], v[k]) for k in range(3)] + [(B[r][k], om[k]) for k in range(3)])
        for r in range(3)
    ]
    n = [
        w.dot([(B[k][r], v[k]) for k in range(3)] + [(C[r][k], om[k]) for k in range(3)])
        for r in range(3)
    ]
    return f, n


def _gravity(tree: Any) -> Writer:
    w = Writer()
    n = tree.parent.size
    X = _prologue(w, tree)
    base: Vec = [-float(x) for x in tree.gravity[:3]]  # the base accelerates at -g
    still: Vec = [0.0, 0.0, 0.0]
    acc: list[tuple[Vec, Vec]] = []
    f: list[list[Vec]] = []
    for i in range(n):
        R, p = X[i]
        j = int(tree.parent[i])
        a_lin, a_ang = (base, still) if j < 0 else acc[j]
        a = _motion_in(w, R, p, a_lin, a_ang)
        acc.append(a)
        A, B, C = _blocks(tree.inertia[i])
        fi, ni = _inertia_mv(w, A, B, C, a[0], a[1])
        f.append([fi, ni])
    for i in range(n - 1, -1, -1):
        R, p = X[i]
        fi, ni = f[i]
        w.store("sc", 4, i, w.dot([(float(tree.axis[i][k]), ni[k]) for k in range(3)]))
        j = int(tree.parent[i])
        if j >= 0:
            fp, np_ = _force_out(w, R, p, fi, ni)
            f[j] = [w.vadd(f[j][0], fp), w.vadd(f[j][1], np_)]
    w.ret(0.0)
    return w


def _aba(tree: Any) -> Writer:
    w = Writer()
    n = tree.parent.size
    X = _prologue(w, tree)
    zero: Vec = [0.0, 0.0, 0.0]
    vel: list[tuple[Vec, Vec]] = []
    cor: list[tuple[Vec, Vec]] = []
    pA: list[list[Vec]] = []
    IA: list[list[Mat]] = []
    ke: list[tuple[Val, Val]] = []
    for i in range(n):  # pass 1: velocities, velocity-product accelerations, bias forces
        R, p = X[i]
        j = int(tree.parent[i])
        qd = w.load("V", "st", i)
        sq = [w.mul(float(tree.axis[i][k]), qd) for k in range(3)]
        if j < 0:
            vl, om, c = zero, sq, (zero, zero)
        else:
            vp, wp = _motion_in(w, R, p, vel[j][0], vel[j][1])
            vl, om = vp, w.vadd(wp, sq)
            c = (w.cross(vp, sq), w.cross(wp, sq))  # [v; w] x S qd, w x S qd = wp x S qd
        vel.append((vl, om))
        cor.append(c)
        A, B, C = _blocks(tree.inertia[i])
        h, hn = _inertia_mv(w, A, B, C, vl, om)
        pA.append([w.cross(om, h), w.vadd(w.cross(vl, h), w.cross(om, hn))])
        IA.append([A, B, C])
        ke += [(vl[k], h[k]) for k in range(3)] + [(om[k], hn[k]) for k in range(3)]
        ke.append((float(tree.armature[i]), w.mul(qd, qd)))
    U: list[tuple[Vec, Vec]] = [([], [])] * n
    Dinv: list[Val] = [0.0] * n
    u: list[Val] = [0.0] * n
    for i in range(n - 1, -1, -1):  # pass 2: articulated inertias and bias forces
        R, p = X[i]
        A, B, C = IA[i]
        ax = [float(x) for x in tree.axis[i]]
        Uf = [w.dot([(B[r][k], ax[k]) for k in range(3)]) for r in range(3)]
        Un = [w.dot([(C[r][k], ax[k]) for k in range(3)]) for r in range(3)]
        U[i] = (Uf, Un)
        D = w.dot([(ax[k], Un[k]) for k in range(3)], float(tree.armature[i]))
        Dinv[i] = w.recip(D)
        u[i] = w.dot([(1.0, w.load("sc", 3, i))] + [(-ax[k], pA[i][1][k]) for k in range(3)])
        j = int(tree.parent[i])
        if j < 0:
            continue
        Ul = Uf + Un
        Ud = [w.mul(x, Dinv[i]) for x in Ul]
        Ia = [[w.dot([(1.0, _blk(A, B, C, r, k)), (-1.0, w.mul(Ul[r], Ud[k]))]) if k >= r else 0.0
               for k in range(6)] for r in range(6)]  # fmt: skip
        for r in range(6):
            for k in range(r):
                Ia[r][k] = Ia[k][r]
        cl = cor[i][0] + cor[i][1]
        uD = w.mul(u[i], Dinv[i])
        pa_i = pA[i][0] + pA[i][1]
        pa = [
            w.dot([(1.0, pa_i[r]), (Ul[r], uD)] + [(Ia[r][k], cl[k]) for k in range(6)])
            for r in range(6)
        ]
        Aa = [row[:3] for row in Ia[:3]]
        Ba = [row[3:] for row in Ia[:3]]
        Ca = [row[3:] for row in Ia[3:]]
        A1, B1, C1 = w.sym_rot(R, Aa), w.rot(R, Ba), w.sym_rot(R, Ca)
        P: Mat = [[*row] for row in _skew(np.asarray(p))]
        AP = w.mm(A1, P)
        B2 = [[w.sub(B1[r][k], AP[r][k]) for k in range(3)] for r in range(3)]
        PB = w.mm(P, B1)
        PAP = w.mm(P, AP)
        C2: Mat = [[0.0] * 3 for _ in range(3)]
        for r in range(3):
            for k in range(r, 3):
                C2[r][k] = C2[k][r] = w.dot(
                    [(1.0, C1[r][k]), (1.0, PB[r][k]), (1.0, PB[k][r]), (-1.0, PAP[r][k])]
                )
        Aj, Bj, Cj = IA[j]
        IA[j] = [
            [[w.add(Aj[r][k], A1[r][k]) for k in range(3)] for r in range(3)],
            [[w.add(Bj[r][k], B2[r][k]) for k in range(3)] for r in range(3)],
            [[w.add(Cj[r][k], C2[r][k]) for k in range(3)] for r in range(3)],
        ]
        fp, np_ = _force_out(w, R, p, pa[:3], pa[3:])
        pA[j] = [w.vadd(pA[j][0], fp), w.vadd(pA[j][1], np_)]
    base: Vec = [-float(x) for x in tree.gravity[:3]]
    acc: list[tuple[Vec, Vec]] = []
    for i in range(n):  # pass 3: accelerations
        R, p = X[i]
        j = int(tree.parent[i])
        a_lin, a_ang = (base, zero) if j < 0 else acc[j]
        al, aa = _motion_in(w, R, p, a_lin, a_ang)
        al, aa = w.vadd(al, cor[i][0]), w.vadd(aa, cor[i][1])
        Uf, Un = U[i]
        num = w.lin(
            [(1.0, 1.0, u[i])]
            + [(-1.0, Uf[k], al[k]) for k in range(3)]
            + [(-1.0, Un[k], aa[k]) for k in range(3)]
        )
        qdd = w.mul(num, Dinv[i])
        w.store("A", "st", i, qdd)
        acc.append(
            (al, [w.lin([(1.0, 1.0, aa[k]), (float(tree.axis[i][k]), 1.0, qdd)]) for k in range(3)])
        )
    w.ret(w.lin([(0.5, 1.0, w.dot(ke))]))
    return w


def _blk(A: Mat, B: Mat, C: Mat, r: int, k: int) -> Val:
    if r < 3:
        return A[r][k] if k < 3 else B[r][k - 3]
    return B[k][r - 3] if k < 3 else C[r - 3][k - 3]


def _potential(tree: Any) -> Writer:
    w = Writer()
    n = tree.parent.size
    X = _prologue(w, tree)
    g = [float(x) for x in tree.gravity[:3]]
    pose: list[tuple[Mat, Vec]] = []
    terms: list[tuple[Val, Val]] = []
    for i in range(n):
        R, p = X[i]
        j = int(tree.parent[i])
        if j < 0:
            oR, op = R, list(p)
        else:
            oRj, opj = pose[j]
            oR, op = w.mm(oRj, R), w.vadd(opj, w.mv(oRj, p))
        pose.append((oR, op))
        com = w.vadd(op, w.mv(oR, [float(x) for x in tree.lever[i]]))
        m = float(tree.mass[i])
        terms += [(-m * g[k], com[k]) for k in range(3)]
    w.ret(w.dot(terms))
    return w
