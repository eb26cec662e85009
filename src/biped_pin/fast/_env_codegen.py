"""The environment kernel of one scenario written as LLVM IR: the closed-loop stage and the
RK4 loop, the tree's constants folded, the laws called through their compiled addresses.

:func:`compile_kernel` writes two functions for a :class:`~biped_pin.fast.environment.
SagittalTree` and the structure of an :class:`~biped_pin.fast._env_law.EnvLaw` (which
coordinates are legs, which terms exist, the contact points on their bodies) and compiles them with numba's code generator (no Python front end: a fraction of a second):

* ``stage``: at (t, q, v) plus a constant generalised force, the reference (the compiled
  :func:`biped_pin.fast.kernel.reference`), the forward kinematics, the environment's forces
  as :func:`biped_pin.fast._env_loop` documents them term by term (contact through
  :func:`biped_pin.environment.contact.contact_forces`, support, guidance, passive moments,
  joint friction, spasticity), the controller's legs-only g and the stance feedforward's
  projection, the torque law (``kernel.pd_law``, clipped by ``kernel.clip``) and the planar
  ABA (:mod:`biped_pin.fast._sagittal`); with ``rec`` also the energies;
* ``run``: RK4 over a grid from each of m initial states, recording every ``every``-th sample
  and the last (the arrays of :func:`biped_pin.fast._env_loop.run`).

Every number that may change between runs of one structure (the law's kind, gains, limits,
contact law, belt, ground, support, guidance, resistance parameters, the stance switch and
the feedforward schedule) is read at run time from the parameter array of :func:`params`
(the schedule from its own table), so the verification, the step check, the run and a sweep
over them share one compiled code. The laws' addresses come from
:func:`biped_pin.fast._env_laws.addresses`.
"""

from __future__ import annotations

import ctypes
import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from llvmlite import ir

from biped_pin.fast import _sagittal as sg
from biped_pin.fast import kernel as kn
from biped_pin.fast._env_laws import NAMES, SCHEDULE, addresses
from biped_pin.fast._ir_arith import DBL, I64, Arith, Val

__all__ = ["N_RES", "EnvCode", "compile_kernel", "params", "scheduled", "structure"]

N_RES = 14
"""Fixed slots of a stage's result row: support force, the 4 powers, GRF (2, 3), kinetic,
potential and elastic energy; then the leg torques and their saturation flags."""
_LIFT, _PW, _GRF, _KIN, _POT, _ELA = 0, 1, 5, 11, 12, 13

_PTR = DBL.as_pointer()
_IPTR = I64.as_pointer()
_LAWS = {
    "reference": ir.FunctionType(I64, [_PTR, I64, _PTR, I64, I64, DBL, _PTR, I64, I64]),
    "torque": ir.FunctionType(DBL, [I64, DBL, DBL, DBL]),
    "clip": ir.FunctionType(DBL, [DBL, DBL]),
    "sincos": ir.FunctionType(ir.VoidType(), [DBL, _PTR]),
    "contact": ir.FunctionType(ir.VoidType(), [_PTR, _PTR, I64, DBL, _PTR, _PTR, _PTR]),
    "elastic": ir.FunctionType(DBL, [DBL, DBL, DBL]),
    "passive": ir.FunctionType(ir.VoidType(), [DBL, DBL, DBL, _PTR]),
    "friction": ir.FunctionType(DBL, [DBL, DBL, DBL, DBL]),
    "reflex": ir.FunctionType(DBL, [DBL, DBL, DBL, I64]),
    "schedule": ir.FunctionType(ir.VoidType(), [_PTR, I64, I64, DBL, DBL, I64, _PTR]),
}
_STAGE_ARGS = [DBL, _PTR, _PTR, _PTR, _PTR, _PTR, _PTR, _PTR, _PTR, I64, _IPTR, _PTR, I64,
               _PTR, I64, _PTR, I64]  # fmt: skip
