"""The stage of the environment kernel of one scenario written as LLVM IR: the closed loop at
one state, the tree's constants folded, the laws called through their compiled addresses.

:class:`Stage` writes it for a :class:`~biped_pin.fast.environment.SagittalTree` and the
structure of an :class:`~biped_pin.fast._env_law.EnvLaw` (:func:`structure`: which coordinates
are legs, which terms exist, the contact points on their bodies): at (t, q, v) plus a constant
generalised force, the reference (the compiled :func:`biped_pin.fast.kernel.reference`), the
forward kinematics, the environment's forces as :mod:`biped_pin.fast._env_loop` documents
them term by term (contact through :func:`biped_pin.environment.contact.contact_forces`,
support, guidance, passive moments, joint friction, spasticity), the controller's legs-only g
and the stance feedforward's projection, the torque law (``kernel.pd_law`` with the
feedforward schedule when the law has one, clipped by ``kernel.clip``) and the planar ABA
(:mod:`biped_pin.fast._sagittal`); with ``rec`` also the energies. The RK4 loop around it:
:mod:`biped_pin.fast._env_rk4`; compiled and cached by :mod:`biped_pin.fast._env_loop`.

Every number that may change between runs of one structure (the law's kind, gains, limits,
contact law, belt, ground, support, guidance, resistance parameters, the stance switch and
the feedforward schedule) is read at run time from the parameter array of :func:`params`
(the schedule from its own table), so the verification, the step check, the run and a sweep
over them share one compiled code; the laws' addresses too (a table in :data:`LAWS` order,
from :func:`biped_pin.fast._env_laws.addresses`), so the machine code does not depend on the
process and can be kept on disk.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from llvmlite import ir

from biped_pin.fast import _sagittal as sg
from biped_pin.fast import kernel as kn
from biped_pin.fast._env_laws import NAMES
from biped_pin.fast._ir_arith import DBL, I64, Arith, Val

__all__ = ["LAWS", "N_RES", "STAGE_ARGS", "Stage", "params", "scheduled", "structure"]

N_RES = 14
"""Fixed slots of a stage's result row: support force, the 4 powers, GRF (2, 3), kinetic,
potential and elastic energy; then the leg torques and their saturation flags."""
LIFT, PW, GRF, KIN, POT, ELA = 0, 1, 5, 11, 12, 13
"""Slots of those in the result row."""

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
STAGE_ARGS = [DBL, _PTR, _PTR, _PTR, _PTR, _PTR, _PTR, _PTR, _PTR, I64, _IPTR, _PTR, I64,
               _PTR, I64, _PTR, I64, _IPTR]  # fmt: skip
"""The stage's arguments: t, q, v, tau0, acc, W, res, par, buf, rec, hint, breaks, nb, coeffs,
periodic, fft, nfft, laws."""
LAWS = NAMES
"""The law wrappers in the order of the address table the generated code reads."""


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
    """Whether ``law`` carries a feedforward schedule (``fft``, ``ffh``, read by
    :func:`biped_pin.fast._env_law.feedforward`): else the stance weight is 1 and there is no
    inertial torque."""
    return bool(law.fft.shape[0] > 0)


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
             law.ffh, float(law.kind)]  # fmt: skip
    return np.concatenate([np.asarray(p, dtype=float).ravel() for p in parts])


class Stage:
    """Emits the stage function (module docstring) into ``fn``."""

    def __init__(self, fn: ir.Function, tree: Any, law: Any) -> None:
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
            self.laws,
        ) = fn.args
        self.n, self.nl, self.nc = tree.parent.size, law.legs.size, law.cbody.size
        self.at = _layout(self.nl, self.nc, law.psign.shape[0], law.ssign.size)

    def call(self, name: str, *args: Any) -> Any:
        """Call the law wrapper ``name`` at its address in the table ``laws`` (:data:`LAWS`)."""
        addr = self.a.b.load(self.b.gep(self.laws, [ir.Constant(I64, LAWS.index(name))]))
        ptr = self.b.inttoptr(addr, _LAWS[name].as_pointer())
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
            # - stance w (J^T F) + inertial: _env_law.feedforward's weight and torque
            out = self.bptr(5 * self.nc + 3)
            with b.if_else(b.icmp_signed(">", self.nfft, ir.Constant(I64, 0))) as (on, off):
                with on:
                    self.call("schedule", self.fft, self.nfft, nl, self.p("ffh"), self.t, i, out)
                with off:  # no schedule: weight 1, no inertial torque
                    a.store(1.0, out, 0)
                    a.store(0.0, out, 1)
            w_i, ff = a.load(out, 0), a.load(out, 1)
            raw = a.add(a.sub(tq, a.mul(a.mul(stance, w_i), wg[j])), ff)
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
            a.store(grf[k // 3][k % 3], self.res, GRF + k)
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
            a.store(kin, self.res, KIN)
            a.store(pot, self.res, POT)
            a.store(ela, self.res, ELA)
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
