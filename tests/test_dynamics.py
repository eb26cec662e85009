"""Pinocchio dynamics checked against independent mechanics: finite differences of the
energies, RNEA columns, the Christoffel identities and the paper's properties."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import biped_pin
from biped_pin import dynamics


def _state(bm: biped_pin.BipedModel, rng: np.random.Generator):
    return rng.uniform(-1.2, 1.2, bm.nq), rng.uniform(-3, 3, bm.nq), rng.uniform(-9, 9, bm.nq)


@pytest.fixture(params=["biped", "bolt", "talos", "human"])
def any_model(request, biped):
    return biped if request.param == "biped" else biped_pin.load_robot(request.param)


def test_mass_matrix_equals_rnea_columns(any_model, rng) -> None:
    bm = any_model
    for _ in range(5):
        q, _, _ = _state(bm, rng)
        g = dynamics.gravity(bm, q)
        cols = [dynamics.inverse_dynamics(bm, q, np.zeros(bm.nq), e) - g for e in np.eye(bm.nq)]
        M = dynamics.mass_matrix(bm, q)
        np.testing.assert_allclose(M, np.array(cols).T, atol=1e-12)
        np.testing.assert_allclose(M, M.T, atol=0)
        assert np.linalg.eigvalsh(M)[0] > 0


def test_gravity_is_gradient_of_potential(any_model, rng) -> None:
    bm, h = any_model, 1e-6
    q, _, _ = _state(bm, rng)
    grad = [
        (dynamics.potential_energy(bm, q + h * e) - dynamics.potential_energy(bm, q - h * e))
        / (2 * h)
        for e in np.eye(bm.nq)
    ]
    np.testing.assert_allclose(dynamics.gravity(bm, q), grad, atol=1e-7)


def test_christoffel_coriolis_properties(any_model, rng) -> None:
    bm = any_model
    for _ in range(5):
        q, v, _ = _state(bm, rng)
        C = dynamics.coriolis_matrix(bm, q, v)
        # C(q, qd) qd is the velocity-product torque of RNEA.
        np.testing.assert_allclose(
            C @ v, dynamics.nonlinear_effects(bm, q, v) - dynamics.gravity(bm, q), atol=1e-10
        )
        # Property 6: Mdot - 2C skew-symmetric, Mdot by central differences.
        N = dynamics.mass_matrix_derivative(bm, q, v) - 2 * C
        np.testing.assert_allclose(N + N.T, 0, atol=1e-7)
        # Property 5: C(q, x) y = C(q, y) x.
        x, y = rng.normal(size=bm.nq), rng.normal(size=bm.nq)
        np.testing.assert_allclose(
            dynamics.coriolis_matrix(bm, q, x) @ y,
            dynamics.coriolis_matrix(bm, q, y) @ x,
            atol=1e-10,
        )


def test_kinetic_energy_includes_armature(any_model, rng) -> None:
    bm = any_model
    q, v, _ = _state(bm, rng)
    bare = bm.model.copy()
    bare.armature[:] = 0.0
    rigid = pin.computeKineticEnergy(bare, bare.createData(), q, v)
    expected = rigid + 0.5 * float(bm.armature @ v**2)
    assert dynamics.kinetic_energy(bm, q, v) == pytest.approx(expected, rel=1e-12)


def test_forward_dynamics_inverts_inverse_dynamics(any_model, rng) -> None:
    bm = any_model
    q, v, a = _state(bm, rng)
    tau = dynamics.inverse_dynamics(bm, q, v, a)
    np.testing.assert_allclose(dynamics.forward_dynamics(bm, q, v, tau), a, atol=1e-9)
    M = dynamics.mass_matrix(bm, q)
    np.testing.assert_allclose(tau, M @ a + dynamics.nonlinear_effects(bm, q, v), atol=1e-10)


def test_energy_balance_along_forced_motion(biped, rng) -> None:
    """dE/dt = qd^T tau: integrate with a torque and compare the energy change to the work."""
    bm, dt, n = biped, 1e-4, 2000
    q, v = rng.uniform(-0.5, 0.5, 6), rng.uniform(-1, 1, 6)
    amp = rng.uniform(-5, 5, 6)

    def f(t, q, v):
        tau = amp * np.sin(7 * t)
        return v, dynamics.forward_dynamics(bm, q, v, tau), float(v @ tau)

    e0, work = dynamics.total_energy(bm, q, v), 0.0
    for i in range(n):
        t = i * dt
        k1 = f(t, q, v)
        k2 = f(t + dt / 2, q + dt / 2 * k1[0], v + dt / 2 * k1[1])
        k3 = f(t + dt / 2, q + dt / 2 * k2[0], v + dt / 2 * k2[1])
        k4 = f(t + dt, q + dt * k3[0], v + dt * k3[1])
        q = q + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        v = v + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        work += dt / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
    assert dynamics.total_energy(bm, q, v) - e0 == pytest.approx(work, abs=1e-8)


def test_bad_shapes_and_nan_are_rejected(biped) -> None:
    with pytest.raises(biped_pin.BipedError, match=r"shape \(6,\)"):
        dynamics.mass_matrix(biped, np.zeros(5))
    with pytest.raises(biped_pin.BipedError, match="finite"):
        dynamics.gravity(biped, [0, 0, np.nan, 0, 0, 0])
