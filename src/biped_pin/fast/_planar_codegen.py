"""The common planar run written as LLVM IR: the lean loop of :mod:`biped_pin.fast.loop` with
the model's constants folded.

What :func:`biped_pin.fast.loop.run` steps through when ``general`` is None (continuous PD or
PD + gravity, diagonal gains, no torque limit), operation by operation in the same order:
the vectorisable sine and cosine (:func:`biped_pin.fast.trig.sincos`, libm beyond
``trig.FAST_LIMIT``), the piecewise-quintic reference (:func:`biped_pin.fast.kernel.reference`),
the closed-form legs (:func:`~biped_pin.fast.kernel.leg_terms`) with the packed constants
``P`` and the joint indices of the model written into the code, the law
(:func:`~biped_pin.fast.kernel.pd_law`), the LDL^T solve (:func:`~biped_pin.fast.kernel.
ldl_solve`), the sample (:func:`~biped_pin.fast.kernel.sample`) and the RK4 loop with its
divergence check. Two functions: ``run`` (RECORD: the samples into rec6 / rec1) and ``jac``
(JACOBIAN: the step check's central differences). Gains, law kind, step, reference and
potential offset are run-time arguments, so the verification, the step check, the run and a
sweep of one model share one compiled code. Each copy of a definition is tested against its
Python definition (``py_func``) on every branch (``tests/test_fast_planar_code.py``); compiled
and cached by :mod:`biped_pin.fast._planar_code`.
"""

from __future__ import annotations

from typing import Any

from llvmlite import ir

from biped_pin.fast import trig
from biped_pin.fast._ir_arith import DBL, I64, Arith

__all__ = ["JAC_ARGS", "RUN_ARGS", "builder", "emit"]

_PTR, _IPTR = DBL.as_pointer(), I64.as_pointer()
RUN_ARGS = [_PTR, _PTR, _PTR, _PTR, _PTR, _PTR, _PTR, _IPTR]
"""``run``'s arguments: W (NW, 6), Mp (2, 6), rec6 (9, N, 6), rec1 (5, N), breaks (nb,),
coeffs (nb - 1, 6, 6), fpar (15,) = (kp diag, kv diag, dt, vmax, offset), ipar (12,) =
(n_steps, every, kind, periodic, nb, N, k0, k1, then row, hint in; row, failed step, joint,
hint out)."""
JAC_ARGS = [_PTR, _PTR, _PTR, I64, I64, DBL]
"""``jac``'s arguments: R (T, 3, 6), J (T, 12, 12), gains, T, kind, h."""

_FLAGS = ("contract",)
_LANES = 4
"""Lanes of the sine and cosine vectors (two vectors of 4 measured faster here than one of 8)."""


def _i(x: int) -> ir.Constant:
    return ir.Constant(I64, x)


