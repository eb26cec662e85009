"""Closed-loop simulation against mechanics: RK4's order, energy conservation, agreement of
integrators and of the closed-form and Pinocchio dynamics, the paper's Lyapunov argument."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import fsolve

import biped_pin
from biped_pin import dynamics
from biped_pin.control.laws import PD, ComputedTorque, PDGravity
from biped_pin.control.lyapunov import lyapunov_certificate
from biped_pin.dynamics import paper
from biped_pin.gait.normative import gait_reference
from biped_pin.sim.closed_loop import simulate
from conftest import GEARED


def _zero(t, q, v, qd, vd, ad):
    return np.zeros_like(q)


@pytest.fixture(scope="module")
def gait(biped):
    return gait_reference(biped, cycles=1, transition_time=0.5)


def test_rk4_is_fourth_order_on_a_passive_swing(biped) -> None:
    q0 = biped.q_rest + np.array([0.4, -0.3, 0.2, -0.3, 0.5, -0.2])
    kw = dict(duration=1.0, q0=q0, v0=np.zeros(6), check_step=False, kernel="pinocchio")
    exact = simulate(
        biped, q0, _zero, dt=1e-3, integrator="dop853", rtol=1e-13, atol=1e-13, **kw
    ).q[-1]
    errs = [
        np.abs(simulate(biped, q0, _zero, dt=dt, **kw).q[-1] - exact).max()
        for dt in (8e-3, 4e-3, 2e-3)
    ]
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    assert all(13.0 < r < 19.0 for r in ratios), (errs, ratios)


def test_passive_energy_drift_is_tiny(biped) -> None:
    q0 = biped.q_rest + np.array([0.6, -0.8, 0.3, -0.4, 0.2, -0.5])
    r = simulate(biped, q0, _zero, duration=5.0, dt=1e-3, q0=q0, v0=np.zeros(6), kernel="pinocchio")
    energy = r.kinetic + r.potential
    swing = np.ptp(r.kinetic)
    assert swing > 1.0  # it really swings (J)
    assert np.abs(energy - energy[0]).max() < 1e-8 * swing


def test_rk4_and_rk45_agree_on_gait_tracking(biped, gait) -> None:
    ctrl = PDGravity(1600.0, 80.0)
    a = simulate(biped, gait, ctrl, kernel="pinocchio")
    b = simulate(biped, gait, ctrl, integrator="rk45", rtol=1e-10, atol=1e-12)
    # RK4's own error: the fastest pole (the foot, -Kv / (I_foot + armature) ~ -1370 1/s) at
    # dt = 1 ms, |lambda dt| ~ 1.4
    assert np.abs(a.q - b.q).max() < 2e-7
    c = simulate(biped, gait, ctrl, integrator="dop853", rtol=1e-10, atol=1e-12)
    assert np.abs(a.q - c.q).max() < 2e-7


def _paper_rk4(bm, ref, kp, kv, dt, n, q, v):
    """An independent RK4 of the paper's closed form (both legs, numpy only)."""
    legs = {
        s: (list(bm.side_indices(s)), paper.LegParams.from_model(bm, s)) for s in ("right", "left")
    }

    def acc(t, q, v):
        qd, vd, _ = ref(t)
        a = np.zeros_like(q)
        for idx, p in legs.values():
            tau = kp * (qd[idx] - q[idx]) + kv * (vd[idx] - v[idx]) + paper.gravity(p, q[idx])
            a[idx] = paper.forward_dynamics(p, q[idx], v[idx], tau)
        return a

    for k in range(n):
        t = k * dt
        a1 = acc(t, q, v)
        a2 = acc(t + dt / 2, q + dt / 2 * v, v + dt / 2 * a1)
        v2 = v + dt / 2 * a1
        a3 = acc(t + dt / 2, q + dt / 2 * v2, v + dt / 2 * a2)
        v3 = v + dt / 2 * a2
        a4 = acc(t + dt, q + dt * v3, v + dt * a3)
        v4 = v + dt * a3
        q = q + dt / 6 * (v + 2 * v2 + 2 * v3 + v4)
        v = v + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
    return q, v


