"""Euler-Lagrange derivation of one leg's closed-form model, compared with the printed eq. 9-26.

Run ``python tools/derive_closed_form.py`` to print the derived inertia matrix M, the
Christoffel-symbol Coriolis matrix C, the gravity vector g and, entry by entry, how the
entries printed in the paper differ from them.

The core is reusable: :func:`derive` returns the sympy matrices (cached), :func:`printed`
returns the printed entries as sympy expressions (transcribed independently of
``biped_pin.dynamics.paper``), and :func:`compare` returns the differences.

Model (one leg, the paper's {SPD}): a planar 3-link chain hanging from a fixed hip, revolute
joints about the base x axis, theta = 0 hanging straight down, link i of length l_i, mass m_i,
centre of mass at lc_i from its proximal joint on the link line, inertia I_i about its centre of
mass about the joint axis, gravity g along -z. Potential energy is zero at the hip height.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import sympy as sp

__all__ = ["Derivation", "compare", "derive", "main", "printed", "printed_residuals", "symbols"]


@dataclass(frozen=True)
class Derivation:
    """Symbolic results of the Euler-Lagrange derivation (all sympy objects)."""

    theta: tuple[sp.Symbol, sp.Symbol, sp.Symbol]
    dtheta: tuple[sp.Symbol, sp.Symbol, sp.Symbol]
    params: tuple[sp.Symbol, ...]  # l1 l2 l3 lc1 lc2 lc3 m1 m2 m3 I1 I2 I3 g
    M: sp.Matrix
    C: sp.Matrix
    G: sp.Matrix
    K: sp.Expr
    U: sp.Expr
    h: sp.Matrix  # C(theta, dtheta) dtheta, obtained directly from the Lagrangian
    positions: sp.Matrix  # rows: com1 com2 com3 knee ankle toe; columns: y z


@functools.cache
def symbols() -> tuple[tuple[sp.Symbol, ...], tuple[sp.Symbol, ...], tuple[sp.Symbol, ...]]:
    """Return (theta, dtheta, params) symbols; params in LegParams field order."""
    theta = sp.symbols("t1:4", real=True)
    dtheta = sp.symbols("dt1:4", real=True)
    params = sp.symbols("l1 l2 l3 lc1 lc2 lc3 m1 m2 m3 I1 I2 I3 g", positive=True)
    return theta, dtheta, params


def _canon(expr: sp.Expr) -> sp.Expr:
    """Canonical form: polynomial in sin/cos of t1..t3, linear in each sine."""
    theta, _, _ = symbols()
    e = sp.expand(sp.expand_trig(sp.expand(expr)))
    for th in theta:
        e = sp.expand(e.subs(sp.sin(th) ** 2, 1 - sp.cos(th) ** 2))
    return e


def _tidy(expr: sp.Expr) -> sp.Expr:
    """Compact display form (trigsimp of the canonical form); slow, for printing only."""
    return sp.trigsimp(sp.factor_terms(_canon(expr)))


@functools.cache
def derive(simplify: bool = False) -> Derivation:
    """Derive M, C (Christoffel symbols of the first kind) and g from the Lagrangian.

    With ``simplify=False`` (fast, for numeric tests) the entries are correct but unsimplified;
    ``simplify=True`` trig-simplifies every entry for display (a few seconds).
    """
    theta, dtheta, params = symbols()
    l1, l2, l3, lc1, lc2, lc3, m1, m2, m3, I1, I2, I3, g = params
    t1, t2, t3 = theta
    a = (t1, t1 + t2, t1 + t2 + t3)  # absolute link angles
    tidy = _tidy if simplify else sp.expand

    def point(lengths: tuple[sp.Expr, ...]) -> sp.Matrix:
        return sp.Matrix(
            [
                sum(ln * sp.sin(a[i]) for i, ln in enumerate(lengths)),
                -sum(ln * sp.cos(a[i]) for i, ln in enumerate(lengths)),
            ]
        )

    coms = [point((lc1,)), point((l1, lc2)), point((l1, l2, lc3))]
    joints = [point((l1,)), point((l1, l2)), point((l1, l2, l3))]
    q = sp.Matrix(theta)
    qd = sp.Matrix(dtheta)
    omegas = (dtheta[0], dtheta[0] + dtheta[1], dtheta[0] + dtheta[1] + dtheta[2])
    K = sp.Integer(0)
    U = sp.Integer(0)
    for com, m, inertia, w in zip(coms, (m1, m2, m3), (I1, I2, I3), omegas, strict=True):
        v = com.jacobian(q) * qd  # COM velocity in the leg plane
        K += sp.Rational(1, 2) * m * (v.T * v)[0, 0] + sp.Rational(1, 2) * inertia * w**2
        U += m * g * com[1]  # z up, zero at the hip
    K = _canon(K)
    M = sp.zeros(3, 3)
    for i in range(3):
        for j in range(i, 3):
            M[i, j] = M[j, i] = tidy(sp.diff(K, dtheta[i], dtheta[j]))
    G = sp.Matrix([tidy(sp.diff(U, th)) for th in theta])
    # C and h are derivatives of the (compact) M: expanding keeps them compact.
    C = sp.zeros(3, 3)
    for k in range(3):
        for j in range(3):
            C[k, j] = sp.expand(
                sum(
                    sp.Rational(1, 2)
                    * (
                        sp.diff(M[k, j], theta[i])
                        + sp.diff(M[k, i], theta[j])
                        - sp.diff(M[i, j], theta[k])
                    )
                    * dtheta[i]
                    for i in range(3)
                )
            )
    # Coriolis/centrifugal vector straight from the Euler-Lagrange equations (independent of C):
    # d/dt dK/ddq - dK/dq = M ddq + h, with h the terms free of ddq.
    p = M * qd
    h = sp.Matrix([sp.expand((p[k].diff(q.T) * qd)[0, 0] - sp.diff(K, theta[k])) for k in range(3)])
    positions = sp.Matrix.vstack(*(c.T for c in coms), *(j.T for j in joints))
    return Derivation(theta, dtheta, params, M, C, G, K, U, h, positions)


@functools.cache
def printed() -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    """Return the entries of eq. 9-26 exactly as printed (typos kept) as (M, C, g)."""
    theta, dtheta, params = symbols()
    l1, l2, _l3, lc1, lc2, lc3, m1, m2, m3, I1, I2, I3, g = params
    t1, t2, t3 = theta
    d1, d2, d3 = dtheta
    s, c = sp.sin, sp.cos
    m11 = (
        m1 * lc1**2 + m2 * l1**2 + m3 * l1**2 + m2 * lc2**2 + m3 * l2**2
        + 2 * (m2 * lc2 * l1 + m3 * l2 * l1) * c(t2)
        + m3 * lc3**2 + 2 * m3 * lc3 * l2 * c(t3) + 2 * m3 * lc2 * l1 * c(t2 + t3) + I1 + I2 + I3
    )  # fmt: skip
    m12 = (
        m2 * lc2 + m3 * l2**2 + (m2 * lc2 * l1 + m3 * l2 * l1) * c(t2) + 2 * m3 * lc3 * l2 * c(t3)
        + m3 * lc3 * l1 * c(t2 + t3) + m3 * lc3**2 + I2 + I3
    )  # fmt: skip
    m13 = m3 * lc3**2 + m3 * lc3 * l2 * c(t3) + m3 * lc3 * l1 * c(t2 + t3) + I3
    m22 = m2 * lc2**2 + m3 * l2**2 + m3 * lc3**2 + 2 * m3 * lc3 * l2 * c(t3) + I2 + I3
    m23 = m3 * lc3**2 + m3 * lc3 * l2 * c(t3) + I3
    m33 = m3 * lc3**2 + I3
    M = sp.Matrix([[m11, m12, m13], [m12, m22, m23], [m13, m23, m33]])
    c11 = (
        -2 * (m2 * lc2 * l1 + m3 * l2 * l1) * s(t2) * d2 - 2 * m3 * lc3 * l2 * s(t3) * d3
        + 2 * m3 * lc3 * l1 * s(t2 + t3) * (d2 + d3)
    )  # fmt: skip
    c12 = -2 * m3 * lc3 * l2 * s(t3) * d3 - m3 * lc3 * l1 * s(t2 + t3) * (d2 + d3)
    c13 = -m3 * lc3 * l2 * s(t3) * d3 - m3 * lc3 * l1 * s(t2 + t3) * (d2 + d3)
    c21 = (
        (m2 * lc2 + m3 * l2) * l1 * s(t2) * d1 + m3 * lc3 * l1 * s(t2 + t3) * d1
        - 2 * m3 * lc3 * l2 * s(t3) * d3
    )  # fmt: skip
    c22 = -2 * m3 * lc3 * l2 * s(t3) * d3
    c23 = -m3 * lc3 * l2 * s(t3) * d3
    c31 = (
        m3 * lc3 * l2 * s(t3) * d1
        + 2 * m3 * lc3 * l2 * s(t3) * d2
        + m3 * lc3 * l1 * s(t2 + t3) * d1
    )
    c32 = m3 * lc3 * l2 * s(t3) * d2
    c33 = sp.Integer(0)
    C = sp.Matrix([[c11, c12, c13], [c21, c22, c23], [c31, c32, c33]])
    g1 = (
        (m1 * lc1 + m2 * l1 + m3 * l1) * s(t1) + (m2 * lc2 + m3 * l2) * s(t1 + t2)
        + m3 * lc3 * s(t1 + t2 + t3)
    )  # fmt: skip
    g2 = (m2 * lc2 + m3 * l2) * g * s(t1 + t2) + m3 * lc3 * g * s(t1 + t2 + t3)
    g3 = m3 * lc3 * g * s(t1 + t2 + t3)
    return M, C, sp.Matrix([g1, g2, g3])


_EQ = {
    "M": ((9, 10, 11), (10, 12, 13), (11, 13, 14)),
    "C": ((15, 16, 17), (18, 19, 20), (21, 22, 23)),
}
_EQ_G = (24, 25, 26)


def compare() -> list[tuple[str, int, sp.Expr]]:
    """Return (entry name, equation number, printed - derived) for every differing entry."""
    d = derive()
    pM, pC, pG = printed()
    out: list[tuple[str, int, sp.Expr]] = []
    for name, pm, dm in (("m", pM, d.M), ("c", pC, d.C)):
        eqs = _EQ["M" if name == "m" else "C"]
        for i in range(3):
            for j in range(3):
                if name == "m" and j < i:
                    continue  # symmetric: m21 = m12 etc. by the paper's own statement
                diff = _canon(pm[i, j] - dm[i, j])
                if diff != 0:
                    out.append((f"{name}{i + 1}{j + 1}", eqs[i][j], _tidy(diff)))
    for i in range(3):
        diff = _canon(pG[i] - d.G[i])
        if diff != 0:
            out.append((f"g{i + 1}", _EQ_G[i], sp.factor(_tidy(diff))))
    return out


def printed_residuals() -> tuple[sp.Matrix, sp.Matrix]:
    """Return (C_p dq - h, N + N^T) for the printed C_p, N = Mdot_p - 2 C_p (canonical forms).

    The first is zero iff the printed C gives the true Coriolis/centrifugal vector h; the second
    is zero iff the printed Mdot - 2 C is skew-symmetric.
    """
    d = derive()
    pM, pC, _ = printed()
    qd = sp.Matrix(d.dtheta)
    res = (pC * qd - d.h).applyfunc(_canon)
    mdot = sp.Matrix(
        3,
        3,
        lambda i, j: sum(
            sp.diff(pM[i, j], t) * dt for t, dt in zip(d.theta, d.dtheta, strict=True)
        ),
    )
    n = mdot - 2 * pC
    return res, (n + n.T).applyfunc(_canon)


def main() -> None:
    """Print the derivation and the comparison with the printed entries."""
    d = derive(simplify=True)
    print("Derived inertia matrix M(theta) (symmetric, I_i about the COM):")
    for i in range(3):
        for j in range(i, 3):
            print(f"  m{i + 1}{j + 1} = {d.M[i, j]}")
    print("\nDerived Coriolis matrix C(theta, dtheta) (Christoffel symbols of the first kind):")
    for i in range(3):
        for j in range(3):
            print(f"  c{i + 1}{j + 1} = {d.C[i, j]}")
    print("\nDerived gravity vector g(theta) = dU/dtheta, U = g sum m_i z_ci (zero at the hip):")
    for i in range(3):
        print(f"  g{i + 1} = {d.G[i]}")
    print("\nPrinted entries that differ from the derivation (printed - derived):")
    for name, eq, diff in compare():
        print(f"  ({eq}) {name}: {diff}")
    print("  (C is not unique: entries c_ij may differ from Christoffel's and still be valid;")
    print("   what must hold is C(theta, dtheta) dtheta = h, checked next.)")
    res, sym = printed_residuals()
    print("\nPrinted C(theta, dtheta) dtheta - true Coriolis/centrifugal vector h:")
    for i in range(3):
        print(f"  row {i + 1}: {sp.factor(_tidy(res[i]))}")
    print("\nPrinted (Mdot - 2 C) + (Mdot - 2 C)^T (all zero iff skew-symmetric):")
    for i in range(3):
        for j in range(i, 3):
            print(f"  [{i + 1},{j + 1}]: {sp.factor(_tidy(sym[i, j]))}")


if __name__ == "__main__":
    main()
