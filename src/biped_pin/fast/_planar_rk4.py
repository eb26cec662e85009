"""The loops of the generated planar code (:mod:`biped_pin.fast._planar_codegen`) as LLVM IR:
``run`` (the RECORD mode of :func:`biped_pin.fast.loop.run` on the lean legs) and ``jac`` (its
JACOBIAN mode), with the sample of :func:`biped_pin.fast.kernel.sample`, in the order and
with the arithmetic of the numba loop; ``run``'s contract is :func:`biped_pin.fast.loop.run`'s
(the samples, the state and the reference cache in W, the sample quantities of the last
recorded sample in W and Mp)."""

from __future__ import annotations

from typing import Any

from llvmlite import ir

from biped_pin.fast import kernel as kn
from biped_pin.fast._ir_arith import DBL, I64, Arith

__all__ = ["advance", "check_state", "emit_jac", "emit_run", "reference_reader", "sample_terms"]


def _i(x: int) -> ir.Constant:
    return ir.Constant(I64, x)


def sample_terms(
    a: Arith, P: list[list[float]], idx: list[list[int]], q: list[Any], v: list[Any],
    ref: list[Any], kp: list[Any], st: dict[str, list[Any]], offset: Any,
) -> Any:  # fmt: skip
    """:func:`biped_pin.fast.kernel.sample` (diagonal gains): E, kinetic, potential, V, Vdot."""
    E = [a.sub(ref[i], q[i]) for i in range(6)]
    DE = [a.sub(ref[6 + i], v[i]) for i in range(6)]
    Y: list[Any] = [None] * 6
    for lg in range(2):
        i1, i2, i3 = idx[lg]
        m = st["M"][lg]
        x1, x2, x3 = v[i1], v[i2], v[i3]
        Y[i1] = a.add(a.add(a.mul(m[0], x1), a.mul(m[1], x2)), a.mul(m[2], x3))
        Y[i2] = a.add(a.add(a.mul(m[1], x1), a.mul(m[3], x2)), a.mul(m[4], x3))
        Y[i3] = a.add(a.add(a.mul(m[2], x1), a.mul(m[4], x2)), a.mul(m[5], x3))
    kin = power = grav = ekp = ekd = 0.0
    for i in range(6):
        kin = a.add(kin, a.mul(v[i], Y[i]))
        power = a.add(power, a.mul(v[i], st["tau"][i]))
        grav = a.add(grav, a.mul(v[i], st["g"][i]))
        ke = a.mul(kp[i], E[i])
        ekp = a.add(ekp, a.mul(E[i], ke))
        ekd = a.add(ekd, a.mul(DE[i], ke))
    kin = a.mul(kin, 0.5)
    pot = offset
    for lg in range(2):
        cs = st["cs"][3 * lg : 3 * lg + 3]
        pot = a.sub(pot, a.add(a.mul(P[lg][6], cs[0]), a.mul(P[lg][7], cs[1])))
        pot = a.sub(pot, a.mul(P[lg][8], cs[2]))
    return E, kin, pot, a.add(kin, a.mul(0.5, ekp)), a.add(a.sub(power, grav), ekd)


def reference_reader(
    fn: ir.Function, b: ir.IRBuilder, a: Arith, ref_fn: ir.Function, args: tuple[Any, ...],
    tref: Any, hintp: Any, refbuf: Any,
) -> Any:  # fmt: skip
    """``reference(t)``: the 18 reference values (q, v, a) at t from ``ref_fn`` with ``args`` =
    (breaks, coeffs, nb, periodic), evaluated only when t differs from the cached time in
    ``tref`` (the reference cache of :func:`biped_pin.fast.loop.run`; search hint in ``hintp``,
    values in ``refbuf``)."""
    breaks, coeffs, nb, periodic = args

    def reference(t: Any) -> list[Any]:
        new, cont = fn.append_basic_block("ref"), fn.append_basic_block("refd")
        b.cbranch(b.fcmp_unordered("!=", t, b.load(tref)), new, cont)
        b.position_at_end(new)
        h = b.call(ref_fn, [t, breaks, coeffs, nb, periodic, b.load(hintp), refbuf])
        b.store(h, hintp)
        b.store(t, tref)
        b.branch(cont)
        b.position_at_end(cont)
        return [a.load(refbuf, j) for j in range(18)]

    return reference


def advance(
    a: Arith, b: ir.IRBuilder, code: Any, x: list[Any], xs: list[Any], st0: dict[str, Any],
    reference: Any, g: list[Any], isg: Any, t0: Any, dt: Any,
) -> None:  # fmt: skip
    """One RK4 step from the first stage ``st0`` at (t0, x): stages 2-4 (stage s from x +
    h_s X[s - 1], h_s = dt/2, dt/2, dt, as :func:`biped_pin.fast.loop.run`), then x + dt/6 (k1
    + 2 k2 + 2 k3 + k4) into ``x`` and its slots ``xs``."""
    half, c6 = a.mul(0.5, dt), a.div(dt, 6.0)
    v = x[6:]
    prev = v + st0["acc"]
    stages = [prev]
    for s in (1, 2, 3):
        hs = dt if s == 3 else half
        xq = [a.add(x[i], a.mul(hs, prev[i])) for i in range(12)]
        rf = reference(a.add(t0, hs))
        st = code.stage(a, xq[:6], xq[6:], rf, g, isg)
        prev = xq[6:] + st["acc"]
        stages.append(prev)
    for i in range(12):
        k1_, k2_, k3_, k4_ = (stages[s][i] for s in range(4))
        inc = a.add(a.add(a.add(k1_, a.mul(2.0, k2_)), a.mul(2.0, k3_)), k4_)
        x[i] = a.add(x[i], a.mul(c6, inc))
        b.store(x[i], xs[i])