_RUN_ARGS = [_PTR, _PTR, _PTR, _PTR, I64, DBL, I64, I64, DBL, _PTR, _PTR, _PTR, _PTR, _IPTR,
             I64, _PTR, I64, _PTR, I64, _PTR, _PTR, _PTR, _PTR, _IPTR, _PTR, I64]  # fmt: skip
_C_TYPES: dict[Any, Any] = {DBL: ctypes.c_double, I64: ctypes.c_int64}
_C_RUN = ctypes.CFUNCTYPE(None, *[_C_TYPES.get(t, ctypes.c_void_p) for t in _RUN_ARGS])
_SERIAL = itertools.count()


def structure(tree: Any, law: Any) -> tuple[Any, ...]:
    """What the generated code is specialised on (its cache key with the tree's content):
    the law's integer fields, the contact points and the array sizes."""
    ints = (law.legs, law.cbody, law.cside, law.pidx, law.fidx, law.sidx)
    return (
        tuple(np.ascontiguousarray(x).tobytes() for x in (*tree, *ints, law.cpoint)),
        int(law.iz), int(law.iy), int(law.sdir), int(law.gbase), float(law.gweight),
        law.psign.shape, law.ssign.shape,
    )  # fmt: skip


def scheduled(law: Any) -> bool:
    """Whether ``law`` carries a feedforward schedule (``fft``, ``ffh`` of issue 14's softer
    heel strike, read by ``_env_law.feedforward``): else the stance weight is 1 and there is
    no inertial torque."""
    table = getattr(law, "fft", None)
    return table is not None and table.shape[0] > 0


def _layout(nl: int, nc: int, npas: int, ns: int) -> dict[str, int]:
    sizes = [("kp", nl * nl), ("kv", nl * nl), ("lim", nl), ("claw", 6), ("cstiff", nc)]
    sizes += [(k, 1) for k in ("belt", "ground", "lift0", "sk", "zref", "gk", "gd")]
    sizes += [("psign", 3 * npas), ("poff", 3 * npas)]
    sizes += [(k, 1) for k in ("pscale", "fvisc", "fcoul", "feps")]
    sizes += [("ssign", ns), ("sgain", 1), ("sthr", 1), ("stance", 1), ("ffh", 1), ("kind", 1)]
    sizes += [("size", 0)]
    out, at = {}, 0
    for name, size in sizes:
        out[name] = at
        at += size
    return out


def params(law: Any) -> np.ndarray:
    """The run-time numbers of ``law`` in the order the generated code reads them."""
    parts = [law.kp, law.kv, law.lim, law.claw, law.cstiff, law.belt, law.ground, law.lift0,
             law.sk, law.zref, law.gk, law.gd, law.psign, law.poff, law.pscale, law.fvisc,
             law.fcoul, law.feps, law.ssign, law.sgain, law.sthr, law.stance,
             getattr(law, "ffh", 1.0), float(law.kind)]  # fmt: skip
    return np.concatenate([np.asarray(p, dtype=float).ravel() for p in parts])


@dataclass(frozen=True, eq=False)
class EnvCode:
    """A compiled kernel: its code library (keep it alive: it owns the machine code), the
    ``run`` entry (ctypes) and the sizes of its scratch arrays ``buf`` and ``S``."""

    library: Any
    run: Any
    n_buf: int
    n_scratch: int