def test_closed_form_and_pinocchio_trajectories_agree(biped, gait) -> None:
    n, dt = 600, 1e-3
    r = simulate(biped, gait, PDGravity(1600.0, 80.0), duration=n * dt, dt=dt, kernel="pinocchio")
    q, v = _paper_rk4(biped, gait, 1600.0, 80.0, dt, n, r.q[0].copy(), r.v[0].copy())
    assert np.abs(q - r.q[-1]).max() < 1e-10
    assert np.abs(v - r.v[-1]).max() < 1e-9


def test_lyapunov_certificate_on_a_set_point(biped) -> None:
    """Eq. 29-33: V non-increasing, dV/dt = -v'Kv v, error -> 0 (LaSalle)."""
    target = biped.q_rest + np.array([0.3, -0.5, 0.2, -0.2, 0.1, 0.25])
    r = simulate(biped, target, PDGravity(400.0, 40.0), duration=6.0, q0=biped.q_rest)
    cert = lyapunov_certificate(r)
    assert cert.set_point and cert.nonincreasing and cert.converged and cert.certified
    assert cert.identity_error < 1e-9 * cert.V0
    assert cert.V_end < 1e-6 * cert.V0
    # The recorded dV/dt is the derivative of the recorded V: a central difference of V
    # matches it with the O(dt^2) error of the difference (ratio ~4 when dt halves).
    assert cert.derivative_error < 0.05
    fine = [
        lyapunov_certificate(
            simulate(biped, target, PDGravity(400.0, 40.0), duration=0.3, q0=biped.q_rest, dt=dt)
        ).derivative_error
        for dt in (2.5e-4, 1.25e-4)
    ]
    assert 3.0 < fine[0] / fine[1] < 5.0


def test_lyapunov_fails_without_gravity_compensation(biped) -> None:
    target = biped.q_rest + 0.3
    r = simulate(biped, target, PD(400.0, 40.0), duration=3.0, q0=biped.q_rest)
    cert = lyapunov_certificate(r)
    assert not cert.converged and not cert.certified


def test_pd_without_gravity_sags_to_the_static_equilibrium(biped) -> None:
    """PD alone settles where Kp (q_des - q) = g(q); solved independently by fsolve."""
    kp = 400.0
    target = biped.q_rest + np.array([0.3, -0.4, 0.1, 0.2, -0.2, 0.0])
    r = simulate(biped, target, PD(kp, 60.0), duration=8.0, q0=target)
    q_ss = fsolve(lambda q: kp * (target - q) - dynamics.gravity(biped, q), target, xtol=1e-13)
    sag = np.degrees(np.abs(q_ss - target)).max()
    assert sag > 1.0  # a visible sag [deg]
    np.testing.assert_allclose(r.q[-1], q_ss, atol=1e-7)


def test_default_run_tracks_the_gait(biped) -> None:
    ref = gait_reference(biped)
    r = simulate(biped, ref, PDGravity(1600.0, 80.0))
    for row in r.summary().joints:
        assert row.rms_error_deg < 1.0, row
        assert row.peak_error_deg < 2.5, row
    assert r.duration == pytest.approx(ref.duration)


def test_computed_torque_tracks_exactly_from_the_reference(biped, gait) -> None:
    r = simulate(biped, gait, ComputedTorque(400.0, 40.0), kernel="pinocchio")
    assert np.abs(r.error).max() < 1e-8  # only RK4 truncation of the reference is left


def test_zero_order_hold_holds_the_torque(biped, gait) -> None:
    ctrl = PDGravity(400.0, 20.0)
    r = simulate(
        biped, gait, ctrl, control="zoh", control_period=5e-3, duration=0.5, kernel="pinocchio"
    )
    blocks = r.tau[:-1].reshape(-1, 5, 6)
    assert np.abs(blocks - blocks[:, :1]).max() == 0.0
    cont = simulate(biped, gait, ctrl, duration=0.5, kernel="pinocchio")
    fine = simulate(
        biped, gait, ctrl, control="zoh", control_period=1e-3, duration=0.5, kernel="pinocchio"
    )
    err = lambda x: np.abs(x.q - cont.q).max()  # noqa: E731
    assert err(fine) < err(r)  # a slower controller departs further from the continuous loop


