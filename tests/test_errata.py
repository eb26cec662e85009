"""Every claim of docs/paper_errata.md, checked with numbers.

E1-E6 are the wrong printed entries of eq. 9-26; P* and L* are the remarks on the properties
(section 2.2) and on the Lyapunov argument (eq. 27-33). The truth is the sympy derivation
(tools/derive_closed_form.py) and biped_pin.dynamics.paper, itself checked in tests/test_paper.py.
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

from biped_pin.dynamics import paper as bp

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
import derive_closed_form as dcf

PFIELDS = ("l1", "l2", "l3", "lc1", "lc2", "lc3", "m1", "m2", "m3", "I1", "I2", "I3", "g")
# Realistic anthropometric leg: thigh 0.43 m / 7.5 kg, shank 0.43 m / 3.5 kg, foot 0.26 m / 1.1 kg,
# COMs at 0.43 L, I = m (0.3 L)^2, no armature (the paper has none).
REAL = bp.LegParams(
    l1=0.43, l2=0.43, l3=0.26, lc1=0.43 * 0.43, lc2=0.43 * 0.43, lc3=0.43 * 0.26,
    m1=7.5, m2=3.5, m3=1.1,
    I1=7.5 * (0.3 * 0.43) ** 2, I2=3.5 * (0.3 * 0.43) ** 2, I3=1.1 * (0.3 * 0.26) ** 2,
)  # fmt: skip
# Gait-like state (model coordinates: knee q = -flexion, ankle q = pi/2 + dorsiflexion): initial
# swing, 72 % of a 1.1 s cycle of Winter (2009) Table A.1, derivatives by periodic differentiation.
GAIT = (
    np.array([0.267, -1.039, 1.261]),  # [rad]
    np.array([2.73, 0.96, 2.22]),  # [rad/s]
    np.array([-23.0, 55.9, -9.8]),  # [rad/s^2]
)
# Shipped joint limits (urdf/biped_params.yaml) [rad]
LIMITS = (np.array([-0.5236, -2.2689, 0.6981]), np.array([2.0944, 0.0, 2.0944]))


def with_(p: bp.LegParams, **kw: Any) -> bp.LegParams:
    d = {f: getattr(p, f) for f in (*PFIELDS, "armature")}
    d.update(kw)
    return bp.LegParams(**d)


def random_params(rng: np.random.Generator) -> bp.LegParams:
    l_ = rng.uniform(0.1, 1.0, 3)
    m = rng.uniform(0.3, 12.0, 3)
    return bp.LegParams(
        *l_, *(rng.uniform(0.05, 1, 3) * l_), *m, *(m * (rng.uniform(0.1, 0.5, 3) * l_) ** 2),
        g=rng.uniform(1.0, 20.0),
    )  # fmt: skip


def torus(n: int = 361) -> np.ndarray:
    """Grid over (theta2, theta3) in [-pi, pi]^2 (M does not depend on theta1)."""
    t = np.linspace(-np.pi, np.pi, n)
    t2, t3 = np.meshgrid(t, t)
    return np.stack([np.zeros_like(t2), t2, t3], axis=-1)


def fixed_printed_c(p: bp.LegParams, th: np.ndarray, dth: np.ndarray) -> np.ndarray:
    """The printed C with E3 (sign) and E4 (missing term) repaired; rows 2-3 as printed."""
    C = bp.printed_coriolis_matrix(p, th, dth).copy()
    A, D = p.l1 * (p.m2 * p.lc2 + p.m3 * p.l2), p.m3 * p.lc3 * p.l1
    s2, s23 = np.sin(th[..., 1]), np.sin(th[..., 1] + th[..., 2])
    C[..., 0, 0] -= 4 * D * s23 * (dth[..., 1] + dth[..., 2])
    C[..., 0, 1] -= A * s2 * dth[..., 1]
    return C


def mdot(fun: Any, th: np.ndarray, dth: np.ndarray, p: bp.LegParams, h: float = 1e-4) -> np.ndarray:
    return (fun(p, th + h * dth) - fun(p, th - h * dth)) / (2 * h)


@functools.cache
def lamb_printed() -> Any:
    theta, dtheta, params = dcf.symbols()
    return sp.lambdify((*theta, *dtheta, *params), list(dcf.printed()), "numpy")


# --------------------------------------------------------------------------- transcription


def test_printed_functions_equal_the_independent_transcription(rng: np.random.Generator) -> None:
    """biped_pin.dynamics.paper.printed_* == tools' sympy transcription of eq. 9-26 (typos kept)."""
    for _ in range(30):
        p = random_params(rng)
        th, dth = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-6, 6, 3)
        M, C, G = (
            np.array(x, float) for x in lamb_printed()(*th, *dth, *(getattr(p, f) for f in PFIELDS))
        )
        np.testing.assert_allclose(bp.printed_mass_matrix(p, th), M, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(
            bp.printed_coriolis_matrix(p, th, dth), C, rtol=1e-12, atol=1e-12
        )
        np.testing.assert_allclose(bp.printed_gravity(p, th), G.ravel(), rtol=1e-12, atol=1e-12)


def test_symbolic_list_of_wrong_m_and_g_entries() -> None:
    """Exactly m11 (E1), m12 (E2) and g1 (E6) differ from the derivation; by these amounts."""
    theta, _, params = dcf.symbols()
    l1, l2, _l3, lc1, lc2, lc3, m1, m2, m3, *_rest, g = params
    t1, t2, t3 = theta
    diffs = {name: d for name, _eq, d in dcf.compare() if name[0] in "mg"}
    assert set(diffs) == {"m11", "m12", "g1"}
    expected = {
        "m11": 2 * m3 * l1 * (lc2 - lc3) * sp.cos(t2 + t3),
        "m12": m2 * lc2 - m2 * lc2**2,
        "g1": (1 - g)
        * (
            (m1 * lc1 + m2 * l1 + m3 * l1) * sp.sin(t1)
            + (m2 * lc2 + m3 * l2) * sp.sin(t1 + t2)
            + m3 * lc3 * sp.sin(t1 + t2 + t3)
        ),
    }
    for name, e in expected.items():
        assert sp.expand(sp.expand_trig(diffs[name] - e)) == 0, name


# --------------------------------------------------------------------------- E1, E2: inertia matrix


def test_e1_m11_uses_lc2_for_lc3() -> None:
    th = torus(73)
    err = bp.printed_mass_matrix(REAL, th)[..., 0, 0] - bp.mass_matrix(REAL, th)[..., 0, 0]
    amp = 2 * REAL.m3 * REAL.l1 * (REAL.lc2 - REAL.lc3)
    np.testing.assert_allclose(err, amp * np.cos(th[..., 1] + th[..., 2]), atol=1e-14)
    assert 0.069 < np.abs(err).max() < 0.070  # [kg m^2]
    p = with_(REAL, lc3=REAL.lc2)  # the typo is invisible when lc2 == lc3
    np.testing.assert_allclose(
        bp.printed_mass_matrix(p, th)[..., 0, 0], bp.mass_matrix(p, th)[..., 0, 0]
    )


def test_e2_m12_is_dimensionally_wrong() -> None:
    """m12 has m2 lc2 [kg m] where m2 lc2^2 [kg m^2] belongs: the error depends on the unit."""
    th = np.array([0.3, -0.7, 1.4])
    err = bp.printed_mass_matrix(REAL, th)[0, 1] - bp.mass_matrix(REAL, th)[0, 1]
    assert err == pytest.approx(REAL.m2 * REAL.lc2 * (1 - REAL.lc2), rel=1e-12)
    assert err == pytest.approx(0.5275, abs=1e-4)  # [kg m^2] while |true m12| <= 1.05
    assert np.abs(bp.mass_matrix(REAL, torus(91))[..., 0, 1]).max() < 1.05
    mm = with_(REAL, **{f: getattr(REAL, f) * 1e3 for f in ("l1", "l2", "l3", "lc1", "lc2", "lc3")})
    mm = with_(mm, **{f: getattr(REAL, f) * 1e6 for f in ("I1", "I2", "I3")}, g=REAL.g * 1e3)
    # lengths in mm: a correct inertia matrix is exactly 1e6 times the SI one; the printed is not
    np.testing.assert_allclose(bp.mass_matrix(mm, th), 1e6 * bp.mass_matrix(REAL, th), rtol=1e-12)
    ratio = bp.printed_mass_matrix(mm, th)[0, 1] / bp.printed_mass_matrix(REAL, th)[0, 1]
    assert abs(ratio / 1e6 - 1) > 0.3


def test_printed_mass_matrix_is_not_positive_definite() -> None:
    """Property 1 fails for the printed M: indefinite on most of the configuration torus."""
    th = torus()
    lam = np.linalg.eigvalsh(bp.printed_mass_matrix(REAL, th))[..., 0]
    frac = np.mean(lam <= 0)
    assert 0.83 < frac < 0.85  # 84 % of the (theta2, theta3) torus
    assert lam.min() < -0.30  # [kg m^2]
    assert np.linalg.eigvalsh(bp.printed_mass_matrix(REAL, np.zeros(3)))[0] < -0.27  # hanging leg
    rng = np.random.default_rng(1)
    inside = rng.uniform(*LIMITS, size=(20000, 3))
    assert np.mean(np.linalg.eigvalsh(bp.printed_mass_matrix(REAL, inside))[:, 0] <= 0) > 0.95
    assert np.linalg.eigvalsh(bp.mass_matrix(REAL, th))[..., 0].min() > 0.008  # truth: SPD
    # the culprit is E2: with m12 repaired the printed M is SPD everywhere, E1 alone keeps SPD
    Mp = bp.printed_mass_matrix(REAL, th)
    Mp[..., 0, 1] = Mp[..., 1, 0] = bp.mass_matrix(REAL, th)[..., 0, 1]
    assert np.linalg.eigvalsh(Mp)[..., 0].min() > 0.008
    # still indefinite with the shipped armature of 0.05 kg m^2 per joint
    arm = with_(REAL, armature=(0.05, 0.05, 0.05))
    assert np.mean(np.linalg.eigvalsh(bp.printed_mass_matrix(arm, th))[..., 0] <= 0) > 0.5


def test_printed_model_cannot_be_simulated() -> None:
    """The printed model (M, C, g of eq. 9-26), released from rest, blows up within 1 s."""
    p = REAL

    def rhs(t: float, s: np.ndarray) -> np.ndarray:
        q, dq = s[:3], s[3:]
        f = -bp.printed_coriolis_matrix(p, q, dq) @ dq - bp.printed_gravity(p, q)
        return np.concatenate([dq, np.linalg.solve(bp.printed_mass_matrix(p, q), f)])

    def fast(t: float, s: np.ndarray) -> float:
        return 100.0 - np.abs(s[3:]).max()  # 100 rad/s

    fast.terminal = True  # type: ignore[attr-defined]
    sol = solve_ivp(rhs, (0, 2), [1.0, -0.5, 1.2, 0, 0, 0], rtol=1e-9, atol=1e-11, events=fast)
    assert sol.status == 1 and sol.t_events[0][0] < 1.0


# ------------------------------------------------------------------------- E3, E4: Coriolis matrix


def test_e3_e4_printed_c_gives_wrong_coriolis_vector_symbolically() -> None:
    res, _ = dcf.printed_residuals()
    theta, dtheta, params = dcf.symbols()
    l1, l2, _l3, _lc1, lc2, lc3, _m1, m2, m3, *_ = params
    _t1, t2, t3 = theta
    d1, d2, d3 = dtheta
    expected = l1 * (
        (m2 * lc2 + m3 * l2) * sp.sin(t2) * d2**2 + 4 * m3 * lc3 * sp.sin(t2 + t3) * d1 * (d2 + d3)
    )
    assert sp.expand(sp.expand_trig(res[0] - expected)) == 0
    assert res[1] == 0 and res[2] == 0  # rows 2 and 3 give the true vector


def test_e3_e4_printed_c_numbers(rng: np.random.Generator) -> None:
    th, dth = rng.uniform(-np.pi, np.pi, (5000, 3)), rng.uniform(-5, 5, (5000, 3))
    h = np.einsum("nij,nj->ni", bp.coriolis_matrix(REAL, th, dth), dth)
    hp = np.einsum("nij,nj->ni", bp.printed_coriolis_matrix(REAL, th, dth), dth)
    hf = np.einsum("nij,nj->ni", fixed_printed_c(REAL, th, dth), dth)
    rel = np.abs(hp[:, 0] - h[:, 0]) / np.abs(h[:, 0])
    assert np.mean(rel > 1e-3) > 0.99 and np.median(rel) > 0.5
    np.testing.assert_allclose(hp[:, 1:], h[:, 1:], atol=1e-12)
    np.testing.assert_allclose(hf, h, atol=1e-12)  # the repaired factorization is valid


def test_printed_c_pumps_energy_into_a_free_leg() -> None:
    """True M and g with the printed C: a leg released from rest gains > 100 J in 2 s."""
    p = REAL

    def run(cmat: Any) -> np.ndarray:
        def rhs(t: float, s: np.ndarray) -> np.ndarray:
            q, dq = s[:3], s[3:]
            f = -cmat(p, q, dq) @ dq - bp.gravity(p, q)
            return np.concatenate([dq, np.linalg.solve(bp.mass_matrix(p, q), f)])

        sol = solve_ivp(rhs, (0, 2), [1.0, -0.5, 1.2, 0, 0, 0], "DOP853", rtol=1e-10, atol=1e-12)
        y = sol.y.T
        E = bp.kinetic_energy(p, y[:, :3], y[:, 3:]) + bp.potential_energy(p, y[:, :3])
        return E - E[0]

    assert np.abs(run(bp.coriolis_matrix)).max() < 1e-6  # [J]
    assert run(bp.printed_coriolis_matrix).max() > 100.0  # [J]; initial E = -27.3 J


def test_printed_c_violates_properties_5_6_7(rng: np.random.Generator) -> None:
    """The printed C is not the Christoffel form: property 5, 6 (matrix) and 7 fail, even
    after repairing E3/E4; the quadratic form of property 6 holds only once repaired."""
    th, x, y = (rng.uniform(-3, 3, (200, 3)) for _ in range(3))
    for cmat in (bp.printed_coriolis_matrix, fixed_printed_c):
        cxy = np.einsum("nij,nj->ni", cmat(REAL, th, x), y)
        cyx = np.einsum("nij,nj->ni", cmat(REAL, th, y), x)
        assert np.median(np.abs(cxy - cyx).max(axis=1)) > 0.1  # property 5 fails
        N = mdot(bp.printed_mass_matrix, th, x, REAL) - 2 * cmat(REAL, th, x)
        if cmat is fixed_printed_c:  # use the true M so that only the C factorization matters
            N = mdot(bp.mass_matrix, th, x, REAL) - 2 * cmat(REAL, th, x)
        assert np.median(np.abs(N + np.swapaxes(N, 1, 2)).max(axis=(1, 2))) > 0.1  # not skew
        quad = np.abs(np.einsum("ni,nij,nj->n", x, N, x))
        if cmat is fixed_printed_c:
            assert quad.max() < 1e-6
        else:
            assert np.median(quad) > 0.1
        eps = 1e-6
        grad = np.stack(
            [
                (
                    bp.kinetic_energy(REAL, th + eps * e, x)
                    - bp.kinetic_energy(REAL, th - eps * e, x)
                )
                / (2 * eps)
                for e in np.eye(3)
            ],
            axis=-1,
        )
        ctx = np.einsum("nji,nj->ni", cmat(REAL, th, x), x)  # C^T dq
        assert np.median(np.abs(ctx - grad).max(axis=1)) > 0.1  # property 7 (corrected) fails


def test_property_7_as_printed_has_no_matrix_reading(rng: np.random.Generator) -> None:
    """C^T = 1/2 d/dq(dq^T M dq) equates a matrix with a vector; the matrix reading
    C^T = 1/2 d(M dq)/dq fails too, while C^T dq = 1/2 d/dq(dq^T M dq) holds."""
    eps = 1e-6
    for _ in range(10):
        th, dth = rng.uniform(-3, 3, 3), rng.uniform(-3, 3, 3)
        jac = np.stack(
            [
                (
                    bp.mass_matrix(REAL, th + eps * e) @ dth
                    - bp.mass_matrix(REAL, th - eps * e) @ dth
                )
                / (2 * eps)
                for e in np.eye(3)
            ],
            axis=-1,
        )
        C = bp.coriolis_matrix(REAL, th, dth)
        assert np.abs(C.T - 0.5 * jac).max() > 1e-2
        grad = 0.5 * jac.T @ dth  # d/dq (1/2 dq^T M dq)
        np.testing.assert_allclose(C.T @ dth, grad, atol=1e-8)


# --------------------------------------------------------------------------- E6: gravity


def test_e6_g1_lacks_the_factor_g() -> None:
    th = np.array([0.35, 0.0, np.pi / 2])
    gp, gt = bp.printed_gravity(REAL, th), bp.gravity(REAL, th)
    assert gp[0] * REAL.g == pytest.approx(gt[0], rel=1e-12)
    np.testing.assert_allclose(gp[1:], gt[1:], rtol=1e-12)
    # printed g1 does not change with g (moon gravity, same hip torque): dimensionally kg m
    assert bp.printed_gravity(with_(REAL, g=1.62), th)[0] == pytest.approx(gp[0], rel=1e-12)
    assert 14.5 < gt[0] - gp[0] < 14.7  # [N m] missing of 16.2 N m (hip 20 deg, foot forward)


def test_e6_printed_g_in_the_controller_leaves_a_hip_offset() -> None:
    """PD + printed g (eq. 27 with eq. 24), Kp = 100 N m/rad, straight leg, hip set point 20 deg:
    the equilibrium is no longer the set point: the hip sags about 6 deg."""
    kp = 100.0
    qd = np.array([np.deg2rad(20.0), 0.0, np.pi / 2])

    def residual(q: np.ndarray) -> np.ndarray:  # M qdd = 0 at rest: tau - g(q) = 0
        return kp * (qd - q) + bp.printed_gravity(REAL, q) - bp.gravity(REAL, q)

    qe = fsolve(residual, qd, xtol=1e-13)
    assert np.abs(residual(qe)).max() < 1e-9
    err = np.rad2deg(qd - qe)
    assert 5.9 < err[0] < 6.2 and np.abs(err[1:]).max() < 1e-9


# --------------------------------------------------------------------------- overall consequence


def test_printed_model_torque_error_on_a_gait_state() -> None:
    q, dq, ddq = GAIT
    tau = bp.inverse_dynamics(REAL, q, dq, ddq)
    taup = (
        bp.printed_mass_matrix(REAL, q) @ ddq
        + bp.printed_coriolis_matrix(REAL, q, dq) @ dq
        + bp.printed_gravity(REAL, q)
    )
    err = taup - tau
    assert 26.0 < err[0] < 27.0  # [N m], true hip torque -9.2 N m: wrong sign
    assert -12.5 < err[1] < -11.5  # [N m], true knee torque -4.1 N m
    assert abs(err[2]) < 1e-12  # the ankle row is right
    assert tau[0] < 0 < taup[0]
    m_part = (bp.printed_mass_matrix(REAL, q) - bp.mass_matrix(REAL, q)) @ ddq
    assert 27.5 < m_part[0] < 28.5 and -12.5 < m_part[1] < -11.5  # E1 + E2 dominate here
    c_part = (bp.printed_coriolis_matrix(REAL, q, dq) - bp.coriolis_matrix(REAL, q, dq)) @ dq
    assert 0.01 < c_part[0] < 0.03
    assert -1.5 < bp.printed_gravity(REAL, q)[0] - bp.gravity(REAL, q)[0] < -1.4


# --------------------------------------------------------------------------- eq. 1-4


def test_dh_matrices_as_printed_are_consistent(rng: np.random.Generator) -> None:
    """Eq. 1-4 typed in from the paper agree with dh_transforms and with proper rotations."""
    L = 0.167
    for _ in range(10):
        p = random_params(rng)
        t = rng.uniform(-np.pi, np.pi, 3)
        s1, c1 = np.sin(t[0]), np.cos(t[0])
        s12, c12 = np.sin(t[0] + t[1]), np.cos(t[0] + t[1])
        s123, c123 = np.sin(t.sum()), np.cos(t.sum())
        y3 = p.l3 * s123 + p.l2 * s12 + p.l1 * s1
        z3 = -p.l3 * c123 - p.l2 * c12 - p.l1 * c1
        printed = [
            [[0, 0, 1, L], [0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1]],
            [[0, 0, 1, L], [s1, c1, 0, p.l1 * s1], [-c1, s1, 0, -p.l1 * c1], [0, 0, 0, 1]],
            [[0, 0, 1, L], [s12, c12, 0, p.l2 * s12 + p.l1 * s1],
             [-c12, s12, 0, -p.l2 * c12 - p.l1 * c1], [0, 0, 0, 1]],
            [[0, 0, 1, L], [s123, c123, 0, y3], [-c123, s123, 0, z3], [0, 0, 0, 1]],
        ]  # fmt: skip
        for T, Tp in zip(bp.dh_transforms(p, t, L), printed, strict=True):
            np.testing.assert_allclose(T, Tp, atol=1e-14)
            assert np.linalg.det(np.array(Tp)[:3, :3]) == pytest.approx(1.0)


# --------------------------------------------------------------------------- eq. 27-33


def _closed_loop(cmat: Any, kp: np.ndarray, kv: np.ndarray, qd: np.ndarray) -> Any:
    p = REAL

    def rhs(t: float, s: np.ndarray) -> np.ndarray:
        q, dq = s[:3], s[3:6]
        tau = kp @ (qd - q) - kv @ dq + bp.gravity(p, q)  # eq. 27 with constant set point
        ddq = np.linalg.solve(bp.mass_matrix(p, q), tau - cmat(p, q, dq) @ dq - bp.gravity(p, q))
        return np.concatenate([dq, ddq, [dq @ kv @ dq]])

    s0 = np.array([0.0, -0.3, 1.2, 4.0, -6.0, 5.0, 0.0])
    sol = solve_ivp(rhs, (0, 1.5), s0, "DOP853", rtol=1e-11, atol=1e-12)
    q, dq = sol.y[:3].T, sol.y[3:6].T
    e = qd - q
    V = 0.5 * np.einsum("ni,nij,nj->n", dq, bp.mass_matrix(p, q), dq)
    V = V + 0.5 * np.einsum("ni,ij,nj->n", e, kp, e)
    return V - V[0], -sol.y[6]


def test_lyapunov_derivative_eq31_holds_for_the_correct_model() -> None:
    kp, kv = np.diag([100.0, 80.0, 30.0]), np.diag([10.0, 8.0, 3.0])
    qd = np.array([0.35, -1.05, np.pi / 2])
    dV, expected = _closed_loop(bp.coriolis_matrix, kp, kv, qd)  # V(t) - V(0) = -int dq Kv dq
    np.testing.assert_allclose(dV, expected, atol=1e-7)
    assert -39.0 < expected[-1] < -37.0  # [J] it really dissipates
    dVp, expp = _closed_loop(bp.printed_coriolis_matrix, kp, kv, qd)
    assert 2.0 < np.abs(dVp - expp).max() < 3.0  # [J] the printed C breaks eq. 31


def test_eq32_strict_inequality_is_false_at_rest() -> None:
    """V_dot = -dq^T Kv dq is only <= 0: it vanishes at rest away from the set point, where the
    closed loop (28) still accelerates; this is why LaSalle (33) is needed."""
    kp, kv = np.diag([100.0, 80.0, 30.0]), np.diag([10.0, 8.0, 3.0])
    q, dq, qd = np.array([0.1, -0.5, 1.3]), np.zeros(3), np.array([0.35, -1.05, np.pi / 2])
    M = bp.mass_matrix(REAL, q)
    ddq = np.linalg.solve(M, kp @ (qd - q) - kv @ dq - bp.coriolis_matrix(REAL, q, dq) @ dq)
    vdot = dq @ M @ ddq + 0.5 * dq @ mdot(bp.mass_matrix, q, dq, REAL) @ dq - (qd - q) @ kp @ dq
    assert vdot == 0.0 and np.abs(ddq).max() > 1.0


def test_lyapunov_candidate_with_printed_m_is_not_positive_definite() -> None:
    q = np.zeros(3)  # hanging leg at the set point: V = 1/2 dq^T M dq
    vec = np.linalg.eigh(bp.printed_mass_matrix(REAL, q))[1]
    dq = vec[:, 0]
    assert 0.5 * dq @ bp.printed_mass_matrix(REAL, q) @ dq < -0.13  # [J] V < 0 for |dq| = 1
    assert 0.5 * dq @ bp.mass_matrix(REAL, q) @ dq > 0


def test_derivation_tool_reports_the_errata(capsys: pytest.CaptureFixture[str]) -> None:
    """``python tools/derive_closed_form.py`` prints the derivation and exactly these errata."""
    dcf.main()
    out = capsys.readouterr().out
    for line in ("(9) m11: 2*l1*m3*(lc2 - lc3)*cos(t2 + t3)", "(10) m12: lc2*m2*(1 - lc2)"):
        assert line in out
    assert "(24) g1:" in out and "(25) g2" not in out and "(26) g3" not in out
    assert not any(f"({eq}) m" in out for eq in (11, 12, 13, 14))
    assert "row 2: 0" in out and "row 3: 0" in out and "row 1: 0" not in out
    assert "m33 = I3 + lc3**2*m3" in out