class _Stage:
    """Emits the stage function (module docstring) into ``fn``."""

    def __init__(self, fn: ir.Function, tree: Any, law: Any, laws: dict[str, int]) -> None:
        self.tree, self.law = tree, law
        self.b = ir.IRBuilder(fn.append_basic_block("entry"))
        self.a = Arith(self.b)
        (
            self.t,
            self.q,
            self.v,
            self.tau0,
            self.acc,
            self.W,
            self.res,
            self.par,
            self.buf,
            self.rec,
            self.hint,
            self.breaks,
            self.nb,
            self.coeffs,
            self.periodic,
            self.fft,
            self.nfft,
        ) = fn.args
        self.laws = laws
        self.n, self.nl, self.nc = tree.parent.size, law.legs.size, law.cbody.size
        self.at = _layout(self.nl, self.nc, law.psign.shape[0], law.ssign.size)

    def call(self, name: str, *args: Any) -> Any:
        ptr = self.b.inttoptr(ir.Constant(I64, self.laws[name]), _LAWS[name].as_pointer())
        conv = [self.a.v(x) if t is DBL else (ir.Constant(I64, x) if isinstance(x, int) else x)
                for t, x in zip(_LAWS[name].args, args, strict=True)]  # fmt: skip
        return self.b.call(ptr, conv)

    def p(self, name: str, k: int = 0) -> Any:
        return self.a.load(self.par, self.at[name] + k)

    def pptr(self, name: str) -> Any:
        return self.b.gep(self.par, [ir.Constant(I64, self.at[name])])

    def bptr(self, k: int) -> Any:
        return self.b.gep(self.buf, [ir.Constant(I64, k)])

    def sincos(self, i: int, x: Val) -> tuple[Val, Val]:
        out = self.bptr(5 * self.nc + 3)
        self.call("sincos", x, out)
        return self.a.load(out, 0), self.a.load(out, 1)

    def emit(self) -> None:
        a, b, tr, en = self.a, self.b, self.tree, self.law
        n, nl, nc = self.n, self.nl, self.nc
        hint = self.call("reference", self.breaks, self.nb, self.coeffs, nl, self.periodic,
                         self.t, self.W, nl, b.load(self.hint))  # fmt: skip
        b.store(hint, self.hint)
        q = [a.load(self.q, i) for i in range(n)]
        v = [a.load(self.v, i) for i in range(n)]
        X, pose, vel, bias = sg.forward(a, tr, q, v, self.sincos)
        tau: list[Val] = [a.load(self.tau0, i) for i in range(n)]
        fext, grf, p_con, ch = self._contact(pose, vel)
        lift, p_sup = self._support(q, v, tau)
        p_res = self._resistance(q, v, tau)
        gb, w = int(en.gbase), float(en.gweight)
        c = a.add(a.mul(w, pose[gb][0]), 1.0 - w)
        s = a.mul(w, pose[gb][1])
        gy0, gz0 = float(tr.gravity[1]), float(tr.gravity[2])
        g = sg.gravity(a, tr, pose, a.sub(a.mul(c, gy0), a.mul(s, gz0)),
                       a.add(a.mul(s, gy0), a.mul(c, gz0)))  # fmt: skip
        wg = sg.project(a, tr, X, fext)
        legs = [int(x) for x in en.legs]
        e = [a.sub(a.load(self.W, kn.W_QD * nl + i), q[legs[i]]) for i in range(nl)]
        de = [a.sub(a.load(self.W, kn.W_VD * nl + i), v[legs[i]]) for i in range(nl)]
        p_act: Val = 0.0
        stance = self.p("stance")
        kind = b.fptosi(self.p("kind"), I64)
        for i in range(nl):
            pe: Val = 0.0
            dv: Val = 0.0
            for k in range(nl):
                pe = a.add(pe, a.mul(self.p("kp", i * nl + k), e[k]))
                dv = a.add(dv, a.mul(self.p("kv", i * nl + k), de[k]))
            j = legs[i]
            tq = self.call("torque", kind, pe, dv, g[j])
            if SCHEDULE:  # - stance w (J^T F) + inertial: _env_law.feedforward's order
                out = self.bptr(5 * self.nc + 3)
                with b.if_else(b.icmp_signed(">", self.nfft, ir.Constant(I64, 0))) as (on, off):
                    with on:
                        self.call("schedule", self.fft, self.nfft, nl, self.p("ffh"), self.t, i,
                                  out)  # fmt: skip
                    with off:  # no schedule: weight 1, no inertial torque
                        a.store(1.0, out, 0)
                        a.store(0.0, out, 1)
                w_i, ff = a.load(out, 0), a.load(out, 1)
                raw = a.add(a.sub(tq, a.mul(a.mul(stance, w_i), wg[j])), ff)
            else:
                raw = a.sub(tq, a.mul(stance, wg[j]))
            lim = self.p("lim", i)
            fabs = b.module.declare_intrinsic("llvm.fabs", [DBL])
            over = b.fcmp_ordered(">", b.call(fabs, [a.v(raw)]), lim)
            a.store(b.uitofp(over, DBL), self.res, N_RES + nl + i)
            tl = self.call("clip", raw, lim)
            a.store(tl, self.res, N_RES + i)
            tau[j] = a.add(tau[j], tl)
            p_act = a.add(p_act, a.mul(tl, v[j]))
        for k, x in enumerate((lift, p_act, p_sup, p_res, p_con)):
            a.store(x, self.res, k)
        for k in range(6):
            a.store(grf[k // 3][k % 3], self.res, _GRF + k)
        qdd = sg.aba(a, tr, X, vel, bias, v, tau, fext)
        for i in range(n):
            a.store(qdd[i], self.acc, i)
        flag = b.icmp_signed("!=", self.rec, ir.Constant(I64, 0))
        with b.if_then(flag):
            kin, pot = sg.energies(a, tr, pose, vel, v)
            ela: Val = 0.0
            for k in range(nc):
                d = a.neg(ch[k])
                ela = a.add(ela, self.call("elastic", d, self.p("cstiff", k), self.p("claw", 0)))
            a.store(kin, self.res, _KIN)
            a.store(pot, self.res, _POT)
            a.store(ela, self.res, _ELA)
        b.ret_void()

    def _contact(self, pose: list[Any], vel: list[Any]) -> tuple[Any, Any, Val, list[Val]]:
        a, en, nc, n = self.a, self.law, self.nc, self.n
        fext: list[list[Val]] = [[0.0, 0.0, 0.0] for _ in range(n)]
        grf: list[list[Val]] = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
        if nc == 0:
            return fext, [[0.0, 0.0, math.nan], [0.0, 0.0, math.nan]], 0.0, []
        ground = self.p("ground")
        ch, cv = [], []
        for k in range(nc):
            bd = int(en.cbody[k])
            c, s, y, z = pose[bd]
            py, pz = float(en.cpoint[k, 0]), float(en.cpoint[k, 1])
            h = a.sub(a.add(a.add(z, a.mul(s, py)), a.mul(c, pz)), ground)
            w, vy, vz = vel[bd]
            ly, lz = a.sub(vy, a.mul(w, pz)), a.add(vz, a.mul(w, py))
            v0, v1 = a.sub(a.mul(c, ly), a.mul(s, lz)), a.add(a.mul(s, ly), a.mul(c, lz))
            a.store(h, self.buf, k)
            a.store(v0, self.buf, nc + 2 * k)
            a.store(v1, self.buf, nc + 2 * k + 1)
            ch.append(h)
            cv.append((v0, v1))
        self.call("contact", self.bptr(0), self.bptr(nc), nc, self.p("belt"),
                  self.pptr("cstiff"), self.pptr("claw"), self.bptr(3 * nc))  # fmt: skip
        p_con: Val = 0.0
        for k in range(nc):
            bd = int(en.cbody[k])
            c, s, y, z = pose[bd]
            fy, fz = a.load(self.buf, 3 * nc + 2 * k), a.load(self.buf, 3 * nc + 2 * k + 1)
            ly, lz = a.add(a.mul(c, fy), a.mul(s, fz)), a.add(a.neg(a.mul(s, fy)), a.mul(c, fz))
            py, pz = float(en.cpoint[k, 0]), float(en.cpoint[k, 1])
            f = fext[bd]
            f[0] = a.add(f[0], a.sub(a.mul(py, lz), a.mul(pz, ly)))
            f[1] = a.add(f[1], ly)
            f[2] = a.add(f[2], lz)
            p_con = a.add(p_con, a.add(a.mul(cv[k][0], fy), a.mul(cv[k][1], fz)))
            side = int(en.cside[k])
            yk = a.sub(a.add(y, a.mul(c, py)), a.mul(s, pz))
            g = grf[side]
            g[0] = a.add(g[0], fy)
            g[1] = a.add(g[1], fz)
            g[2] = a.add(g[2], a.sub(a.mul(yk, fz), a.mul(ch[k], fy)))
        for g in grf:  # the moment divided by F_z; NaN without a vertical force
            cop = a.div(g[2], g[1])
            g[2] = a.select_lt(0.0, g[1], cop, math.nan)
        return fext, grf, p_con, ch

    def _support(self, q: list[Val], v: list[Val], tau: list[Val]) -> tuple[Val, Val]:
        a, en = self.a, self.law
        lift: Val = 0.0
        p_sup: Val = 0.0
        iz, iy = int(en.iz), int(en.iy)
        if iz >= 0:
            x = a.add(self.p("lift0"), a.mul(self.p("sk"), a.sub(self.p("zref"), q[iz])))
            lift = a.select_lt(x, 0.0, 0.0, x)  # max(x, 0): a harness never pushes
            tau[iz] = a.add(tau[iz], lift)
            p_sup = a.add(p_sup, a.mul(lift, v[iz]))
        if iy >= 0:
            fg = a.sub(a.mul(a.neg(self.p("gk")), q[iy]), a.mul(self.p("gd"), v[iy]))
            tau[iy] = a.add(tau[iy], fg)
            p_sup = a.add(p_sup, a.mul(fg, v[iy]))
        return lift, p_sup

    def _resistance(self, q: list[Val], v: list[Val], tau: list[Val]) -> Val:
        a, en = self.a, self.law
        p_res: Val = 0.0
        out = self.bptr(5 * self.nc)
        for p in range(en.pidx.shape[0]):
            idx = [int(x) for x in en.pidx[p]]
            sgn = [self.p("psign", 3 * p + k) for k in range(3)]
            ang = [a.mul(sgn[k], a.sub(q[idx[k]], self.p("poff", 3 * p + k))) for k in range(3)]
            self.call("passive", *ang, out)
            for k in range(3):
                m = a.mul(a.mul(self.p("pscale"), sgn[k]), a.load(out, k))
                tau[idx[k]] = a.add(tau[idx[k]], m)
                p_res = a.add(p_res, a.mul(m, v[idx[k]]))
        for i in (int(x) for x in en.fidx):
            m = self.call("friction", v[i], self.p("fvisc"), self.p("fcoul"), self.p("feps"))
            tau[i] = a.add(tau[i], m)
            p_res = a.add(p_res, a.mul(m, v[i]))
        for k, i in enumerate(int(x) for x in en.sidx):
            sgn = self.p("ssign", k)
            m = self.call("reflex", a.mul(sgn, v[i]), self.p("sgain"), self.p("sthr"),
                          int(en.sdir))  # fmt: skip
            m = a.mul(sgn, m)
            tau[i] = a.add(tau[i], m)
            p_res = a.add(p_res, a.mul(m, v[i]))
        return p_res


def _emit_run(fn: ir.Function, stage: ir.Function, n: int, legs: list[int], n_res: int) -> None:
    """The RK4 loop (:func:`biped_pin.fast._env_loop.run`'s contract) calling ``stage``;
    ``legs`` the scenario index of each leg joint."""
    nl = len(legs)
    (T0, Q0, V0, TAU0, m, dt, n_steps, every, vmax, rec, scal, grf_rec, work_rec, sat, N,
     breaks, nb, coeffs, periodic, W, par, buf, S, out, fft, nfft) = fn.args  # fmt: skip
    b = ir.IRBuilder(fn.append_basic_block("entry"))
    a = Arith(b)
    i64 = lambda x: ir.Constant(I64, x)  # noqa: E731
    s0p, kp, rowp, hintp = (b.alloca(I64) for _ in range(4))
    for p in (s0p, rowp, hintp):
        b.store(i64(0), p)
    fabs = b.module.declare_intrinsic("llvm.fabs", [DBL])
    at_Q, at_V, at_A, at_R = 2 * n, 6 * n, 10 * n, 14 * n
    at_W = at_R + 4 * n_res
    half, sixth = a.mul(0.5, dt), a.div(dt, 6.0)

    def sp(k: int) -> Any:
        return b.gep(S, [i64(k)])

    names = ("s_cond", "s_body", "k_body", "rec", "k_rec", "k_rest", "s_next", "done", "fail")
    s_cond, s_body, k_body, do_rec, after_rec, rest, s_next, done, fail = (
        fn.append_basic_block(x) for x in names
    )
    failk = b.alloca(I64)
    faili = b.alloca(I64)
    b.branch(s_cond)
    b.position_at_end(s_cond)
    s0 = b.load(s0p)
    b.cbranch(b.icmp_signed("<", s0, m), s_body, done)
    b.position_at_end(s_body)
    base = b.mul(s0, i64(n))
    for i in range(n):
        at = b.add(base, i64(i))
        a.store(a.load(Q0, at), S, i)
        a.store(a.load(V0, at), S, n + i)
    for c in range(4):
        a.store(0.0, S, at_W + c)
    b.store(i64(0), kp)
    b.branch(k_body)

    b.position_at_end(k_body)
    s0 = b.load(s0p)
    k = b.load(kp)
    t0 = a.load(T0, s0)
    t = a.add(t0, a.mul(b.sitofp(k, DBL), dt))
    tau0 = b.gep(TAU0, [b.mul(s0, i64(n))])
    last = b.icmp_signed("==", k, n_steps)
    take = b.or_(b.icmp_signed("==", b.srem(k, every), i64(0)), last)
    for i in range(n):
        a.store(a.load(S, i), S, at_Q + i)
        a.store(a.load(S, n + i), S, at_V + i)
    ref = (breaks, nb, coeffs, periodic, fft, nfft)
    b.call(stage, [t, sp(at_Q), sp(at_V), tau0, sp(at_A), W, sp(at_R), par, buf,
                   b.zext(take, I64), hintp, *ref])  # fmt: skip
    b.cbranch(take, do_rec, after_rec)

    b.position_at_end(do_rec)
    row = b.load(rowp)
    res0 = [a.load(S, at_R + x) for x in range(n_res)]
    for c, src in enumerate((0, n, at_A)):
        for i in range(n):
            a.store(a.load(S, src + i), rec, b.add(b.mul(b.add(b.mul(i64(c), N), row), i64(n)),
                                                   i64(i)))  # fmt: skip
    for i in range(nl):
        vals = (res0[N_RES + i], a.load(W, kn.W_QD * nl + i), a.load(W, kn.W_VD * nl + i),
                a.load(W, kn.W_AD * nl + i))  # fmt: skip
        for c, x in enumerate(vals):
            at = b.add(b.mul(b.add(b.mul(i64(3 + c), N), row), i64(n)), i64(legs[i]))
            a.store(x, rec, at)
        over = b.fcmp_ordered(">", res0[N_RES + nl + i], ir.Constant(DBL, 0.0))
        ptr = b.gep(sat, [i64(i)])
        b.store(b.add(b.load(ptr), b.zext(over, I64)), ptr)
    scalars = (t, res0[_LIFT], res0[_KIN], res0[_POT], res0[_ELA], res0[_PW + 3])
    for c, x in enumerate(scalars):
        a.store(x, scal, b.add(b.mul(i64(c), N), row))
    for c in range(6):
        a.store(res0[_GRF + c], grf_rec, b.add(b.mul(row, i64(6)), i64(c)))
    for c in range(4):
        a.store(a.load(S, at_W + c), work_rec, b.add(b.mul(row, i64(4)), i64(c)))
    b.store(b.add(row, i64(1)), rowp)
    b.branch(after_rec)

    b.position_at_end(after_rec)
    b.cbranch(last, s_next, rest)

    b.position_at_end(rest)
    for st in (1, 2, 3):
        hs = dt if st == 3 else half
        for i in range(n):
            qi, vi = a.load(S, i), a.load(S, n + i)
            a.store(a.add(qi, a.mul(hs, a.load(S, at_V + (st - 1) * n + i))), S, at_Q + st * n + i)
            a.store(a.add(vi, a.mul(hs, a.load(S, at_A + (st - 1) * n + i))), S, at_V + st * n + i)
        b.call(stage, [a.add(t, hs), sp(at_Q + st * n), sp(at_V + st * n), tau0,
                       sp(at_A + st * n), W, sp(at_R + st * n_res), par, buf, i64(0), hintp,
                       *ref])  # fmt: skip

    def rk4(x: Any, at: int, stride: int) -> Any:
        k1, k2, k3, k4 = (a.load(S, at + j * stride) for j in range(4))
        return a.add(x, a.mul(sixth, a.add(a.add(a.add(k1, a.mul(2.0, k2)), a.mul(2.0, k3)), k4)))

    for i in range(n):
        a.store(rk4(a.load(S, i), at_V + i, n), S, i)
        a.store(rk4(a.load(S, n + i), at_A + i, n), S, n + i)
    for c in range(4):
        a.store(rk4(a.load(S, at_W + c), at_R + _PW + c, n_res), S, at_W + c)
    inf = ir.Constant(DBL, math.inf)
    for i in range(n):
        qi, vi = a.load(S, i), a.load(S, n + i)
        aq, av = b.call(fabs, [qi]), b.call(fabs, [vi])
        ok = b.and_(b.and_(b.fcmp_ordered("<", aq, inf), b.fcmp_ordered("<", av, inf)),
                    b.fcmp_ordered("<=", av, vmax))  # fmt: skip
        nxt = fn.append_basic_block(f"ok{i}")
        bad = fn.append_basic_block(f"bad{i}")
        b.cbranch(ok, nxt, bad)
        b.position_at_end(bad)
        b.store(k, failk)
        b.store(i64(i), faili)
        b.branch(fail)
        b.position_at_end(nxt)
    b.store(b.add(k, i64(1)), kp)
    b.branch(k_body)

    b.position_at_end(s_next)
    b.store(b.add(b.load(s0p), i64(1)), s0p)
    b.branch(s_cond)

    b.position_at_end(done)
    for c, x in enumerate((b.load(rowp), i64(-1), i64(-1))):
        b.store(x, b.gep(out, [i64(c)]))
    b.ret_void()
    b.position_at_end(fail)
    for c, x in enumerate((b.load(rowp), b.load(failk), b.load(faili))):
        b.store(x, b.gep(out, [i64(c)]))
    b.ret_void()


def compile_kernel(tree: Any, law: Any) -> EnvCode:
    """Write and compile the stage and the loop of ``tree`` under the structure of ``law``
    (:func:`structure`) with numba's LLVM code generator (the host CPU's instructions,
    numba's optimisation level)."""
    from numba.core.compiler_lock import global_compiler_lock
    from numba.core.registry import cpu_target

    laws = addresses(NAMES + (("schedule",) if SCHEDULE else ()))
    name = f"biped_pin_env_{next(_SERIAL)}"
    codegen = cpu_target.target_context.codegen()
    module = codegen._create_empty_module(name)
    n, nc = int(tree.parent.size), int(law.cbody.size)
    n_res = N_RES + 2 * int(law.legs.size)
    stage = ir.Function(module, ir.FunctionType(ir.VoidType(), _STAGE_ARGS), f"{name}_stage")
    stage.linkage = "internal"
    stage.attributes.add("noinline")
    stage.attributes.add("nounwind")
    _Stage(stage, tree, law, laws).emit()
    run = ir.Function(module, ir.FunctionType(ir.VoidType(), _RUN_ARGS), f"{name}_run")
    run.attributes.add("nounwind")
    _emit_run(run, stage, n, [int(x) for x in law.legs], n_res)
    with global_compiler_lock:
        library = codegen.create_library(name)
        library.add_ir_module(module)
        library.finalize()
        addr = library.get_pointer_to_function(f"{name}_run")
    return EnvCode(library, _C_RUN(addr), 5 * nc + 5, 14 * n + 4 * n_res + 4)