def test_zoh_period_check_predicts_the_sampled_stability_limit(biped, gait) -> None:
    ctrl = PDGravity(1600.0, 80.0)
    with pytest.raises(biped_pin.errors.StepSizeError) as info:
        simulate(biped, gait, ctrl, control="zoh", control_period=4e-3, duration=1.0)
    t_max = float(str(info.value).split("largest stable period is about ")[1].split(" s")[0])
    assert 1e-3 < t_max < 4e-3
    dt = 1e-4
    below, above = int(0.9 * t_max / dt) * dt, (int(1.1 * t_max / dt) + 1) * dt
    kw = dict(control="zoh", dt=dt, duration=1.0, kernel="pinocchio", check_step=False)
    ok = simulate(biped, gait, ctrl, control_period=below, **kw)
    assert np.abs(ok.error).max() < 0.1
    with pytest.raises(biped_pin.errors.DivergenceError):
        simulate(biped, gait, ctrl, control_period=above, **kw)


def test_saturation_clips_and_counts(biped, gait) -> None:
    r = simulate(biped, gait, PDGravity(1600.0, 80.0), saturate=True, kernel="pinocchio")
    assert sum(r.info.saturation_counts) == 0
    low = biped_pin.load_model(actuator=GEARED)
    low.model.effortLimit[:] = 20.0
    r = simulate(low, gait, PDGravity(1600.0, 80.0), saturate=True, kernel="pinocchio")
    assert np.abs(r.tau).max() <= 20.0 + 1e-12
    assert r.info.saturation_counts[low.index("right_hip")] > 0


def test_divergence_keeps_the_partial_result(biped) -> None:
    def wild(t, q, v, qd, vd, ad):  # holds the pose, then feeds velocity back positively
        return dynamics.gravity(biped, q) + (t > 0.2) * (1e3 * v + 1.0)

    with pytest.raises(biped_pin.errors.DivergenceError) as info:
        simulate(biped, biped.q_rest, wild, duration=2.0, check_step=False)
    err = info.value
    assert err.partial is not None and err.partial.info.status == "diverged"
    assert 0.0 < err.partial.t[-1] < 2.0
    assert err.joint in biped.joint_names and "t = " in str(err)


def test_step_size_check_gives_the_stable_limit(biped, gait) -> None:
    ctrl = PDGravity(1600.0, 400.0)
    with pytest.raises(biped_pin.errors.StepSizeError) as info:
        simulate(biped, gait, ctrl, dt=2e-3, duration=0.1)
    msg = str(info.value)
    dt_max = float(msg.split("largest stable step is ")[1].split(" s")[0])
    assert "armature" not in msg  # the hint never changes the plant (tests/test_stability.py)
    with pytest.warns(biped_pin.control.stability.AccuracyWarning):  # stable, at the edge
        simulate(biped, gait, ctrl, dt=0.95 * dt_max, duration=0.1)
    with pytest.raises(biped_pin.errors.StepSizeError):
        simulate(biped, gait, ctrl, dt=1.1 * dt_max, duration=0.1)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"dt": 0.0}, "dt = 0.0 must be finite and > 0"),
        ({"dt": -1e-3}, "dt = -0.001"),
        ({"duration": 0.0}, "duration = 0.0"),
        ({"duration": float("nan")}, "duration = nan"),
        ({"integrator": "euler"}, "integrator = 'euler' is unknown; choose one of"),
        ({"control": "pwm"}, "control = 'pwm' is unknown"),
        ({"kernel": "gpu"}, "kernel = 'gpu' is unknown"),
        ({"q0": [0.0] * 5}, "q0 must be 6 finite numbers"),
        ({"v0": [np.nan] * 6}, "v0 must be 6 finite numbers"),
        ({"control": "zoh", "control_period": 1.5e-3}, "whole multiple of dt"),
        ({"record_every": 0}, "record_every = 0"),
    ],
)
def test_bad_simulation_arguments(biped, gait, kwargs, match) -> None:
    args = {"duration": 0.1, **kwargs}
    with pytest.raises(biped_pin.BipedError, match=match):
        simulate(biped, gait, PDGravity(100.0, 10.0), **args)