class _Code:
    """Emits the two functions into ``module`` for the packed constants ``P`` (2, 12) and the
    joint indices ``idx`` (2, 3)."""

    def __init__(self, module: ir.Module, P: Any, idx: Any) -> None:
        self.m = module
        self.P = [[float(x) for x in row] for row in P]
        self.idx = [[int(x) for x in row] for row in idx]
        self.fabs = module.declare_intrinsic("llvm.fabs", [DBL])
        self.sin = module.declare_intrinsic("llvm.sin", [DBL])
        self.cos = module.declare_intrinsic("llvm.cos", [DBL])

    # -- trig.stage_sincos ---------------------------------------------------------------------
    def _vector(self, name: str, vt: ir.VectorType) -> ir.Function:
        """The intrinsic ``llvm.<name>`` on ``vt`` (declared once)."""
        full = f"llvm.{name}.v{vt.count}f64"
        fn = self.m.globals.get(full)
        if fn is None:
            fn = ir.Function(self.m, ir.FunctionType(vt, [vt]), full)
        return fn

    def _poly(self, b: ir.IRBuilder, x: Any) -> tuple[Any, Any]:
        """:func:`biped_pin.fast.trig.sincos` on the lanes of the vector ``x`` (the same
        operations per lane: one SIMD evaluation for a stage's six angles)."""
        vt, n = x.type, x.type.count
        it = ir.VectorType(I64, n)

        def c(v: float) -> ir.Constant:
            return ir.Constant(vt, [v] * n)

        def ci(v: int) -> ir.Constant:
            return ir.Constant(it, [v] * n)

        def fm(u: Any, w: Any) -> Any:
            return b.fmul(u, w, flags=_FLAGS)

        def fa(u: Any, w: Any) -> Any:
            return b.fadd(u, w, flags=_FLAGS)

        rint, fabs = self._vector("rint", vt), self._vector("fabs", vt)
        inv_pio2, pio2_hi, pio2_lo = trig.REDUCTION
        k = b.call(rint, [fm(x, c(inv_pio2))])
        r = b.fsub(b.fsub(x, fm(k, c(pio2_hi)), flags=_FLAGS), fm(k, c(pio2_lo)), flags=_FLAGS)
        z = fm(r, r)
        ps = fa(c(trig.SIN_COEFFS[4]), fm(z, c(trig.SIN_COEFFS[5])))
        for coef in trig.SIN_COEFFS[3::-1]:
            ps = fa(c(coef), fm(z, ps))
        s = fa(r, fm(fm(r, z), ps))
        pc = fa(c(trig.COS_COEFFS[4]), fm(z, c(trig.COS_COEFFS[5])))
        for coef in trig.COS_COEFFS[3::-1]:
            pc = fa(c(coef), fm(z, pc))
        co = fa(b.fsub(c(1.0), fm(c(0.5), z), flags=_FLAGS), fm(fm(z, z), pc))
        small = b.fcmp_ordered("<", b.call(fabs, [k]), c(4.0e6))
        kk = b.select(small, b.fptosi(k, it), ci(0))
        odd = b.icmp_signed("!=", b.and_(kk, ci(1)), ci(0))
        sn, cs = b.select(odd, co, s), b.select(odd, s, co)
        sn = b.select(b.icmp_signed("!=", b.and_(kk, ci(2)), ci(0)), b.fneg(sn), sn)
        flip = b.icmp_signed("!=", b.and_(b.add(kk, ci(1)), ci(2)), ci(0))
        return sn, b.select(flip, b.fneg(cs), cs)

    def sincos6(self, a: Arith, xs: list[Any]) -> tuple[list[Any], list[Any]]:
        """sin and cos of six angles: the polynomial, or libm for all six when one exceeds
        ``trig.FAST_LIMIT`` (:func:`biped_pin.fast.trig.stage_sincos`)."""
        b = a.b
        vt = ir.VectorType(DBL, _LANES)  # the six angles and zeros in vectors of _LANES
        fast: list[tuple[Any, Any]] = []
        big = None
        for lo in range(0, 6, _LANES):
            vec: Any = ir.Constant(vt, [0.0] * _LANES)
            for i, x in enumerate(xs[lo : lo + _LANES]):
                vec = b.insert_element(vec, a.v(x), _i(i))
            over = b.fcmp_ordered(">", b.call(self._vector("fabs", vt), [vec]),
                                  ir.Constant(vt, [trig.FAST_LIMIT] * _LANES))  # fmt: skip
            mask = b.bitcast(over, ir.IntType(_LANES))
            any_ = b.icmp_unsigned("!=", mask, ir.Constant(ir.IntType(_LANES), 0))
            big = any_ if big is None else b.or_(big, any_)
            vs, vc = self._poly(b, vec)
            n = min(_LANES, 6 - lo)
            fast += [(b.extract_element(vs, _i(i)), b.extract_element(vc, _i(i))) for i in range(n)]
        fn = b.function
        at, libm, join = b.block, fn.append_basic_block("libm"), fn.append_basic_block("trig")
        b.cbranch(big, libm, join)
        b.position_at_end(libm)
        slow = [(b.call(self.sin, [x]), b.call(self.cos, [x])) for x in xs]
        b.branch(join)
        b.position_at_end(join)
        out: tuple[list[Any], list[Any]] = ([], [])
        for f, sl in zip(fast, slow, strict=True):
            for j in range(2):
                phi = b.phi(DBL)
                phi.add_incoming(f[j], at)
                phi.add_incoming(sl[j], libm)
                out[j].append(phi)
        return out

    # -- kernel.reference ----------------------------------------------------------------------
    def emit_reference(self) -> ir.Function:
        """``ref(t, breaks, coeffs, nb, periodic, hint, out) -> hint``: q_des, v_des, a_des
        (18,) into ``out`` (:func:`biped_pin.fast.kernel.reference`)."""
        fty = ir.FunctionType(I64, [DBL, _PTR, _PTR, I64, I64, I64, _PTR])
        fn = ir.Function(self.m, fty, "ref")
        fn.linkage = "internal"
        fn.attributes.add("alwaysinline")
        fn.attributes.add("nounwind")
        t, breaks, coeffs, nb, periodic, hint, out = fn.args
        b = ir.IRBuilder(fn.append_basic_block("entry"))
        a = Arith(b)
        top = b.sub(nb, _i(1))
        lo, hi = a.load(breaks, 0), a.load(breaks, top)
        inside = b.and_(b.fcmp_ordered("<=", lo, t), b.fcmp_ordered("<=", t, hi))
        per = b.icmp_signed("!=", periodic, _i(0))
        entry0 = b.block
        wrap, wrapped_b = fn.append_basic_block("wrap"), fn.append_basic_block("wrapped")
        b.cbranch(b.and_(b.not_(inside), per), wrap, wrapped_b)
        b.position_at_end(wrap)  # lo + (t - lo) % (hi - lo), Python's sign (of the period)
        w = a.sub(hi, lo)
        r = b.frem(a.sub(t, lo), w)  # fmod: a call, only off the curve
        r = b.select(b.fcmp_ordered("<", r, ir.Constant(DBL, 0.0)), a.add(r, w), r)
        r = b.select(b.fcmp_ordered("==", r, ir.Constant(DBL, 0.0)), ir.Constant(DBL, 0.0), r)
        wrapped = a.add(lo, r)
        b.branch(wrapped_b)
        b.position_at_end(wrapped_b)
        tw = b.phi(DBL)
        tw.add_incoming(t, entry0)
        tw.add_incoming(wrapped, wrap)
        clamped = b.select(b.fcmp_ordered("<", t, lo), lo, hi)
        tt = b.select(b.or_(inside, per), tw, clamped)
        held = b.and_(b.not_(inside), b.not_(per))
        last = b.sub(nb, _i(2))
        ok0 = b.or_(b.icmp_signed("==", hint, _i(0)),
                    b.fcmp_ordered("<=", a.load(breaks, hint), tt))  # fmt: skip
        # breaks[hint + 1] is read only when hint < nb - 2 (a select of a safe index)
        nxt = b.select(b.icmp_signed("==", hint, last), hint, b.add(hint, _i(1)))
        ok1 = b.or_(b.icmp_signed("==", hint, last), b.fcmp_ordered("<", tt, a.load(breaks, nxt)))
        entry, bis, cond, body, found, done = (
            b.block,
            *(fn.append_basic_block(x) for x in ("bis", "cond", "body", "found", "eval")),
        )
        b.cbranch(b.and_(ok0, ok1), done, bis)
        b.position_at_end(bis)
        b.branch(cond)
        b.position_at_end(cond)
        pa, pb = b.phi(I64), b.phi(I64)
        pa.add_incoming(_i(0), bis)
        pb.add_incoming(top, bis)
        b.cbranch(b.icmp_signed("<", pa, pb), body, found)
        b.position_at_end(body)
        mid = b.sdiv(b.add(pa, pb), _i(2))
        less = b.fcmp_ordered("<", tt, a.load(breaks, mid))
        pa.add_incoming(b.select(less, pa, b.add(mid, _i(1))), body)
        pb.add_incoming(b.select(less, mid, pb), body)
        b.branch(cond)
        b.position_at_end(found)
        i = b.sub(pa, _i(1))
        i = b.select(b.icmp_signed("<", i, _i(0)), _i(0), i)
        i = b.select(b.icmp_signed(">", i, last), last, i)
        b.branch(done)
        b.position_at_end(done)
        seg = b.phi(I64)
        seg.add_incoming(hint, entry)
        seg.add_incoming(i, found)
        u = a.sub(tt, a.load(breaks, seg))
        base = b.mul(seg, _i(36))
        zero = ir.Constant(DBL, 0.0)
        for j in range(6):
            c0, c1, c2, c3, c4, c5 = (a.load(coeffs, b.add(base, _i(6 * r + j))) for r in range(6))
            q = a.add(c0, a.mul(u, a.add(c1, a.mul(u, a.add(c2, a.mul(u, a.add(
                c3, a.mul(u, a.add(c4, a.mul(u, c5))))))))))  # fmt: skip
            inner = a.add(a.mul(4.0, c4), a.mul(a.mul(u, 5.0), c5))
            v = a.add(c1, a.mul(u, a.add(a.mul(2.0, c2), a.mul(u, a.add(
                a.mul(3.0, c3), a.mul(u, inner))))))  # fmt: skip
            acc = a.add(a.mul(2.0, c2), a.mul(u, a.add(a.mul(6.0, c3), a.mul(u, a.add(
                a.mul(12.0, c4), a.mul(u, a.mul(20.0, c5)))))))  # fmt: skip
            a.store(q, out, j)
            a.store(b.select(held, zero, a.v(v)), out, 6 + j)
            a.store(b.select(held, zero, a.v(acc)), out, 12 + j)
        b.ret(seg)
        return fn

    # -- kernel.leg_lean, leg_terms, ldl_solve, pd_law -----------------------------------------
    def stage(
        self, a: Arith, q: list[Any], v: list[Any], ref: list[Any], g: list[Any], isg: Any
    ) -> dict[str, list[Any]]:
        """One stage of both lean legs at (q, v) with the reference ``ref`` (18,), gains ``g``
        (12,) and the law (``isg``: PD + gravity): accelerations and the sample quantities."""
        b = a.b
        sn, cs = self.sincos6(a, q)
        acc: list[Any] = [None] * 6
        tau: list[Any] = [None] * 6
        grav: list[Any] = [None] * 6
        M: list[Any] = []
        CS: list[Any] = []
        for lg in range(2):
            P = self.P[lg]
            i1, i2, i3 = self.idx[lg]
            s1, c1, s2, c2, s3, c3 = sn[i1], cs[i1], sn[i2], cs[i2], sn[i3], cs[i3]
            d1, d2, d3 = v[i1], v[i2], v[i3]
            c23 = a.sub(a.mul(c2, c3), a.mul(s2, s3))
            s23 = a.add(a.mul(s2, c3), a.mul(c2, s3))
            s12 = a.add(a.mul(s1, c2), a.mul(c1, s2))
            c12 = a.sub(a.mul(c1, c2), a.mul(s1, s2))
            s123 = a.add(a.mul(s12, c3), a.mul(c12, s3))
            A, B, D = P[3], P[4], P[5]
            m11 = a.sum(P[0], a.mul(2.0 * A, c2), a.mul(2.0 * B, c3), a.mul(2.0 * D, c23), P[9])
            m12 = a.sum(P[1], a.mul(A, c2), a.mul(2.0 * B, c3), a.mul(D, c23))
            m13 = a.sum(P[2], a.mul(B, c3), a.mul(D, c23))
            m22 = a.sum(P[1], a.mul(2.0 * B, c3), P[10])
            m23 = a.sum(P[2], a.mul(B, c3))
            m33 = P[2] + P[11]
            d12 = a.add(d1, d2)
            d123 = a.add(d12, d3)
            h2 = a.add(a.mul(A, s2), a.mul(D, s23))
            h3 = a.add(a.mul(B, s3), a.mul(D, s23))
            b3 = a.mul(B, s3)
            nh2 = a.neg(h2)
            hh1 = a.sub(a.add(a.mul(a.sub(a.mul(nh2, d2), a.mul(h3, d3)), d1),
                              a.mul(a.sub(a.mul(nh2, d12), a.mul(h3, d3)), d2)),
                        a.mul(a.mul(h3, d123), d3))  # fmt: skip
            hh2 = a.sub(a.sub(a.mul(a.sub(a.mul(h2, d1), a.mul(b3, d3)), d1),
                              a.mul(a.mul(b3, d3), d2)), a.mul(a.mul(b3, d123), d3))  # fmt: skip
            hh3 = a.add(a.mul(a.add(a.mul(h3, d1), a.mul(b3, d2)), d1), a.mul(a.mul(b3, d12), d2))
            g3 = a.mul(P[8], s123)
            g2 = a.add(a.mul(P[7], s12), g3)
            g1 = a.add(a.mul(P[6], s1), g2)
            c123 = a.sub(a.mul(c12, c3), a.mul(s12, s3))
            ts = []
            for i, gi, di in ((i1, g1, d1), (i2, g2, d2), (i3, g3, d3)):
                p = a.mul(g[i], a.sub(ref[i], q[i]))
                dv = a.mul(g[6 + i], a.sub(ref[6 + i], di))
                pd = a.add(p, dv)
                ts.append(b.select(isg, a.v(a.add(pd, gi)), a.v(pd)))
            t1, t2, t3 = ts
            # kernel.ldl_solve
            l21, l31 = a.div(m12, m11), a.div(m13, m11)
            e22 = a.sub(m22, a.mul(l21, m12))
            l32 = a.div(a.sub(m23, a.mul(l31, m12)), e22)
            e33 = a.sub(a.sub(m33, a.mul(l31, m13)), a.mul(a.mul(l32, l32), e22))
            r1, r2, r3 = (a.sub(a.sub(t, hh), gg) for t, hh, gg in
                          ((t1, hh1, g1), (t2, hh2, g2), (t3, hh3, g3)))  # fmt: skip
            z2 = a.sub(r2, a.mul(l21, r1))
            z3 = a.sub(a.sub(r3, a.mul(l31, r1)), a.mul(l32, z2))
            a3 = a.div(z3, e33)
            a2 = a.sub(a.div(z2, e22), a.mul(l32, a3))
            a1 = a.sub(a.sub(a.div(r1, m11), a.mul(l21, a2)), a.mul(l31, a3))
            for i, x, t_, gg in ((i1, a1, t1, g1), (i2, a2, t2, g2), (i3, a3, t3, g3)):
                acc[i], tau[i], grav[i] = x, t_, gg
            M.append([m11, m12, m13, m22, m23, m33])
            CS += [cs[i1], c12, c123]
        return {"acc": acc, "tau": tau, "g": grav, "M": M, "cs": CS}


def builder(module: ir.Module, P: Any, idx: Any) -> Any:
    """The stage builder of the model (``stage``, ``emit_reference``, ``fabs``, ``P``, ``idx``)
    writing into ``module``: for other loops over the same stage (the batch's,
    :mod:`biped_pin.fast._batch_codegen`)."""
    return _Code(module, P, idx)


def emit(module: ir.Module, P: Any, idx: Any) -> None:
    """Emit ``run`` and ``jac`` (module docstring) for the model's constants into ``module``."""
    from biped_pin.fast._planar_rk4 import emit_jac, emit_run

    code = _Code(module, P, idx)
    ref = code.emit_reference()
    emit_run(code, ref)
    emit_jac(code)
