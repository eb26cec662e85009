"""The batch's common runs written as LLVM IR: the ACCUMULATE mode of :func:`biped_pin.fast.
loop.run` on the lean legs, a loop over runs, the model's constants folded.

What :func:`biped_pin.fast._batch_kernel.run_batch` (and the lanes of :mod:`biped_pin.fast.
_lanes`) steps through for continuous PD or PD + gravity, diagonal gains and no torque limit,
operation by operation in the same order: the stage of the generated single run (the builder
of :mod:`biped_pin.fast._planar_codegen`: sine and cosine, reference, closed-form legs, law,
LDL^T solve), its sample (:mod:`biped_pin.fast._planar_rk4`), RK4 and the divergence check,
with every sample (each dt) accumulated into the per-run metrics of
:func:`biped_pin.fast.loop.accumulate` (``M_FIELDS`` / ``S_FIELDS``) and q, v, tau every
``every`` steps. One function, ``acc``, runs b0 <= b < b1 (ctypes releases the GIL: threads
call it on disjoint ranges). Compiled and cached by :mod:`biped_pin.fast._batch_code`.
"""

from __future__ import annotations

from typing import Any

from llvmlite import ir

from biped_pin.fast import kernel as kn
from biped_pin.fast._ir_arith import DBL, I64, Arith
from biped_pin.fast._planar_codegen import builder
from biped_pin.fast._planar_rk4 import advance, check_state, reference_reader, sample_terms
from biped_pin.fast.loop import M_FIELDS, S_FIELDS

__all__ = ["ACC_ARGS", "emit"]

_PTR, _IPTR = DBL.as_pointer(), I64.as_pointer()
ACC_ARGS = [_PTR, _PTR, _PTR, _PTR, _PTR, _IPTR, _PTR, _PTR, _PTR, _IPTR]
"""``acc``'s arguments: gains (B, 12) = (kp diag, kv diag), x0 (B, 12) = (q0, v0), m (B,
len(M_FIELDS), 6), s (B, len(S_FIELDS)), traj (B, N, 3, 6), rows (B,) int64 out (the next
trajectory row), breaks (nb,), coeffs (nb - 1, 6, 6), fpar (3,) = (dt, vmax, offset), ipar
(8,) = (b0, b1, n_steps, every, kind, periodic, nb, N)."""

_NM, _NS = len(M_FIELDS), len(S_FIELDS)
_M = {f: i for i, f in enumerate(M_FIELDS)}
_S = {f: i for i, f in enumerate(S_FIELDS)}


def _i(x: int) -> ir.Constant:
    return ir.Constant(I64, x)


def _max(b: ir.IRBuilder, old: Any, new: Any) -> Any:
    """Python's ``max(old, new)``: ``new`` only when it is larger (``old`` with a NaN)."""
    return b.select(b.fcmp_ordered(">", new, old), new, old)