def check_state(
    fn: ir.Function, b: ir.IRBuilder, code: Any, x: list[Any], vmax: Any, on_bad: Any
) -> None:  # fmt: skip
    """:func:`biped_pin.fast.loop.run`'s divergence test of the new state x, joint by joint:
    q and v finite and |v| <= vmax, else ``on_bad(i)`` (it records the failure of joint i and
    branches away); the builder ends in the block after the test."""
    inf = ir.Constant(DBL, float("inf"))
    for i in range(6):
        aq, av = b.call(code.fabs, [x[i]]), b.call(code.fabs, [x[6 + i]])
        ok = b.and_(b.and_(b.fcmp_ordered("<", aq, inf), b.fcmp_ordered("<", av, inf)),
                    b.fcmp_unordered("<=", av, vmax))  # fmt: skip
        nxt, bad = fn.append_basic_block(f"ok{i}"), fn.append_basic_block(f"bad{i}")
        b.cbranch(ok, nxt, bad)
        b.position_at_end(bad)
        on_bad(i)
        b.position_at_end(nxt)


def emit_run(code: Any, ref_fn: ir.Function) -> None:
    """``run`` (arguments :data:`biped_pin.fast._planar_codegen.RUN_ARGS`): steps k0 <= k <=
    k1 as :func:`biped_pin.fast.loop.run` in RECORD mode with ``general`` None."""
    from biped_pin.fast._planar_codegen import RUN_ARGS

    fn = ir.Function(code.m, ir.FunctionType(ir.VoidType(), RUN_ARGS), "run")
    fn.attributes.add("nounwind")
    W, Mp, rec6, rec1, breaks, coeffs, fpar, ipar = fn.args
    b = ir.IRBuilder(fn.append_basic_block("entry"))
    a = Arith(b)
    g = [a.load(fpar, i) for i in range(12)]
    dt, vmax, offset = (a.load(fpar, 12 + i) for i in range(3))
    io = b.gep(ipar, [_i(8)])
    n_steps, every, kind, periodic, nb, N, k0, k1 = (a.load(ipar, i) for i in range(8))
    isg = b.icmp_signed("==", kind, _i(kn.PD_GRAVITY))
    xs = [b.alloca(DBL) for _ in range(12)]
    for i in range(6):
        b.store(a.load(W, kn.W_Q * 6 + i), xs[i])
        b.store(a.load(W, kn.W_V * 6 + i), xs[6 + i])
    refbuf = b.alloca(DBL, 18)
    for r, row in enumerate((kn.W_QD, kn.W_VD, kn.W_AD)):
        for i in range(6):
            a.store(a.load(W, row * 6 + i), refbuf, 6 * r + i)
    tref = b.alloca(DBL)
    b.store(a.load(W, kn.W_TREF * 6), tref)
    rowp, hintp, kep, kp_ = (b.alloca(I64) for _ in range(4))
    b.store(b.load(b.gep(io, [_i(0)])), rowp)
    b.store(b.load(b.gep(io, [_i(1)])), hintp)
    b.store(b.srem(k0, every), kep)
    b.store(k0, kp_)
    failk, faili = b.alloca(I64), b.alloca(I64)
    b.store(_i(-1), failk)
    b.store(_i(-1), faili)
    loop, exit_ = fn.append_basic_block("step"), fn.append_basic_block("exit")
    b.branch(loop)

    b.position_at_end(loop)
    k = b.load(kp_)
    last = b.icmp_signed("==", k, k1)
    go = fn.append_basic_block("go")
    b.cbranch(b.and_(last, b.icmp_signed("!=", k1, n_steps)), exit_, go)
    b.position_at_end(go)
    t0 = a.mul(b.sitofp(k, DBL), dt)
    x = [b.load(p) for p in xs]

    reference = reference_reader(fn, b, a, ref_fn, (breaks, coeffs, nb, periodic), tref, hintp,
                                 refbuf)  # fmt: skip

    q, v = x[:6], x[6:]
    ref = reference(t0)
    st0 = code.stage(a, q, v, ref, g, isg)
    keep = b.or_(b.icmp_signed("==", b.load(kep), _i(0)), last)
    rec, after = fn.append_basic_block("rec"), fn.append_basic_block("after")
    b.cbranch(keep, rec, after)
    b.position_at_end(rec)
    E, kin, pot, V, Vdot = sample_terms(a, code.P, code.idx, q, v, ref, g, st0, offset)
    row = b.load(rowp)
    tau = st0["tau"]
    cols = (q, v, st0["acc"], tau, ref[0:6], ref[6:12], ref[12:18], E,
            [a.mul(tau[i], v[i]) for i in range(6)])  # fmt: skip
    for c, vals in enumerate(cols):
        base = b.mul(b.add(b.mul(_i(c), N), row), _i(6))
        for i in range(6):
            a.store(vals[i], rec6, b.add(base, _i(i)))
    for c, val in enumerate((t0, V, Vdot, kin, pot)):
        a.store(val, rec1, b.add(b.mul(_i(c), N), row))
    b.store(b.add(row, _i(1)), rowp)
    rows = ((kn.W_Q, q), (kn.W_V, v), (kn.W_A1, st0["acc"]), (kn.W_TAU, tau), (kn.W_E, E),
            (kn.W_G, st0["g"]), (kn.W_CS, st0["cs"]), (kn.W_SAT, [0.0] * 6))  # fmt: skip
    for r, vals in rows:
        for i in range(6):
            a.store(vals[i], W, r * 6 + i)
    for lg in range(2):
        for j in range(6):
            a.store(st0["M"][lg][j], Mp, 6 * lg + j)
    b.branch(after)
    b.position_at_end(after)
    rest = fn.append_basic_block("rest")
    b.cbranch(last, exit_, rest)
    b.position_at_end(rest)
    advance(a, b, code, x, xs, st0, reference, g, isg, t0, dt)
    ke = b.add(b.load(kep), _i(1))
    b.store(b.select(b.icmp_signed("<", ke, every), ke, _i(0)), kep)

    def failed(i: int) -> None:
        b.store(k, failk)
        b.store(_i(i), faili)
        b.branch(exit_)

    check_state(fn, b, code, x, vmax, failed)
    b.store(b.add(k, _i(1)), kp_)
    b.branch(loop)

    b.position_at_end(exit_)
    for i in range(6):
        a.store(b.load(xs[i]), W, kn.W_Q * 6 + i)
        a.store(b.load(xs[6 + i]), W, kn.W_V * 6 + i)
    for r, row_ in enumerate((kn.W_QD, kn.W_VD, kn.W_AD)):
        for i in range(6):
            a.store(a.load(refbuf, 6 * r + i), W, row_ * 6 + i)
    a.store(b.load(tref), W, kn.W_TREF * 6)
    for c, val in enumerate((b.load(rowp), b.load(failk), b.load(faili), b.load(hintp))):
        b.store(val, b.gep(io, [_i(c)]))
    b.ret_void()


