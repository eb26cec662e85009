"""RK4's stability region along rays from the origin, compiled (used by the step check).

:func:`ray_limits` gives, for each direction ``u`` (|u| = 1) of the complex plane, the first
``s > 0`` where the amplification ``|R(s u)|``, ``R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24``,
exceeds ``1 + 1e-12``: a scan of ``(0, 3]`` in steps of 0.005 (|z| up to 3 covers the region
along every ray), then 50 bisections of the bracket. :func:`biped_pin.control.stability.
rk4_max_stable_step` divides these by the eigenvalue magnitudes.

The definition is :func:`_scan` (Python); :func:`ray_limits` runs its copy as generated LLVM IR
(:func:`_emit`: the same operations in the same order, no contraction, so the same numbers
bit for bit, asserted in ``tests/test_fast_planar_code.py``), compiled once per machine and
kept on disk (:mod:`biped_pin.fast._ir_cache`): numba compiles nothing for it.
"""

from __future__ import annotations

import ctypes
from typing import Any

import numpy as np

__all__ = ["ray_limits"]

_TOL = 1.0 + 1e-12
_SCAN = 600
_S_MAX = 3.0
_C_SCAN = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int64,
                           ctypes.c_void_p)  # fmt: skip
_ENTRY: list[Any] = []


def _gain(s: float, ur: float, ui: float) -> float:
    """|R(s u)|^2 [-] (the definition; :func:`_emit_gain` is its generated copy)."""
    zr, zi = s * ur, s * ui
    # Horner for 1 + z (1 + z (1/2 + z (1/6 + z / 24))) in real arithmetic
    pr, pi = 1.0 / 6.0 + zr / 24.0, zi / 24.0
    pr, pi = 0.5 + zr * pr - zi * pi, zr * pi + zi * pr
    pr, pi = 1.0 + zr * pr - zi * pi, zr * pi + zi * pr
    pr, pi = 1.0 + zr * pr - zi * pi, zr * pi + zi * pr
    return pr * pr + pi * pi  # |R|^2


def _scan(ur: np.ndarray, ui: np.ndarray, out: np.ndarray) -> None:
    """:func:`ray_limits` into ``out`` (the definition, in Python)."""
    tol2 = _TOL * _TOL
    for r in range(ur.shape[0]):
        lo, hi = _S_MAX, _S_MAX
        for k in range(1, _SCAN + 1):
            s = _S_MAX * k / _SCAN
            if _gain(s, ur[r], ui[r]) > tol2:
                lo, hi = _S_MAX * (k - 1) / _SCAN, s
                break
        if hi > lo:
            for _ in range(50):
                mid = 0.5 * (lo + hi)
                if _gain(mid, ur[r], ui[r]) <= tol2:
                    lo = mid
                else:
                    hi = mid
        out[r] = lo


def ray_limits(ur: np.ndarray, ui: np.ndarray) -> np.ndarray:
    """First |z| [-] along each ray u = ur + i ui (float64 arrays) where RK4 stops being
    stable (3.0 if never within |z| <= 3)."""
    ur, ui = np.ascontiguousarray(ur, float), np.ascontiguousarray(ui, float)
    out = np.empty(ur.shape[0])
    if not _ENTRY:
        from biped_pin.fast import _ir_cache

        lib = _ir_cache.library("region", b"", _emit, ("scan",))
        _ENTRY.append((lib, _C_SCAN(lib.addresses["scan"])))
    data = [x.__array_interface__["data"][0] for x in (ur, ui, out)]
    _ENTRY[0][1](data[0], data[1], ur.shape[0], data[2])
    return out


