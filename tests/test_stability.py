"""The RK4 step check suggests a stable and accurate dt, never a change of the model; the
default run (human model, no actuator, bandwidth gains) runs at dt = 1 ms, accurately."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

import biped_pin
from biped_pin.config import RunConfig
from biped_pin.control.laws import PD, ComputedTorque, PDGravity
from biped_pin.control.stability import TORQUE_RTOL, AccuracyWarning, check_rk4_step
from biped_pin.errors import StepSizeError
from biped_pin.gait.normative import gait_reference
from biped_pin.run import prepare
from biped_pin.sim.closed_loop import simulate

DUR = 0.7  # [s] of the short runs: the 0.4 s transition and the start of the gait


def _torque_error(bm, ref, ctrl, dt, **kw) -> float:
    """Worst joint's max |tau_rk4 - tau_rk45| / its peak |tau| over the run (RK45 at rtol
    1e-10 recorded on the same grid: the independent truth)."""
    fast = simulate(bm, ref, ctrl, dt=dt, check_step=False, **kw)
    truth = simulate(bm, ref, ctrl, dt=dt, integrator="rk45", rtol=1e-10, atol=1e-12, **kw)
    err = np.abs(fast.tau - truth.tau).max(axis=0)
    return float((err / np.maximum(np.abs(truth.tau).max(axis=0), 0.1)).max())


@pytest.fixture(scope="module")
def short(human):
    return gait_reference(human, cycles=1, period=1.1, transition_time=0.4)


def test_refused_step_suggests_a_stable_accurate_dt_not_armature(human, short) -> None:
    """The paper's Kv = 80 on the human foot (I = 0.010 kg m^2): the pole near -Kv/I makes
    dt = 1 ms unstable; the hint names a step whose true torque error is within tolerance."""
    ctrl = PDGravity(1600.0, 80.0)
    with pytest.raises(StepSizeError) as info:
        simulate(human, short, ctrl, dt=1e-3, duration=DUR)
    text = str(info.value)
    assert "armature" not in text and "outside RK4's stability region" in text
    suggested = float(re.search(r"use dt <= ([0-9.e-]+) s", text).group(1))
    dt_max = float(re.search(r"largest stable step is ([0-9.e-]+) s", text).group(1))
    assert suggested <= dt_max
    assert _torque_error(human, short, ctrl, suggested, duration=DUR) <= TORQUE_RTOL
    with warnings.catch_warnings():
        warnings.simplefilter("error", AccuracyWarning)
        simulate(human, short, ctrl, dt=suggested, duration=DUR)  # accepted, no warning


def test_stable_but_inaccurate_step_warns_and_is_really_inaccurate(human, short) -> None:
    ctrl = PDGravity(1600.0, 80.0)
    end = short.duration  # the whole run: the gait's peak accelerations
    check = check_rk4_step(human, ctrl, ctrl.bind(human), short, 1e-3, end, raise_error=False)
    dt = 0.97 * check.dt_max  # stable, at the edge of RK4's region
    with pytest.warns(AccuracyWarning, match=r"estimated torque error is .* use dt <="):
        simulate(human, short, ctrl, dt=dt)
    assert _torque_error(human, short, ctrl, dt) > TORQUE_RTOL


def test_torque_error_estimate_tracks_the_true_error(human, short) -> None:
    ctrl = PDGravity(1600.0, 80.0)
    law = ctrl.bind(human)
    dt_max = check_rk4_step(human, ctrl, law, short, 1e-4, DUR).dt_max
    for frac in (0.9, 0.97):
        est = check_rk4_step(human, ctrl, law, short, frac * dt_max, DUR,
                             raise_error=False).torque_error  # fmt: skip
        true = _torque_error(human, short, ctrl, frac * dt_max, duration=DUR)
        assert true / 3.0 <= est <= 3.0 * true, (frac, est, true)


@pytest.mark.parametrize("model", [{}, {"robot": "human"}], ids=["biped", "human-preset"])
def test_default_run_needs_no_armature_at_1_ms(model: dict[str, str]) -> None:
    """Bandwidth gains on a human model (the shipped biped, or the ``human`` preset: armature
    0, issue 12): the fastest pole -16 w (biped) or -13 w (preset, coupled legs), RK4 at 1 ms
    stable with a margin > 3, no warning, torques within 1e-4 of RK45."""
    cfg = RunConfig().with_overrides(model=model, gait={"cycles": 1})
    run = prepare(cfg)
    assert not run.model.armature.any()
    law = run.controller.bind(run.model)
    check = check_rk4_step(run.model, run.controller, law, run.reference, 1e-3, 3.3)
    assert check.dt_max > 3e-3
    with warnings.catch_warnings():
        warnings.simplefilter("error", AccuracyWarning)
        drop = ("dt", "duration", "integrator", "rtol", "atol")
        opts = {k: v for k, v in run.options.items() if k not in drop}
        err = _torque_error(run.model, run.reference, run.controller, 1e-3, **opts)
    assert err < 1e-4


def test_fastest_pole_of_bandwidth_gains_is_the_same_for_every_subject() -> None:
    """M scales by m h^2 and so do the gains: M^-1 Kp, M^-1 Kv do not change with the subject."""
    poles = []
    for sub in ({}, {"subject": {"mass": 50.0, "height": 1.55}}):
        run = prepare(RunConfig().with_overrides(gait={"cycles": 1}, **sub))
        law = run.controller.bind(run.model)
        poles.append(
            check_rk4_step(run.model, run.controller, law, run.reference, 1e-3, 3.3).fastest
        )
    assert abs(poles[0] - poles[1]) <= 1e-6 * abs(poles[0])
    # closed-loop natural frequency w = 50 rad/s per joint: the coupled fastest pole ~ 16 w
    assert 10 * 50.0 < abs(poles[0]) < 20 * 50.0


def test_bandwidth_gains_are_inertia_times_w_squared(human) -> None:
    """Each joint alone: I s^2 + Kv s + Kp with I = M_ii at rest has a double root at -w."""
    from biped_pin import dynamics
    from biped_pin.config import bandwidth_gains

    kp, kv = bandwidth_gains(human, 40.0, 1.0)
    M = dynamics.mass_matrix(human, human.q_rest)
    for role, r in human.roles.items():
        roots = np.roots([M[r.index, r.index], kv[role], kp[role]])
        np.testing.assert_allclose(roots, [-40.0, -40.0], rtol=1e-6)
    geared = biped_pin.load_model(actuator=biped_pin.model.actuator.Actuator(100.0, 5e-6))
    kp_g, _ = bandwidth_gains(geared, 40.0, 1.0)
    assert kp_g["right_ankle"] - kp["right_ankle"] == pytest.approx(0.05 * 40.0**2)


def _planar_prep(bm, ref, bound, lim):
    """The planar kernel's inputs for a run of ``bm`` (the compiled path's own)."""
    from biped_pin.sim import _compiled_path
    from biped_pin.sim._job import Job, Progress

    q0, v0, _ = ref(0.0)
    job = Job(bm, ref, bound, lim, q0, v0, 1e-3, 100, 0, 1, 1e3, "rk4", "continuous",
              Progress(False, 0.1))  # fmt: skip
    prep, reason = _compiled_path.prepare_planar(job)
    assert prep is not None, reason
    return prep


_GAINS = np.random.default_rng(5).normal(size=(6, 6))
_FULL = (1500.0 * np.eye(6) + 20.0 * (_GAINS + _GAINS.T), 70.0 * np.eye(6) + _GAINS @ _GAINS.T)


@pytest.mark.parametrize(
    "ctrl, saturate",
    [(PDGravity(1600.0, 80.0), False), (PD(900.0, 60.0), False),
     (ComputedTorque(400.0, 40.0), False), (PDGravity(*_FULL), False),
     (PDGravity(1600.0, 80.0), True), (ComputedTorque(900.0, 60.0), True)],
    ids=["pd-g", "pd", "ct", "pd-g-full-gains", "pd-g-sat", "ct-sat"],
)  # fmt: skip
def test_compiled_step_doubling_equals_the_pinocchio_one(biped, short, ctrl, saturate) -> None:
    """The step check's RK4 windows in the planar kernel (``_compiled_path.windows``) = the
    Python/Pinocchio reference (``pinocchio_windows``), step by step, for every law, full gain
    matrices and torque limits; and so the estimate of ``rk4_torque_error`` (defined once)."""
    from functools import partial

    from biped_pin.control.laws import bind_controller
    from biped_pin.control.stability import pinocchio_windows, rk4_torque_error
    from biped_pin.sim import _compiled_path

    bound = bind_controller(ctrl, biped)
    lim = biped.effort_limit * 0.05 if saturate else None  # some joints saturate
    prep = _planar_prep(biped, short, bound, lim)
    fast = _compiled_path.window_integrator(prep)  # what simulate's check calls
    slow = pinocchio_windows(biped, bound, short, lim)
    rng = np.random.default_rng(11)
    qd, vd, _ = short(0.55)
    q, v = qd + 0.05 * rng.normal(size=6), vd + 0.5 * rng.normal(size=6)
    for integrate in (fast, partial(_compiled_path.windows, prep)):
        for h, steps, every in ((1e-3, 40, 1), (5e-4, 80, 2), (2.5e-4, 24, 24)):
            tau_f, (q_f, v_f) = integrate(0.55, q, v, h, steps, every)
            tau_s, (q_s, v_s) = slow(0.55, q, v, h, steps, every)
            assert tau_f.shape == tau_s.shape == (steps // every + 1, 6)
            assert np.max(np.abs(tau_f - tau_s)) <= 1e-9 * np.max(np.abs(tau_s))
            assert np.max(np.abs(q_f - q_s)) <= 1e-11 and np.max(np.abs(v_f - v_s)) <= 1e-9
    if saturate:
        assert np.any(np.isclose(np.abs(tau_s), lim))  # the limits were really active
    dt_max = min(check_rk4_step(biped, ctrl, bound, short, 1e-4, DUR, saturate=lim).dt_max, 0.01)
    for frac, t0, settle in ((0.9, 0.55, 0.0), (0.9, 0.55, 0.012), (0.5, 0.2, 0.2)):
        dt = frac * dt_max
        e_f = rk4_torque_error(biped, bound, short, dt, t0, settle=settle, integrate=fast)
        e_s = rk4_torque_error(biped, bound, short, dt, t0, settle=settle, saturate=lim)
        assert 1e-9 < e_s < np.inf and e_f == pytest.approx(e_s, rel=1e-6)


def test_compiled_step_doubling_of_a_diverging_window_is_infinite(human, short) -> None:
    """A step far outside RK4's region (dt = 5 ms on the human foot's -Kv/I pole): both
    integrators report the blow-up, the estimate is inf on both."""
    from functools import partial

    from biped_pin.control.laws import bind_controller
    from biped_pin.control.stability import pinocchio_windows, rk4_torque_error
    from biped_pin.sim import _compiled_path

    bound = bind_controller(PDGravity(1600.0, 80.0), human)
    prep = _planar_prep(human, short, bound, None)
    q, v, _ = short(0.3)
    fast, slow = partial(_compiled_path.windows, prep), pinocchio_windows(human, bound, short)
    for integrate in (fast, _compiled_path.window_integrator(prep), slow):
        tau, _ = integrate(0.3, q, v, 5e-3, 400, 1)
        assert tau is None
        assert rk4_torque_error(human, bound, short, 5e-3, 0.3, integrate=integrate) == np.inf


@pytest.mark.parametrize(
    "ctrl", [PDGravity(1600.0, 80.0), PD(np.linspace(900.0, 1900.0, 6), 60.0)], ids=["pd-g", "pd"]
)
def test_shared_window_buffers_give_each_window_its_own_run(human, short, ctrl) -> None:
    """The step check's integrator of the common run (``window_integrator``: one set of
    argument arrays refilled by every window) = a fresh ``windows`` call per window, bit for
    bit, over a sequence that reuses each record length, starts inside and past the periodic
    curve and follows a diverged window (dt = 5 ms on the human foot's -Kv/I pole): no window
    sees what the one before it left."""
    from biped_pin.control.laws import bind_controller
    from biped_pin.fast._planar_code import Windows
    from biped_pin.sim import _compiled_path

    bound = bind_controller(ctrl, human)
    prep = _planar_prep(human, short, bound, None)
    shared = _compiled_path.window_integrator(prep)
    assert isinstance(shared, Windows)
    rng = np.random.default_rng(23)
    calls = [
        (0.3, 5e-3, 400, 1),
        (0.55, 2.5e-4, 40, 1),
        (0.1, 5e-4, 40, 40),
        (0.55, 2.5e-4, 40, 1),
        (0.3, 5e-3, 400, 1),
        (1.7, 1e-4, 60, 2),
        (0.0, 5e-4, 40, 40),
        (2.45, 2.5e-4, 80, 2),
    ]
    diverged = 0
    for ts, h, steps, every in calls:
        qd, vd, _ = short(ts)
        q, v = qd + 0.02 * rng.normal(size=6), vd + 0.2 * rng.normal(size=6)
        tau_a, (q_a, v_a) = shared(ts, q, v, h, steps, every)
        tau_b, (q_b, v_b) = _compiled_path.windows(prep, ts, q, v, h, steps, every)
        assert (tau_a is None) == (tau_b is None)
        diverged += tau_a is None
        if tau_a is not None:
            assert tau_a.shape == (steps // every + 1, 6)
            assert np.array_equal(tau_a, tau_b)
        assert np.array_equal(q_a, q_b, equal_nan=True) and np.array_equal(v_a, v_b, equal_nan=True)
    assert 2 <= diverged <= 4  # the 5 ms windows at least; each is followed by a finite one
    with pytest.raises(ValueError, match="multiple of every"):
        shared(0.3, q, v, 1e-3, 10, 3)


def test_step_check_says_the_same_on_the_compiled_and_the_pinocchio_path(human, short) -> None:
    """simulate's check through the kernel (auto) and through Pinocchio: the same refusal
    text (largest stable step, suggested accurate step and its error) and the same warning."""
    ctrl = PDGravity(1600.0, 80.0)
    texts = []
    for kernel in ("auto", "pinocchio"):
        with pytest.raises(StepSizeError) as info:
            simulate(human, short, ctrl, dt=1e-3, duration=DUR, kernel=kernel)
        texts.append(str(info.value))
    assert texts[0] == texts[1]
    end = short.duration
    dt = 0.97 * check_rk4_step(human, ctrl, ctrl.bind(human), short, 1e-4, end).dt_max
    warned = []
    for kernel in ("auto", "pinocchio"):
        with pytest.warns(AccuracyWarning) as rec:
            res = simulate(human, short, ctrl, dt=dt, kernel=kernel)
        warned.append(str(rec[0].message))
        assert res.info.kernel == ("compiled" if kernel == "auto" else "pinocchio")
    assert warned[0] == warned[1]


def _first_unstable_radius(u: complex) -> float:
    """The smallest s > 0 with |R(s u)| = 1, R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24: the real
    roots of the degree-8 polynomial |R(s u)|^2 - 1 (numpy.roots; independent of the ray
    search, which scans and bisects)."""
    a = np.array([1.0, 1.0, 1.0 / 2.0, 1.0 / 6.0, 1.0 / 24.0]) * u ** np.arange(5)
    b = np.zeros(9)  # coefficients of s^m of |R|^2 = sum_jk a_j conj(a_k) s^(j + k)
    for j in range(5):
        for k in range(5):
            b[j + k] += (a[j] * np.conj(a[k])).real
    b[0] -= 1.0  # the constant term cancels: s = 0 is a root, divided out below
    roots = np.roots(b[:0:-1])  # highest power first, s^1 .. s^8 -> degree 7
    real = roots[(np.abs(roots.imag) < 1e-9) & (roots.real > 1e-9)].real
    return float(real.min())


@pytest.mark.parametrize("lam", [-3.0 + 4.0j, -1.0 + 20.0j, -50.0 + 0.5j, -0.01 + 7.0j])
def test_a_conjugate_pair_limits_the_step_as_either_of_its_eigenvalues(lam: complex) -> None:
    """RK4's region is symmetric about the real axis: an eigenvalue, its conjugate and the
    pair give the same largest stable step (the search takes each pair once), the root of
    |R(dt lam)| = 1 found independently (polynomial roots), to 1e-9."""
    from biped_pin.control.stability import rk4_max_stable_step

    truth = _first_unstable_radius(lam / abs(lam)) / abs(lam)
    one = rk4_max_stable_step([lam])
    assert one == rk4_max_stable_step([np.conj(lam)]) == rk4_max_stable_step([lam, np.conj(lam)])
    assert one == pytest.approx(truth, rel=1e-9)
    # a pair among faster real and slower modes: the limit is the fastest's ray
    mixed = rk4_max_stable_step([lam, np.conj(lam), 0.6 * lam, -0.3 * abs(lam)])
    assert mixed == pytest.approx(min(truth, 2.785293563405282 / (0.3 * abs(lam))), rel=1e-9)


def test_eigenvalues_on_one_ray_limit_the_step_by_the_fastest() -> None:
    """Real eigenvalues of every size share the ray u = -1 (searched once): with 40 seeded
    real modes and 6 seeded complex pairs, the largest stable step is the minimum over every
    eigenvalue of its own root of |R(dt lam)| = 1 (polynomial roots, independent), to 1e-9,
    and each eigenvalue alone gives its own root."""
    from biped_pin.control.stability import rk4_max_stable_step

    rng = np.random.default_rng(41)
    real = -np.abs(rng.normal(size=40)) * 10.0 ** rng.uniform(1.0, 3.0, 40)
    pairs = rng.uniform(-300.0, -1.0, 6) + 1j * rng.uniform(1.0, 2500.0, 6)
    lam = np.concatenate([real, pairs, np.conj(pairs), real[:10]])  # repeats too
    roots = [_first_unstable_radius(z / abs(z)) / abs(z) for z in lam]
    assert rk4_max_stable_step(lam) == pytest.approx(min(roots), rel=1e-9)
    assert rk4_max_stable_step(lam.reshape(2, -1)) == rk4_max_stable_step(lam)
    for z, root in zip(lam[::7], roots[::7], strict=True):
        assert rk4_max_stable_step([z]) == pytest.approx(root, rel=1e-9)
    # the fastest real mode wins over slower pairs: the real-axis root 2.7853 / its size
    fastest = rk4_max_stable_step(np.concatenate([real, 0.01 * pairs]))
    assert fastest == pytest.approx(2.785293563405282 / np.abs(real).max(), rel=1e-9)
