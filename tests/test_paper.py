"""The corrected closed form (biped_pin.dynamics.paper) against independent truth.

Truth sources: the sympy Euler-Lagrange derivation (tools/derive_closed_form.py), central finite
differences, a forward-dynamics integration (energy balance) and Pinocchio (crba, Coriolis
matrix, generalized gravity, rnea, frame placements) on a hand-built and the shipped model.
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from biped_pin.dynamics import paper as bp
from biped_pin.errors import ConfigError, ModelError

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
import derive_closed_form as dcf

# Realistic anthropometric leg: thigh 0.43 m / 7.5 kg, shank 0.43 m / 3.5 kg, foot 0.26 m / 1.1 kg.
REAL = bp.LegParams(
    l1=0.43, l2=0.43, l3=0.26, lc1=0.43 * 0.43, lc2=0.43 * 0.43, lc3=0.43 * 0.26,
    m1=7.5, m2=3.5, m3=1.1,
    I1=7.5 * (0.3 * 0.43) ** 2, I2=3.5 * (0.3 * 0.43) ** 2, I3=1.1 * (0.3 * 0.26) ** 2,
)  # fmt: skip
PFIELDS = ("l1", "l2", "l3", "lc1", "lc2", "lc3", "m1", "m2", "m3", "I1", "I2", "I3", "g")


def random_params(rng: np.random.Generator, armature: bool = False) -> bp.LegParams:
    l_ = rng.uniform(0.1, 1.0, 3)
    m = rng.uniform(0.3, 12.0, 3)
    return bp.LegParams(
        *l_, *(rng.uniform(0, 1, 3) * l_), *m, *(m * (rng.uniform(0.1, 0.5, 3) * l_) ** 2),
        g=rng.uniform(1.0, 20.0),
        armature=tuple(rng.uniform(0, 0.1, 3)) if armature else (0.0, 0.0, 0.0),
    )  # fmt: skip


def pvals(p: bp.LegParams) -> list[float]:
    return [getattr(p, f) for f in PFIELDS]


@functools.cache
def sym() -> Any:
    """Lambdified sympy derivation: f(theta, dtheta, params) -> (M, C, G, h, K, U, positions)."""
    d = dcf.derive()
    args = (*d.theta, *d.dtheta, *d.params)
    return sp.lambdify(args, [d.M, d.C, d.G, d.h, d.K, d.U, d.positions], "numpy")


def sym_eval(th: np.ndarray, dth: np.ndarray, p: bp.LegParams) -> list[np.ndarray]:
    return [np.array(x, dtype=float) for x in sym()(*th, *dth, *pvals(p))]


def fd_mdot(th: np.ndarray, dth: np.ndarray, p: bp.LegParams, h: float = 1e-3) -> np.ndarray:
    """Mdot = d/dt M(theta + t dtheta) at t = 0, fourth-order central difference."""

    speed = float(np.linalg.norm(dth))
    u = dth / speed if speed > 0 else dth

    def m(t: float) -> np.ndarray:
        return bp.mass_matrix(p, th + t * u)

    return speed * (m(-2 * h) - 8 * m(-h) + 8 * m(h) - m(2 * h)) / (12 * h)


# --------------------------------------------------------------------------- closed form vs sympy


def test_closed_form_equals_sympy_derivation(rng: np.random.Generator) -> None:
    for _ in range(40):
        p = random_params(rng)
        th, dth = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-6, 6, 3)
        M, C, G, h, K, U, pos = sym_eval(th, dth, p)
        np.testing.assert_allclose(bp.mass_matrix(p, th), M, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(bp.coriolis_matrix(p, th, dth), C, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(bp.gravity(p, th), G.ravel(), rtol=1e-12, atol=1e-12)
        Cv = bp.coriolis_matrix(p, th, dth) @ dth  # C dtheta == h straight from the Lagrangian
        np.testing.assert_allclose(Cv, h.ravel(), rtol=1e-12, atol=1e-12)
        assert abs(bp.kinetic_energy(p, th, dth) - K) <= 1e-12 * max(1.0, abs(K))
        assert abs(bp.potential_energy(p, th) - U) <= 1e-12 * max(1.0, abs(U))
        fk = bp.forward_kinematics(p, th)
        got = np.stack([fk.com1, fk.com2, fk.com3, fk.knee, fk.ankle, fk.toe])
        np.testing.assert_allclose(got, pos, rtol=1e-12, atol=1e-12)


def test_batched_calls_equal_single_calls(rng: np.random.Generator) -> None:
    p = random_params(rng, armature=True)
    th, dth, tau = (rng.uniform(-3, 3, (4, 5, 3)) for _ in range(3))
    for fun, args in (
        (bp.mass_matrix, (th,)),
        (bp.coriolis_matrix, (th, dth)),
        (bp.gravity, (th,)),
        (bp.forward_dynamics, (th, dth, tau)),
        (bp.kinetic_energy, (th, dth)),
        (bp.potential_energy, (th,)),
        (bp.printed_mass_matrix, (th,)),
        (bp.printed_coriolis_matrix, (th, dth)),
        (bp.printed_gravity, (th,)),
    ):
        batch = fun(p, *args)
        for i, j in ((0, 0), (3, 4), (2, 1)):
            np.testing.assert_allclose(batch[i, j], fun(p, *(a[i, j] for a in args)), atol=1e-13)
    for k in range(4):
        np.testing.assert_allclose(
            bp.dh_transforms(p, th, 0.1)[k][1, 2], bp.dh_transforms(p, th[1, 2], 0.1)[k]
        )


def test_armature_adds_to_the_diagonal_only(rng: np.random.Generator) -> None:
    p = random_params(rng, armature=True)
    p0 = bp.LegParams(**{f: getattr(p, f) for f in PFIELDS})
    th, dth = rng.uniform(-3, 3, 3), rng.uniform(-3, 3, 3)
    np.testing.assert_allclose(
        bp.mass_matrix(p, th) - bp.mass_matrix(p0, th), np.diag(p.armature), atol=1e-14
    )
    np.testing.assert_allclose(
        bp.printed_mass_matrix(p, th) - bp.printed_mass_matrix(p0, th),
        np.diag(p.armature),
        atol=1e-14,
    )
    np.testing.assert_array_equal(bp.coriolis_matrix(p, th, dth), bp.coriolis_matrix(p0, th, dth))
    assert bp.kinetic_energy(p, th, dth) - bp.kinetic_energy(p0, th, dth) == pytest.approx(
        0.5 * np.dot(p.armature, dth**2), abs=1e-13
    )


# --------------------------------------------------------------------------- paper properties 1-7


def test_property_1_2_3_mass_matrix_bounds() -> None:
    # M depends on theta2, theta3 only: a dense grid over the torus gives lambda_m, lambda_M.
    t = np.linspace(-np.pi, np.pi, 181)
    t2, t3 = np.meshgrid(t, t)
    grid = np.stack([np.zeros_like(t2), t2, t3], axis=-1)
    rng = np.random.default_rng(7)
    shifted = grid + np.array([rng.uniform(-3, 3), 0, 0])
    np.testing.assert_allclose(
        bp.mass_matrix(REAL, shifted), bp.mass_matrix(REAL, grid), atol=1e-15
    )
    M = bp.mass_matrix(REAL, grid)
    np.testing.assert_array_equal(M, np.swapaxes(M, -1, -2))
    ev = np.linalg.eigvalsh(M)
    lam_m, lam_M = ev[..., 0].min(), ev[..., -1].max()
    assert 0.005 < lam_m <= lam_M < 5.0  # property 1: 0 < lambda_m <= lambda_M < inf
    assert lam_m == pytest.approx(0.00851, rel=1e-3) and lam_M == pytest.approx(3.2166, rel=1e-4)
    # analytic upper bound: lambda_max <= trace at the stretched configuration
    assert lam_M <= np.trace(bp.mass_matrix(REAL, np.zeros(3)))
    x = rng.normal(size=(500, 3))
    th = rng.uniform(-np.pi, np.pi, (500, 3))
    Mx = bp.mass_matrix(REAL, th)
    quad = np.einsum("ni,nij,nj->n", x, Mx, x)
    nx2 = np.sum(x**2, axis=1)
    assert np.all(quad >= lam_m * nx2 * (1 - 1e-6)) and np.all(quad <= lam_M * nx2 * (1 + 1e-6))
    norms = np.linalg.norm(Mx, ord=2, axis=(1, 2))  # property 2 (spectral norm)
    assert np.all(norms >= lam_m) and np.all(norms <= lam_M * (1 + 1e-6))
    Minv = np.linalg.inv(Mx)  # property 3: sigma_m = 1/lambda_M, sigma_M = 1/lambda_m
    qi = np.einsum("ni,nij,nj->n", x, Minv, x)
    assert np.all(qi >= nx2 / lam_M * (1 - 1e-6)) and np.all(qi <= nx2 / lam_m * (1 + 1e-6))
    ev_inv = 1.0 / ev
    assert ev_inv.min() == pytest.approx(1 / lam_M) and ev_inv.max() == pytest.approx(1 / lam_m)


def test_property_4_kinetic_energy_from_finite_difference_velocities(
    rng: np.random.Generator,
) -> None:
    eps = 1e-6
    for _ in range(10):
        p = random_params(rng)
        th, dth = rng.uniform(-3, 3, 3), rng.uniform(-4, 4, 3)
        fp, fm = bp.forward_kinematics(p, th + eps * dth), bp.forward_kinematics(p, th - eps * dth)
        omega = np.cumsum(dth)
        K = 0.0
        for i, name in enumerate(("com1", "com2", "com3")):
            v = (getattr(fp, name) - getattr(fm, name)) / (2 * eps)
            K += 0.5 * (p.m1, p.m2, p.m3)[i] * v @ v + 0.5 * (p.I1, p.I2, p.I3)[i] * omega[i] ** 2
        assert bp.kinetic_energy(p, th, dth) == pytest.approx(K, rel=1e-8)


def test_property_5_christoffel_symmetry(rng: np.random.Generator) -> None:
    p = random_params(rng)
    th, x, y = (rng.uniform(-3, 3, (50, 3)) for _ in range(3))
    cxy = np.einsum("nij,nj->ni", bp.coriolis_matrix(p, th, x), y)
    cyx = np.einsum("nij,nj->ni", bp.coriolis_matrix(p, th, y), x)
    np.testing.assert_allclose(cxy, cyx, rtol=1e-12, atol=1e-12)


def test_property_6_mdot_minus_2c_is_skew(rng: np.random.Generator) -> None:
    for _ in range(20):
        p = random_params(rng, armature=True)
        th, dth = rng.uniform(-3, 3, 3), rng.uniform(-5, 5, 3)
        N = fd_mdot(th, dth, p) - 2 * bp.coriolis_matrix(p, th, dth)
        tol = 1e-10 * np.abs(N).max()  # finite-difference accuracy, relative to |N|
        np.testing.assert_allclose(N + N.T, 0, atol=tol)
        x = rng.normal(size=3)
        assert abs(x @ N @ x) < tol * (x @ x)


def test_property_7_corrected_form(rng: np.random.Generator) -> None:
    """C(q, dq)^T dq = 1/2 d/dq [dq^T M dq] (printed without the trailing dq); Mdot = C + C^T."""
    eps = 1e-6
    for _ in range(20):
        p = random_params(rng)
        th, dth = rng.uniform(-3, 3, 3), rng.uniform(-5, 5, 3)
        grad = np.array(
            [
                (bp.kinetic_energy(p, th + eps * e, dth) - bp.kinetic_energy(p, th - eps * e, dth))
                / (2 * eps)
                for e in np.eye(3)
            ]
        )  # 1/2 d/dq (dq^T M dq) = dK/dq
        C = bp.coriolis_matrix(p, th, dth)
        np.testing.assert_allclose(C.T @ dth, grad, atol=1e-7)
        np.testing.assert_allclose(C + C.T, fd_mdot(th, dth, p), atol=1e-7)


# --------------------------------------------------------------------------- dynamics


@settings(max_examples=60, deadline=None)
@given(
    lengths=st.lists(st.floats(0.05, 2.0), min_size=3, max_size=3),
    com=st.lists(st.floats(0.1, 1.0), min_size=3, max_size=3),
    gyration=st.lists(st.floats(0.05, 0.5), min_size=3, max_size=3),
    masses=st.lists(st.floats(0.05, 50.0), min_size=3, max_size=3),
    th=st.lists(st.floats(-10.0, 10.0), min_size=3, max_size=3),
    dth=st.lists(st.floats(-5.0, 5.0), min_size=3, max_size=3),
)
def test_any_valid_leg_has_spd_mass_matrix_and_consistent_dynamics(
    lengths: list[float],
    com: list[float],
    gyration: list[float],
    masses: list[float],
    th: list[float],
    dth: list[float],
) -> None:
    """Property 1 for every valid leg; forward dynamics inverts inverse dynamics."""
    lc = [f * ln for f, ln in zip(com, lengths, strict=True)]
    inertia = [m * (k * ln) ** 2 for m, k, ln in zip(masses, gyration, lengths, strict=True)]
    p = bp.LegParams(*lengths, *lc, *masses, *inertia)
    lam = np.linalg.eigvalsh(bp.mass_matrix(p, th))
    assert lam[0] > 1e-9 * lam[-1]
    tau = bp.inverse_dynamics(p, th, dth, dth)
    back = bp.inverse_dynamics(p, th, dth, bp.forward_dynamics(p, th, dth, tau))
    np.testing.assert_allclose(back, tau, atol=1e-8 * (1 + np.abs(tau).max()))


@pytest.mark.parametrize("forced", [False, True])
def test_energy_balance_along_forward_dynamics(forced: bool) -> None:
    """E(T) - E(0) = integral of dtheta^T tau dt (= 0 unforced), integrated with DOP853."""
    p = bp.LegParams(**{f: getattr(REAL, f) for f in PFIELDS}, armature=(0.05, 0.05, 0.05))
    amp = np.array([20.0, 10.0, 3.0]) if forced else np.zeros(3)

    def tau(t: float) -> np.ndarray:
        return amp * np.sin(np.array([3.0, 5.0, 7.0]) * t + 0.3)

    def rhs(t: float, s: np.ndarray) -> np.ndarray:
        u = tau(t)
        return np.concatenate([s[3:6], bp.forward_dynamics(p, s[:3], s[3:6], u), [s[3:6] @ u]])

    s0 = np.array([0.4, -0.8, 1.2, 2.0, -3.0, 4.0, 0.0])
    sol = solve_ivp(rhs, (0.0, 1.5), s0, method="DOP853", rtol=1e-11, atol=1e-12)
    assert sol.success
    E = bp.kinetic_energy(p, sol.y[:3].T, sol.y[3:6].T) + bp.potential_energy(p, sol.y[:3].T)
    assert np.ptp(sol.y[1]) > 0.5  # the leg really moves
    np.testing.assert_allclose(E - E[0], sol.y[6], atol=1e-7)


# --------------------------------------------------------------------------- kinematics (eq. 1-4)


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _tx(d: float) -> np.ndarray:
    T = np.eye(4)
    T[0, 3] = d
    return T


@pytest.mark.parametrize("L", [0.167, -0.167])
def test_dh_transforms_match_position_formulas_and_dh_chain(L: float) -> None:
    rng = np.random.default_rng(11)
    for _ in range(20):
        p = random_params(rng)
        th = rng.uniform(-np.pi, np.pi, 3)
        T = bp.dh_transforms(p, th, L)
        fk = bp.forward_kinematics(p, th)
        for Ti, pt in zip(T, (np.zeros(2), fk.knee, fk.ankle, fk.toe), strict=True):
            np.testing.assert_allclose(Ti[:3, 3], [L, *pt], atol=1e-14)
            R = Ti[:3, :3]
            np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
            assert np.linalg.det(R) == pytest.approx(1.0)
            np.testing.assert_allclose(R[:, 2], [1, 0, 0])  # DH z axis = joint axis = base x
            np.testing.assert_array_equal(Ti[3], [0, 0, 0, 1])
        for i, ln in enumerate((p.l1, p.l2, p.l3)):  # BA_i = BA_{i-1} Rz(theta_i) Tx(l_i)
            np.testing.assert_allclose(T[i + 1], T[i] @ _rz(th[i]) @ _tx(ln), atol=1e-14)
            u = (T[i + 1][:3, 3] - T[i][:3, 3]) / ln  # x axis of frame i+1 along link i+1
            np.testing.assert_allclose(T[i + 1][:3, 0], u, atol=1e-13)


# --------------------------------------------------------------------------- helpers & validation


def test_biped_stacks_both_legs_block_diagonally(rng: np.random.Generator) -> None:
    pr, pl = random_params(rng), random_params(rng)
    q, dq = rng.uniform(-3, 3, 6), rng.uniform(-3, 3, 6)
    b = bp.biped(pr, q, dq, pl)
    np.testing.assert_array_equal(b.M[:3, :3], bp.mass_matrix(pr, q[:3]))
    np.testing.assert_array_equal(b.M[3:, 3:], bp.mass_matrix(pl, q[3:]))
    np.testing.assert_array_equal(b.C[3:, 3:], bp.coriolis_matrix(pl, q[3:], dq[3:]))
    np.testing.assert_array_equal(
        b.g, np.concatenate([bp.gravity(pr, q[:3]), bp.gravity(pl, q[3:])])
    )
    assert not b.M[:3, 3:].any() and not b.C[3:, :3].any()
    assert bp.biped(pr, np.zeros((2, 6)), np.zeros(6)).M.shape == (2, 6, 6)
    with pytest.raises(ConfigError, match="shape"):
        bp.biped(pr, np.zeros(3), np.zeros(3))


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("l2", -0.1, "l2"),
        ("m1", float("nan"), "m1"),
        ("lc3", 0.5, "lc3"),
        ("I2", -1.0, "I2"),
        ("g", float("inf"), "g"),
        ("m3", True, "m3"),
        ("armature", (0.1, -0.1, 0.0), "armature"),
        ("armature", (0.1, 0.1), "armature"),
        ("lc2", 0.0, "link 2 has no inertia"),
    ],
)
def test_legparams_validation_names_the_field(field: str, value: Any, match: str) -> None:
    kw = {f: getattr(REAL, f) for f in PFIELDS}
    kw[field] = value
    if field == "lc2":
        kw["I2"] = 0.0
    with pytest.raises(ConfigError, match=match):
        bp.LegParams(**kw)


def test_bad_state_shape_raises_config_error() -> None:
    with pytest.raises(ConfigError, match="theta"):
        bp.mass_matrix(REAL, np.zeros(4))
    with pytest.raises(ConfigError, match="dtheta"):
        bp.coriolis_matrix(REAL, np.zeros(3), np.zeros(2))


# --------------------------------------------------------------------------- Pinocchio


def _hand_model(
    p: bp.LegParams,
    L: float,
    side: str = "right",
    com_off: float = 0.0,
    axis: str = "x",
    toe: str | None = "ankle",
    knee_y: float = 0.0,
    root: bool = False,
) -> SimpleNamespace:
    """A fixed-hip Pinocchio model built without URDF (one leg), with the bm interface.

    Defects for the error tests: ``com_off`` [m] moves the shank COM off its line, ``axis``
    "y" turns the ankle about y, ``toe`` names the joint carrying the toe frame (None: no
    frame), ``knee_y`` [m] bends the thigh, ``root`` puts a joint between universe and hip.
    """
    model = pin.Model()
    parent, place = 0, pin.SE3(np.eye(3), np.array([L, 0.0, 0.0]))
    if root:
        parent = model.addJoint(0, pin.JointModelRX(), pin.SE3.Identity(), "root")
    roles, jids = {}, {}
    for i, kind in enumerate(("hip", "knee", "ankle")):
        jm = pin.JointModelRX() if axis == "x" or i < 2 else pin.JointModelRY()
        name = f"{side}_{kind}"
        jid = jids[kind] = model.addJoint(parent, jm, place, name)
        lc, m, inertia = (getattr(p, f"{k}{i + 1}") for k in ("lc", "m", "I"))
        lever = np.array([0.0, com_off if i == 1 else 0.0, -lc])
        spatial = pin.Inertia(m, lever, np.diag([inertia, inertia, 0.01 * inertia]))
        model.appendBodyToJoint(jid, spatial, pin.SE3.Identity())
        roles[name] = SimpleNamespace(joint=name, index=model.joints[jid].idx_v)
        offset = [0.0, knee_y if i == 0 else 0.0, -(p.l1, p.l2, 0.0)[i]]
        parent, place = jid, pin.SE3(np.eye(3), np.array(offset))
    if toe is not None:
        tip = pin.SE3(np.eye(3), np.array([0.0, 0.0, -p.l3]))
        model.addFrame(pin.Frame(f"{side}_toe", jids[toe], tip, pin.FrameType.OP_FRAME))
    model.armature = np.array([0.0] * root + list(p.armature))
    model.gravity.linear = np.array([0.0, 0.0, -p.g])
    return SimpleNamespace(model=model, roles=roles)


def with_lc2(p: bp.LegParams, lc2: float) -> Any:
    """A duck-typed parameter set with an out-of-range lc2 (bypasses LegParams validation)."""
    return SimpleNamespace(**{f: getattr(p, f) for f in (*PFIELDS, "armature")} | {"lc2": lc2})


def _pin_vs_closed_form(
    bm: Any, params: dict[str, bp.LegParams], rng: np.random.Generator
) -> float:
    model = bm.model
    data = model.createData()
    worst = 0.0
    for _ in range(25):
        q, v, a = (rng.uniform(-np.pi, np.pi, model.nq) for _ in range(3))
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        C = pin.computeCoriolisMatrix(model, data, q, v).copy()
        G = pin.computeGeneralizedGravity(model, data, q).copy()
        tau = pin.rnea(model, data, q, v, a).copy()
        for side, p in params.items():
            ix = [bm.roles[f"{side}_{k}"].index for k in ("hip", "knee", "ankle")]
            th, dth = q[ix], v[ix]
            errs = (
                M[np.ix_(ix, ix)] - bp.mass_matrix(p, th),
                C[np.ix_(ix, ix)] - bp.coriolis_matrix(p, th, dth),
                G[ix] - bp.gravity(p, th),
                tau[ix] - bp.inverse_dynamics(p, th, dth, a[ix]),
            )
            worst = max(worst, *(float(np.abs(e).max()) for e in errs))
    return worst


def test_from_model_on_hand_built_pinocchio_model(rng: np.random.Generator) -> None:
    p = random_params(rng, armature=True)
    bm = _hand_model(p, 0.2)
    got = bp.LegParams.from_model(bm, "right")
    for f in (*PFIELDS, "armature"):
        np.testing.assert_allclose(getattr(got, f), getattr(p, f), rtol=1e-12, err_msg=f)
    assert _pin_vs_closed_form(bm, {"right": got}, rng) < 1e-10


def test_from_model_rejects_non_planar_chains(rng: np.random.Generator) -> None:
    p = random_params(rng)
    with pytest.raises(ModelError, match=r"shank: COM lies 1\.0+e-06 m off the link line"):
        bp.LegParams.from_model(_hand_model(p, 0.2, com_off=1e-6), "right")
    with pytest.raises(ModelError, match="right_ankle: joint axis"):
        bp.LegParams.from_model(_hand_model(p, 0.2, axis="y"), "right")
    with pytest.raises(ModelError, match="missing"):
        bp.LegParams.from_model(_hand_model(p, 0.2), "left")
    with pytest.raises(ConfigError, match="side"):
        bp.LegParams.from_model(_hand_model(p, 0.2), "middle")
    with pytest.raises(ModelError, match=r"right_toe.* is not attached to right_ankle"):
        bp.LegParams.from_model(_hand_model(p, 0.2, toe="knee"), "right")
    with pytest.raises(ModelError, match=r"right thigh: link line deviates 1\.000e-05 m"):
        bp.LegParams.from_model(_hand_model(p, 0.2, knee_y=1e-5), "right")
    with pytest.raises(ModelError, match="right_hip: the closed form needs the hip fixed"):
        bp.LegParams.from_model(_hand_model(p, 0.2, root=True), "right")
    with pytest.raises(ModelError, match=r"right leg of the model: LegParams\.lc2"):
        bp.LegParams.from_model(_hand_model(with_lc2(p, -0.01), 0.2), "right")
    bm = _hand_model(p, 0.2)
    bm.model.gravity.linear = np.array([0.0, 1.0, -9.81])
    with pytest.raises(ModelError, match="gravity"):
        bp.LegParams.from_model(bm, "right")
    # within tolerance is accepted; without a toe frame l3 = 2 lc3
    bp.LegParams.from_model(_hand_model(p, 0.2, com_off=1e-11), "right")
    assert bp.LegParams.from_model(_hand_model(p, 0.2, toe=None), "right").l3 == pytest.approx(
        2 * p.lc3, rel=1e-12
    )


def test_closed_form_matches_pinocchio_on_shipped_model(biped: Any) -> None:
    params = {s: bp.LegParams.from_model(biped, s) for s in ("right", "left")}
    # the shipped URDF: Winter 2009 anthropometry, 75 kg / 1.75 m subject
    assert params["right"].l1 == pytest.approx(0.245 * 1.75)
    assert params["right"].m1 == pytest.approx(7.5)
    # foot: ankle -> metatarsal head (Winter 2009 Fig. 4.1 foot length 0.152 H and ankle height
    # 0.039 H; metatarsal head 0.701 - 0.244 of the foot length ahead of the ankle, Table A.1)
    assert params["right"].l3 == pytest.approx(np.hypot(0.457 * 0.152, 0.039) * 1.75)
    assert params["right"].lc3 == pytest.approx(0.5 * params["right"].l3)
    assert params["right"] == params["left"]
    assert _pin_vs_closed_form(biped, params, np.random.default_rng(3)) < 1e-10


def test_biped_helper_matches_pinocchio_on_shipped_model(biped: Any) -> None:
    model, data = biped.model, biped.model.createData()
    order = [
        biped.roles[f"{s}_{k}"].index for s in ("right", "left") for k in ("hip", "knee", "ankle")
    ]
    pr, pl = (bp.LegParams.from_model(biped, s) for s in ("right", "left"))
    rng = np.random.default_rng(5)
    q, v = rng.uniform(-3, 3, 6), rng.uniform(-3, 3, 6)
    b = bp.biped(pr, q[order], v[order], pl)
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    np.testing.assert_allclose(b.M, M[np.ix_(order, order)], atol=1e-10)
    C = pin.computeCoriolisMatrix(model, data, q, v)
    np.testing.assert_allclose(b.C, C[np.ix_(order, order)], atol=1e-10)
    np.testing.assert_allclose(
        b.g, pin.computeGeneralizedGravity(model, data, q)[order], atol=1e-10
    )


def test_dh_transforms_match_pinocchio_placements(biped: Any) -> None:
    model, data = biped.model, biped.model.createData()
    rng = np.random.default_rng(9)
    R0 = bp.dh_transforms(bp.LegParams.from_model(biped, "right"), np.zeros(3), 0.0)[0][:3, :3]
    for _ in range(10):
        q = rng.uniform(-np.pi, np.pi, model.nq)
        pin.framesForwardKinematics(model, data, q)
        for side in ("right", "left"):
            p = bp.LegParams.from_model(biped, side)
            names = [biped.roles[f"{side}_{k}"].joint for k in ("hip", "knee", "ankle")]
            jids = [model.getJointId(n) for n in names]
            th = q[[biped.roles[f"{side}_{k}"].index for k in ("hip", "knee", "ankle")]]
            L = float(data.oMi[jids[0]].translation[0])
            assert (L > 0) == (side == "right") and abs(L) == pytest.approx(0.0955 * 1.75)
            T = bp.dh_transforms(p, th, L)
            toe = data.oMf[model.getFrameId(f"{side}_mtp")]
            for i, oM in enumerate([data.oMi[j] for j in jids] + [toe]):
                np.testing.assert_allclose(T[i][:3, 3], oM.translation, atol=1e-12)
            for i in range(1, 4):  # frame i rotates with link i: BA_i.R = R_link_i R0
                np.testing.assert_allclose(
                    T[i][:3, :3], data.oMi[jids[i - 1]].rotation @ R0, atol=1e-12
                )
