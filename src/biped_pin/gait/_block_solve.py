"""Block-tridiagonal linear solves in numpy (the minimum-jerk system of
:mod:`biped_pin.gait.spline`), batched over independent systems.

``lower[:, b]`` is block (b, b-1), ``diag[:, b]`` block (b, b) and ``upper[:, b]`` block
(b, b+1) of each system; ``lower[:, 0]`` and ``upper[:, -1]`` are not read. Block Gaussian
elimination without pivoting between blocks (LAPACK's partial pivoting inside each block):
stable for symmetric positive definite systems, whose Schur complements stay positive
definite (Golub & Van Loan, *Matrix Computations*, 4th ed., 2013, section 4.5.1). Cost: one
small batched solve per block, O(number of blocks).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["cyclic_pairs", "solve_block_tridiagonal"]

FloatArray = NDArray[np.float64]


def cyclic_pairs(n: int, periodic: bool) -> NDArray[np.intp]:
    """Knot order that makes a chain of ``n`` knots block-tridiagonal with 2 knots per block.

    A chain: 0, 1, 2, ... A cycle (knot n-1 next to knot 0): 0, n-1, 1, n-2, 2, ...; block b
    then holds knots b and n-1-b, and each knot's neighbours lie in blocks b-1..b+1.
    """
    k = np.arange(n)
    if not periodic:
        return k
    order = np.empty(n, dtype=np.intp)
    order[0::2] = k[: (n + 1) // 2]
    order[1::2] = k[::-1][: n // 2]
    return order


def solve_block_tridiagonal(
    lower: FloatArray, diag: FloatArray, upper: FloatArray, rhs: FloatArray
) -> FloatArray:
    """Solve the systems (B, nb, s, s) blocks, ``rhs`` (B, nb, s) -> x (B, nb, s).

    Raises ``numpy.linalg.LinAlgError`` when a pivot block is exactly singular.
    """
    nb = diag.shape[1]
    gain = np.empty_like(upper)  # D_b^-1 U_b after elimination
    z = np.empty_like(rhs)
    for b in range(nb):
        d, y = diag[:, b], rhs[:, b, :, None]
        if b:
            d = d - lower[:, b] @ gain[:, b - 1]
            y = y - lower[:, b] @ z[:, b - 1, :, None]
        sol = np.linalg.solve(d, np.concatenate([upper[:, b], y], axis=2))
        gain[:, b], z[:, b] = sol[:, :, :-1], sol[:, :, -1]
    x = z
    for b in range(nb - 2, -1, -1):
        x[:, b] -= (gain[:, b] @ x[:, b + 1, :, None])[:, :, 0]
    return x