def emit_jac(code: Any) -> None:
    """``jac`` (:data:`biped_pin.fast._planar_codegen.JAC_ARGS`): the 24 T first stages of
    :func:`biped_pin.fast.loop.run`'s JACOBIAN mode, the central differences into J."""
    from biped_pin.fast._planar_codegen import JAC_ARGS

    fn = ir.Function(code.m, ir.FunctionType(ir.VoidType(), JAC_ARGS), "jac")
    fn.attributes.add("nounwind")
    R, J, gains, T, kind, h = fn.args
    b = ir.IRBuilder(fn.append_basic_block("entry"))
    a = Arith(b)
    g = [a.load(gains, i) for i in range(12)]
    isg = b.icmp_signed("==", kind, _i(kn.PD_GRAVITY))
    kp_ = b.alloca(I64)
    b.store(_i(0), kp_)
    n = b.mul(T, _i(24))
    two_h = a.mul(2.0, h)
    cond, body, done = (fn.append_basic_block(x) for x in ("cond", "body", "done"))
    b.branch(cond)
    b.position_at_end(cond)
    k = b.load(kp_)
    b.cbranch(b.icmp_signed("<", k, n), body, done)
    b.position_at_end(body)
    rt, kk = b.sdiv(k, _i(24)), b.srem(b.sdiv(k, _i(2)), _i(12))
    even = b.icmp_signed("==", b.srem(k, _i(2)), _i(0))
    step = b.select(even, h, a.neg(h))
    base = b.mul(rt, _i(18))
    ref = [a.load(R, b.add(base, _i(j))) for j in range(18)]
    x = [b.select(b.icmp_signed("==", kk, _i(i)), a.add(ref[i], step), ref[i]) for i in range(12)]
    st = code.stage(a, x[:6], x[6:], ref, g, isg)
    f = x[6:] + st["acc"]
    jb = b.add(b.mul(rt, _i(144)), kk)
    odd_b, even_b, nxt = (fn.append_basic_block(x) for x in ("minus", "plus", "next"))
    b.cbranch(even, even_b, odd_b)
    b.position_at_end(even_b)
    for i in range(12):
        a.store(f[i], J, b.add(jb, _i(12 * i)))
    b.branch(nxt)
    b.position_at_end(odd_b)
    for i in range(12):
        at = b.add(jb, _i(12 * i))
        a.store(a.div(a.sub(a.load(J, at), f[i]), two_h), J, at)
    b.branch(nxt)
    b.position_at_end(nxt)
    b.store(b.add(k, _i(1)), kp_)
    b.branch(cond)
    b.position_at_end(done)
    b.ret_void()