@pytest.mark.parametrize(
    ("kp", "match"),
    [
        (-1.0, "positive definite"),
        ([1.0, 2.0], r"shape \(2,\)"),
        (np.diag([1.0, 1, 1, 1, 1, -1]), "positive definite"),
        (np.triu(np.ones((6, 6))), "symmetric"),
        ("high", "not numeric"),
        ({"right_hip": 1.0}, "missing joints"),
    ],
)
def test_bad_gains(biped, kp, match) -> None:
    with pytest.raises(biped_pin.errors.ConfigError, match=match):
        PDGravity(kp, 10.0).bind(biped)


def test_diagonal_gains_are_their_matrix_and_eigenvalues(biped) -> None:
    """A per-joint gain is diag(k), positive definite iff every k > 0: a diagonal matrix's
    eigenvalues are its entries, which the refusal names (smallest first, sorted)."""
    from biped_pin.control.laws import as_gain_matrix

    rng = np.random.default_rng(16)
    for _ in range(60):
        k = rng.uniform(-1e3, 1e4, 6) * 10.0 ** rng.integers(-3, 4, 6)  # ~40 % refused
        if np.all(k > 0):
            np.testing.assert_array_equal(as_gain_matrix(k, biped, "kp"), np.diag(k))
            continue
        with pytest.raises(biped_pin.errors.ConfigError) as info:
            as_gain_matrix(k, biped, "kp")
        low = np.sort(k)
        assert f"smallest eigenvalue is {low[0]:g} " in str(info.value)
        assert str([float(f"{e:.6g}") for e in low]) in str(info.value)
    np.testing.assert_array_equal(as_gain_matrix(1600, biped, "kp"), 1600.0 * np.eye(6))


def test_gains_by_role_equal_vector_gains(biped, gait) -> None:
    roles = {r: 100.0 + 10 * i for i, r in enumerate(biped.roles)}
    vec = np.zeros(6)
    for r, k in roles.items():
        vec[biped.index(r)] = k
    a = simulate(biped, gait, PDGravity(roles, 20.0), duration=0.2, kernel="pinocchio")
    b = simulate(biped, gait, PDGravity(vec, 20.0), duration=0.2, kernel="pinocchio")
    np.testing.assert_array_equal(a.q, b.q)


def test_rk4_stability_limits_are_the_known_ones() -> None:
    """RK4's region meets the real axis at -2.7853 and the imaginary axis at 2 sqrt(2)."""
    from scipy.optimize import brentq

    from biped_pin.control.stability import rk4_max_stable_step

    real = brentq(lambda x: abs(1 - x + x**2 / 2 - x**3 / 6 + x**4 / 24) - 1, 2.0, 3.0)
    assert rk4_max_stable_step([-1.0]) == pytest.approx(real, abs=1e-9)
    assert rk4_max_stable_step([-500.0, -3.0 + 1j]) == pytest.approx(real / 500.0, rel=1e-9)
    assert rk4_max_stable_step([2j]) == pytest.approx(np.sqrt(2.0), rel=1e-9)
    assert rk4_max_stable_step([0.5 + 2j]) == pytest.approx(np.sqrt(2.0), rel=1e-9)
    assert rk4_max_stable_step([]) == float("inf")
    # a reference at rest repeats every eigenvalue at each of the check's 12 times
    rest = np.tile([-500.0, -3.0 + 1j, -3.0 - 1j], (12, 4))
    assert rk4_max_stable_step(rest) == pytest.approx(real / 500.0, rel=1e-9)


def test_zoh_with_the_step_as_period_holds_the_torque_over_the_step(biped, gait) -> None:
    """ZOH at control_period = dt is a digital controller at the step rate, not the
    continuous loop: the torque is computed once per step, both kernels agree."""
    ctrl = PDGravity(1600.0, 80.0)
    kw = dict(duration=0.5, dt=1e-3)
    cont = simulate(biped, gait, ctrl, kernel="pinocchio", **kw)
    zoh = simulate(biped, gait, ctrl, control="zoh", control_period=1e-3, kernel="pinocchio", **kw)
    assert np.abs(zoh.q - cont.q).max() > 1e-7
    assert zoh.info.control_period == pytest.approx(1e-3)
    fast = simulate(biped, gait, ctrl, control="zoh", control_period=1e-3, **kw)
    assert fast.info.kernel == "compiled"
    np.testing.assert_allclose(fast.q, zoh.q, atol=1e-9)
    np.testing.assert_allclose(fast.tau, zoh.tau, atol=1e-7)