def emit(module: ir.Module, P: Any, idx: Any) -> None:
    """Emit ``acc`` (module docstring) for the packed constants ``P`` (2, 12) and joint
    indices ``idx`` (2, 3) into ``module``."""
    code = builder(module, P, idx)
    ref_fn = code.emit_reference()
    fn = ir.Function(module, ir.FunctionType(ir.VoidType(), ACC_ARGS), "acc")
    fn.attributes.add("nounwind")
    gains, x0, m_out, s_out, traj, rows, breaks, coeffs, fpar, ipar = fn.args
    b = ir.IRBuilder(fn.append_basic_block("entry"))
    a = Arith(b)
    dt, vmax, offset = (a.load(fpar, i) for i in range(3))
    b0, b1, n_steps, every, kind, periodic, nb, N = (b.load(b.gep(ipar, [_i(i)])) for i in range(8))
    isg = b.icmp_signed("==", kind, _i(kn.PD_GRAVITY))
    nan = ir.Constant(DBL, float("nan"))
    # every alloca in the entry block (promoted to registers)
    xs = [b.alloca(DBL) for _ in range(12)]
    ms = [[b.alloca(DBL) for _ in range(6)] for _ in range(_NM)]
    ss = [b.alloca(DBL) for _ in range(_NS)]
    refbuf = b.alloca(DBL, 18)
    tref = b.alloca(DBL)
    bp, kp_, kep, rowp, hintp = (b.alloca(I64) for _ in range(5))
    b.store(b0, bp)
    runs, run_body, done = (fn.append_basic_block(x) for x in ("runs", "run", "done"))
    b.branch(runs)

    b.position_at_end(runs)
    r = b.load(bp)
    b.cbranch(b.icmp_signed("<", r, b1), run_body, done)
    b.position_at_end(run_body)
    g = [a.load(gains, b.add(b.mul(r, _i(12)), _i(i))) for i in range(12)]
    for i in range(12):
        b.store(a.load(x0, b.add(b.mul(r, _i(12)), _i(i))), xs[i])
    for row_ in ms:
        for p in row_:
            b.store(ir.Constant(DBL, 0.0), p)
    for p in ss:
        b.store(ir.Constant(DBL, 0.0), p)
    b.store(ir.Constant(DBL, -1.0), ss[_S["fail_joint"]])
    b.store(nan, ss[_S["fail_time"]])
    b.store(nan, tref)
    for p in (kp_, kep, rowp, hintp):
        b.store(_i(0), p)
    trow = b.mul(r, N)  # traj[r, row] starts at (r N + row) 18
    loop, end_run = fn.append_basic_block("step"), fn.append_basic_block("end_run")
    b.branch(loop)

    b.position_at_end(loop)
    k = b.load(kp_)
    last = b.icmp_signed("==", k, n_steps)
    t0 = a.mul(b.sitofp(k, DBL), dt)
    x = [b.load(p) for p in xs]

    reference = reference_reader(fn, b, a, ref_fn, (breaks, coeffs, nb, periodic), tref, hintp,
                                 refbuf)  # fmt: skip

    q, v = x[:6], x[6:]
    ref = reference(t0)
    st0 = code.stage(a, q, v, ref, g, isg)
    E, _, _, V, Vdot = sample_terms(a, code.P, code.idx, q, v, ref, g, st0, offset)
    # loop.accumulate(m, s, W, t0, V, Vdot, k)
    first = b.icmp_signed("==", k, _i(0))
    for i in range(6):
        e, tau, vi = E[i], st0["tau"][i], v[i]
        p = a.mul(tau, vi)
        zero = ir.Constant(DBL, 0.0)
        pp = b.select(b.fcmp_ordered(">", zero, p), zero, p)
        vals = (a.mul(e, e), a.mul(tau, tau), p, pp)
        for j, val in enumerate(vals):
            at = ms[_M["first_" + ("e2", "tau2", "p", "pos_p")[j]]][i]
            b.store(b.select(first, val, b.load(at)), at)
            b.store(val, ms[_M["last_" + ("e2", "tau2", "p", "pos_p")[j]]][i])
        for key, val in zip(("sum_e2", "sum_tau2", "sum_p", "sum_pos_p"), vals, strict=True):
            at = ms[_M[key]][i]
            b.store(a.add(b.load(at), val), at)
        for key, val in (("peak_e", e), ("peak_tau", tau), ("peak_v", vi), ("peak_p", p)):
            at = ms[_M[key]][i]
            b.store(_max(b, b.load(at), b.call(code.fabs, [a.v(val)])), at)
    dv_at, vd_at, vl_at = ss[_S["dV_max"]], ss[_S["Vdot_max"]], ss[_S["V_last"]]
    b.store(b.select(first, a.v(V), b.load(ss[_S["V_first"]])), ss[_S["V_first"]])
    dv = _max(b, b.load(dv_at), a.sub(V, b.load(vl_at)))
    b.store(b.select(first, ir.Constant(DBL, -float("inf")), dv), dv_at)
    b.store(b.select(first, a.v(Vdot), _max(b, b.load(vd_at), a.v(Vdot))), vd_at)
    b.store(a.v(V), vl_at)
    b.store(t0, ss[_S["t_last"]])
    b.store(b.sitofp(b.add(k, _i(1)), DBL), ss[_S["n_samples"]])
    # q, v, tau every `every` steps (and the last sample)
    keep = b.and_(b.icmp_signed(">", every, _i(0)),
                  b.or_(b.icmp_signed("==", b.load(kep), _i(0)), last))  # fmt: skip
    rec, after = fn.append_basic_block("rec"), fn.append_basic_block("after")
    b.cbranch(keep, rec, after)
    b.position_at_end(rec)
    row = b.load(rowp)
    base = b.mul(b.add(trow, row), _i(18))
    for c, vals6 in enumerate((q, v, st0["tau"])):
        for i in range(6):
            a.store(vals6[i], traj, b.add(base, _i(6 * c + i)))
    b.store(b.add(row, _i(1)), rowp)
    b.branch(after)
    b.position_at_end(after)
    rest = fn.append_basic_block("rest")
    b.cbranch(last, end_run, rest)
    b.position_at_end(rest)
    advance(a, b, code, x, xs, st0, reference, g, isg, t0, dt)
    ke = b.add(b.load(kep), _i(1))
    b.store(b.select(b.icmp_signed("<", ke, every), ke, _i(0)), kep)

    def failed(i: int) -> None:  # run_batch: status, time and joint of the failure
        b.store(ir.Constant(DBL, 1.0), ss[_S["status"]])
        b.store(a.mul(b.sitofp(b.add(k, _i(1)), DBL), dt), ss[_S["fail_time"]])
        b.store(ir.Constant(DBL, float(i)), ss[_S["fail_joint"]])
        b.branch(end_run)

    check_state(fn, b, code, x, vmax, failed)
    b.store(b.add(k, _i(1)), kp_)
    b.branch(loop)

    b.position_at_end(end_run)  # the metrics, the final (or runaway) state, the next row
    mb = b.mul(r, _i(_NM * 6))
    for f, row_ in enumerate(ms):
        for i, p in enumerate(row_):
            a.store(b.load(p), m_out, b.add(mb, _i(6 * f + i)))
    for i in range(6):
        a.store(b.load(xs[i]), m_out, b.add(mb, _i(6 * _M["q_final"] + i)))
        a.store(b.load(xs[6 + i]), m_out, b.add(mb, _i(6 * _M["v_final"] + i)))
    sb = b.mul(r, _i(_NS))
    for f, p in enumerate(ss):
        a.store(b.load(p), s_out, b.add(sb, _i(f)))
    b.store(b.load(rowp), b.gep(rows, [r]))
    b.store(b.add(r, _i(1)), bp)
    b.branch(runs)

    b.position_at_end(done)
    b.ret_void()
