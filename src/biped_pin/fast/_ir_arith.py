"""Arithmetic on LLVM IR values with the constants folded while emitting (llvmlite).

A value is a Python float (known when the code is written) or an ``ir.Value`` (double). Sums
and products of floats are evaluated in Python; a product with an exact 0 is 0, a factor of
exactly 1 is dropped, a sum with an exact 0 is the other term. Every floating operation is
flagged ``contract`` (LLVM may fuse a product and a sum into one FMA), as the numba kernels
are compiled. Used by :mod:`biped_pin.fast._sagittal` and :mod:`biped_pin.fast._env_codegen`.
"""

from __future__ import annotations

from typing import Any

from llvmlite import ir

__all__ = ["DBL", "I64", "Arith", "Val"]

DBL, I64 = ir.DoubleType(), ir.IntType(64)
Val = Any
"""A float or an ``ir.Value`` of type double."""

_FLAGS = ("contract",)


class Arith:
    """Folding arithmetic emitted by ``b`` (an ``ir.IRBuilder``)."""

    def __init__(self, b: ir.IRBuilder) -> None:
        self.b = b

    def v(self, x: Val) -> Any:
        """``x`` as an IR value."""
        return ir.Constant(DBL, x) if isinstance(x, float) else x

    def add(self, x: Val, y: Val) -> Val:
        if isinstance(x, float) and isinstance(y, float):
            return x + y
        if isinstance(x, float) and x == 0.0:
            return y
        if isinstance(y, float) and y == 0.0:
            return x
        return self.b.fadd(self.v(x), self.v(y), flags=_FLAGS)

    def sub(self, x: Val, y: Val) -> Val:
        if isinstance(x, float) and isinstance(y, float):
            return x - y
        if isinstance(y, float) and y == 0.0:
            return x
        if isinstance(x, float) and x == 0.0:
            return self.neg(y)
        return self.b.fsub(self.v(x), self.v(y), flags=_FLAGS)

    def neg(self, x: Val) -> Val:
        if isinstance(x, float):
            return -x
        return self.b.fneg(x, flags=_FLAGS)

    def mul(self, x: Val, y: Val) -> Val:
        if isinstance(x, float) and isinstance(y, float):
            return x * y
        if isinstance(x, float):
            x, y = y, x
        if isinstance(y, float):
            if y == 0.0:
                return 0.0
            if y == 1.0:
                return x
            if y == -1.0:
                return self.neg(x)
        return self.b.fmul(self.v(x), self.v(y), flags=_FLAGS)

    def div(self, x: Val, y: Val) -> Val:
        if isinstance(x, float) and isinstance(y, float):
            return x / y
        return self.b.fdiv(self.v(x), self.v(y), flags=_FLAGS)

    def sum(self, *xs: Val) -> Val:
        """x0 + x1 + ... left to right."""
        out: Val = 0.0
        for x in xs:
            out = self.add(out, x)
        return out

    def load(self, ptr: Any, index: int | Any) -> Any:
        """ptr[index] (a double)."""
        idx = ir.Constant(I64, index) if isinstance(index, int) else index
        return self.b.load(self.b.gep(ptr, [idx]))

    def store(self, x: Val, ptr: Any, index: int | Any) -> None:
        idx = ir.Constant(I64, index) if isinstance(index, int) else index
        self.b.store(self.v(x), self.b.gep(ptr, [idx]))

    def select_lt(self, x: Val, y: Val, a: Val, b: Val) -> Val:
        """a if x < y else b (ordered: false with a NaN)."""
        if isinstance(x, float) and isinstance(y, float):
            return a if x < y else b
        cond = self.b.fcmp_ordered("<", self.v(x), self.v(y))
        return self.b.select(cond, self.v(a), self.v(b))
