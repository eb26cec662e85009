"""The RK4 loop of the generated environment kernel (:mod:`biped_pin.fast._env_codegen`) as
LLVM IR: from each of m initial states, the four stages of a step (calls of the generated
stage), the update of q, v and the work of each force, the divergence check, and every
``every``-th sample and the last recorded, with the arithmetic and the order of the numba
loop it replaced (issue 14's kernel; :func:`biped_pin.fast._env_loop.run` documents the
arrays)."""

from __future__ import annotations

import math
from typing import Any

from llvmlite import ir

from biped_pin.fast import kernel as kn
from biped_pin.fast._env_codegen import ELA, GRF, KIN, LIFT, N_RES, POT, PW
from biped_pin.fast._ir_arith import DBL, I64, Arith

__all__ = ["RUN_ARGS", "emit_run"]

_PTR, _IPTR = DBL.as_pointer(), I64.as_pointer()
RUN_ARGS = [_PTR, _PTR, _PTR, _PTR, I64, DBL, I64, I64, DBL, _PTR, _PTR, _PTR, _PTR, _IPTR,
            I64, _PTR, I64, _PTR, I64, _PTR, _PTR, _PTR, _PTR, _IPTR, _PTR, I64, _IPTR]  # fmt: skip
"""The loop's arguments: T0, Q0, V0, TAU0, m, dt, n_steps, every, vmax, rec, scal, grf_rec,
work_rec, sat, N (rows), breaks, nb, coeffs, periodic, W, par, buf, S (scratch), out (rows,
failed step, coordinate), fft, nfft, laws (the law wrappers' addresses)."""


def emit_run(fn: ir.Function, stage: ir.Function, n: int, legs: list[int], n_res: int) -> None:
    """The RK4 loop (:func:`biped_pin.fast._env_loop.run`'s contract) calling ``stage``;
    ``legs`` the scenario index of each leg joint."""
    nl = len(legs)
    (T0, Q0, V0, TAU0, m, dt, n_steps, every, vmax, rec, scal, grf_rec, work_rec, sat, N,
     breaks, nb, coeffs, periodic, W, par, buf, S, out, fft, nfft, laws) = fn.args  # fmt: skip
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
    ref = (breaks, nb, coeffs, periodic, fft, nfft, laws)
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
    scalars = (t, res0[LIFT], res0[KIN], res0[POT], res0[ELA], res0[PW + 3])
    for c, x in enumerate(scalars):
        a.store(x, scal, b.add(b.mul(i64(c), N), row))
    for c in range(6):
        a.store(res0[GRF + c], grf_rec, b.add(b.mul(row, i64(6)), i64(c)))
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
        a.store(rk4(a.load(S, at_W + c), at_R + PW + c, n_res), S, at_W + c)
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