def _emit_gain(b: Any, s: Any, ur: Any, ui: Any) -> Any:
    """:func:`_gain` in IR (IEEE operations, no contraction)."""
    from llvmlite import ir

    def c(x: float) -> Any:
        return ir.Constant(ir.DoubleType(), x)

    zr, zi = b.fmul(s, ur), b.fmul(s, ui)
    pr, pi = b.fadd(c(1.0 / 6.0), b.fdiv(zr, c(24.0))), b.fdiv(zi, c(24.0))
    for k in (0.5, 1.0, 1.0):
        pr, pi = (b.fsub(b.fadd(c(k), b.fmul(zr, pr)), b.fmul(zi, pi)),
                  b.fadd(b.fmul(zr, pi), b.fmul(zi, pr)))  # fmt: skip
    return b.fadd(b.fmul(pr, pr), b.fmul(pi, pi))


def _emit(module: Any) -> None:
    """``scan(ur, ui, n, out)``: :func:`_scan` in IR."""
    from llvmlite import ir

    dbl, i64 = ir.DoubleType(), ir.IntType(64)
    ptr = dbl.as_pointer()
    fn = ir.Function(module, ir.FunctionType(ir.VoidType(), [ptr, ptr, i64, ptr]), "scan")
    fn.attributes.add("nounwind")
    ur_p, ui_p, n, out = fn.args
    blocks = ("rays", "ray", "scan", "scan_body", "bis", "bis_body", "store", "done")
    b = ir.IRBuilder(fn.append_basic_block("entry"))
    entry = b.block
    rays, ray, scan, scan_body, bis, bis_body, store, done = map(fn.append_basic_block, blocks)

    def c(x: float) -> Any:
        return ir.Constant(dbl, x)

    def i(x: int) -> Any:
        return ir.Constant(i64, x)

    tol2 = c(_TOL * _TOL)
    b.branch(rays)
    b.position_at_end(rays)
    r = b.phi(i64)
    r.add_incoming(i(0), entry)
    b.cbranch(b.icmp_signed("<", r, n), ray, done)
    b.position_at_end(ray)
    ur, ui = b.load(b.gep(ur_p, [r])), b.load(b.gep(ui_p, [r]))
    b.branch(scan)
    b.position_at_end(scan)  # k = 1 .. _SCAN: the first s with |R|^2 > tol2
    k = b.phi(i64)
    k.add_incoming(i(1), ray)
    over_end = b.icmp_signed(">", k, i(_SCAN))
    b.cbranch(over_end, store, scan_body)
    b.position_at_end(scan_body)
    s = b.fdiv(b.fmul(c(_S_MAX), b.sitofp(k, dbl)), c(float(_SCAN)))
    lo0 = b.fdiv(b.fmul(c(_S_MAX), b.sitofp(b.sub(k, i(1)), dbl)), c(float(_SCAN)))
    k.add_incoming(b.add(k, i(1)), scan_body)
    out_of = b.fcmp_ordered(">", _emit_gain(b, s, ur, ui), tol2)
    b.cbranch(out_of, bis, scan)
    b.position_at_end(bis)  # 50 bisections of [(k - 1) s_max / n, s]
    j, lo, hi = b.phi(i64), b.phi(dbl), b.phi(dbl)
    j.add_incoming(i(0), scan_body)
    lo.add_incoming(lo0, scan_body)
    hi.add_incoming(s, scan_body)
    b.cbranch(b.icmp_signed("<", j, i(50)), bis_body, store)
    b.position_at_end(bis_body)
    mid = b.fmul(c(0.5), b.fadd(lo, hi))
    inside = b.fcmp_ordered("<=", _emit_gain(b, mid, ur, ui), tol2)
    j.add_incoming(b.add(j, i(1)), bis_body)
    lo.add_incoming(b.select(inside, mid, lo), bis_body)
    hi.add_incoming(b.select(inside, hi, mid), bis_body)
    b.branch(bis)
    b.position_at_end(store)
    res = b.phi(dbl)
    res.add_incoming(c(_S_MAX), scan)
    res.add_incoming(lo, bis)
    b.store(res, b.gep(out, [r]))
    r.add_incoming(b.add(r, i(1)), store)
    b.branch(rays)
    b.position_at_end(done)
    b.ret_void()
