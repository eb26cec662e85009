"""Straight-line arithmetic recorded with its constants folded, emitted as LLVM IR.

:class:`Writer` records the operations of one function (loads from and stores to row-major
``(., n)`` float64 arrays, sums of products, reciprocals, the return value); a product with an
exact 0 is dropped and a factor of exactly 1 is not multiplied, while writing. :func:`render`
emits them as an LLVM function of :func:`signature` (every operation flagged ``contract``, so
LLVM may fuse a product and a sum into one FMA). Used by :mod:`biped_pin.fast._tree_codegen`.
"""

from __future__ import annotations

from typing import Any

__all__ = ["Mat", "Val", "Vec", "Writer", "render", "signature"]

Val = float | str
"""A scalar of the generated code: a constant or the name of a value."""
Vec = list[Val]
Mat = list[list[Val]]


class Writer:
    """Records the operations of one function, folding constants: ``("load", name, array,
    row, col)``, ``("store", array, row, col, value)``, ``("recip", name, x)``, ``("ret",
    value)`` and ``("lin", name, [(coef, a or None, b)], const)`` (each non-constant sum of
    products is one value)."""

    def __init__(self) -> None:
        self.ops: list[tuple[Any, ...]] = []
        self._k = 0

    def _name(self) -> str:
        self._k += 1
        return f"x{self._k}"

    def load(self, array: str, row: int | str, col: int) -> str:
        """Element [row, col] of the argument ``array`` (``row`` "st": the stage argument)."""
        name = self._name()
        self.ops.append(("load", name, array, row, col))
        return name

    def store(self, array: str, row: int | str, col: int, value: Val) -> None:
        self.ops.append(("store", array, row, col, value))

    def ret(self, value: Val) -> None:
        self.ops.append(("ret", value))

    def recip(self, x: Val) -> Val:
        if isinstance(x, float):
            return 1.0 / x
        name = self._name()
        self.ops.append(("recip", name, x))
        return name

    def lin(self, terms: list[tuple[float, Val, Val]], const: float = 0.0) -> Val:
        """sum coef * a * b + const, exact zeros and unit factors folded."""
        parts: list[tuple[float, str | None, str]] = []
        for coef, a, b in terms:
            if isinstance(a, float) and isinstance(b, float):
                const += coef * a * b
                continue
            if isinstance(b, float):
                a, b = b, a
            assert isinstance(b, str)
            if isinstance(a, float):
                coef *= a
                if coef != 0.0:
                    parts.append((coef, None, b))
            else:
                parts.append((coef, a, b))
        if not parts:
            return const
        if len(parts) == 1 and const == 0.0 and parts[0][:2] == (1.0, None):
            return parts[0][2]
        name = self._name()
        self.ops.append(("lin", name, parts, const))
        return name

    def dot(self, pairs: list[tuple[Val, Val]], const: float = 0.0) -> Val:
        """sum a * b + const (:meth:`lin`)."""
        return self.lin([(1.0, a, b) for a, b in pairs], const)

    def add(self, *xs: Val) -> Val:
        return self.lin([(1.0, 1.0, x) for x in xs])

    def sub(self, a: Val, b: Val) -> Val:
        return self.lin([(1.0, 1.0, a), (-1.0, 1.0, b)])

    def mul(self, a: Val, b: Val) -> Val:
        return self.dot([(a, b)])

    # -- 3-vectors and 3 x 3 matrices --
    def mv(self, M: Mat, x: Vec) -> Vec:
        return [self.dot([(M[r][k], x[k]) for k in range(3)]) for r in range(3)]

    def mtv(self, M: Mat, x: Vec) -> Vec:
        return [self.dot([(M[k][r], x[k]) for k in range(3)]) for r in range(3)]

    def mm(self, A: Mat, B: Mat) -> Mat:
        return [
            [self.dot([(A[r][k], B[k][c]) for k in range(3)]) for c in range(3)] for r in range(3)
        ]

    def cross(self, a: Vec, b: Vec) -> Vec:
        """a x b."""
        out: Vec = []
        for r in range(3):
            i, j = (r + 1) % 3, (r + 2) % 3
            out.append(self.lin([(1.0, a[i], b[j]), (-1.0, a[j], b[i])]))
        return out

    def vadd(self, a: Vec, b: Vec) -> Vec:
        return [self.add(a[r], b[r]) for r in range(3)]

    def sym_rot(self, R: Mat, A: Mat) -> Mat:
        """R A R' of a symmetric A (upper triangle computed, mirrored)."""
        T = self.mm(R, A)
        out: Mat = [[0.0] * 3 for _ in range(3)]
        for r in range(3):
            for c in range(r, 3):
                out[r][c] = out[c][r] = self.dot([(T[r][k], R[c][k]) for k in range(3)])
        return out

    def rot(self, R: Mat, B: Mat) -> Mat:
        """R B R'."""
        T = self.mm(R, B)
        return [
            [self.dot([(T[r][k], R[c][k]) for k in range(3)]) for c in range(3)] for r in range(3)
        ]


def signature() -> Any:
    """LLVM type of every generated function: ``double f(double* sc, double* V, double* A,
    int64 st)`` (row-major (., n) arrays; ``st`` the row of V and A)."""
    from llvmlite import ir

    dbl = ir.DoubleType()
    return ir.FunctionType(dbl, [dbl.as_pointer()] * 3 + [ir.IntType(64)])


def render(module: Any, fname: str, w: Writer, n: int) -> None:
    """Emit the recorded operations of ``w`` as the LLVM function ``fname``."""
    from llvmlite import ir

    dbl, i64 = ir.DoubleType(), ir.IntType(64)
    fn = ir.Function(module, signature(), fname)
    fn.attributes.add("nounwind")
    arrays = dict(zip(("sc", "V", "A"), fn.args[:3], strict=True))
    b = ir.IRBuilder(fn.append_basic_block("entry"))
    row_st = b.mul(fn.args[3], ir.Constant(i64, n))
    vals: dict[str, Any] = {}
    flags = ("contract",)

    def val(x: Val) -> Any:
        return ir.Constant(dbl, x) if isinstance(x, float) else vals[x]

    def ptr(array: str, row: int | str, col: int) -> Any:
        off = (
            ir.Constant(i64, row * n + col)
            if isinstance(row, int)
            else b.add(row_st, ir.Constant(i64, col))
        )
        return b.gep(arrays[array], [off])

    for op in w.ops:
        kind = op[0]
        if kind == "load":
            vals[op[1]] = b.load(ptr(op[2], op[3], op[4]))
        elif kind == "store":
            b.store(val(op[4]), ptr(op[1], op[2], op[3]))
        elif kind == "recip":
            vals[op[1]] = b.fdiv(ir.Constant(dbl, 1.0), val(op[2]), flags=flags)
        elif kind == "ret":
            b.ret(val(op[1]))
        else:  # lin: sum of coef * a * b, left to right, then the constant
            acc = None
            for coef, a, x in op[2]:
                term = vals[x] if a is None else b.fmul(vals[a], vals[x], flags=flags)
                if abs(coef) != 1.0:
                    term = b.fmul(ir.Constant(dbl, abs(coef)), term, flags=flags)
                if acc is None:
                    acc = term if coef > 0.0 else b.fneg(term, flags=flags)
                else:
                    acc = (b.fadd if coef > 0.0 else b.fsub)(acc, term, flags=flags)
            if op[3] != 0.0:
                acc = b.fadd(acc, ir.Constant(dbl, op[3]), flags=flags)
            vals[op[1]] = acc
