"""The compiled kernel (biped_pin.fast) against the Pinocchio path: same trajectories to 1e-9,
the same errors and fall-backs, and batches equal to single runs. No timing assertions."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

import biped_pin
from biped_pin.control.laws import PD, ComputedTorque, PDGravity
from biped_pin.errors import ConfigError, DivergenceError, ModelError
from biped_pin.fast import planar_biped, simulate_batch, try_planar_biped
from biped_pin.gait.reference import SetPoint
from biped_pin.gait.spline import QuinticSpline
from biped_pin.sim.closed_loop import simulate
from biped_pin.sim.result import ARRAY_KEYS

TOL = 1e-9


@pytest.fixture(scope="module")
def gait(biped: Any) -> Any:
    from biped_pin.gait.normative import gait_reference

    return gait_reference(biped, cycles=1, transition_time=0.4)


def _both(bm: Any, ref: Any, ctrl: Any, **kw: Any) -> tuple[Any, Any]:
    kw.setdefault("duration", 0.6)
    kw.setdefault("check_step", False)
    fast = simulate(bm, ref, ctrl, kernel="compiled", **kw)
    slow = simulate(bm, ref, ctrl, kernel="pinocchio", **kw)
    return fast, slow


def _assert_same(fast: Any, slow: Any) -> None:
    assert fast.info.kernel == "compiled" and slow.info.kernel == "pinocchio"
    for key in ARRAY_KEYS:
        a, b = getattr(fast, key), getattr(slow, key)
        assert a.shape == b.shape, key
        scale = max(1.0, float(np.max(np.abs(b)))) if b.size else 1.0
        assert float(np.max(np.abs(a - b), initial=0.0)) <= TOL * scale, key
    same = {"kernel", "wall_time"}
    for f in dataclasses.fields(slow.info):
        if f.name not in same:
            assert getattr(fast.info, f.name) == getattr(slow.info, f.name), f.name


def test_closed_form_is_verified_against_pinocchio(biped: Any) -> None:
    pb = planar_biped(biped)
    assert pb.max_error < 1e-10
    assert pb.index.tolist() == [
        [biped.roles[f"{s}_{k}"].index for k in ("hip", "knee", "ankle")] for s in ("right", "left")
    ]
    q = np.random.default_rng(1).uniform(-2, 2, 6)
    from biped_pin.fast import points

    U = points.potential(pb.packed, pb.index, pb.potential_offset, q)
    expected = pin.computePotentialEnergy(biped.model, biped.data, q)
    assert abs(U - expected) < 1e-10


@pytest.mark.parametrize(
    ("ctrl", "kw"),
    [
        (PDGravity(1600.0, 80.0), {}),
        (PD(900.0, 60.0), {}),
        (ComputedTorque(400.0, 40.0), {}),
        (PDGravity(900.0, 30.0), {"control": "zoh", "control_period": 3e-3, "record_every": 3}),
        (PDGravity(1600.0, 80.0), {"control": "zoh", "control_period": 1e-3}),
        (PD(1200.0, 70.0), {"record_every": 7}),
        (PDGravity(2500.0, 90.0), {"saturate": True, "q0_offset": 0.3}),
        (ComputedTorque(900.0, 60.0), {"saturate": True, "q0_offset": 0.5, "record_every": 4}),
    ],
    ids=["pd-g", "pd", "ct", "zoh-decimated", "zoh", "decimated", "sat", "ct-sat-decimated"],
)
def test_compiled_equals_pinocchio(biped: Any, gait: Any, ctrl: Any, kw: dict[str, Any]) -> None:
    kw = dict(kw)
    off = kw.pop("q0_offset", 0.0)
    if off:
        kw["q0"] = gait(0.0)[0] + off
    fast, slow = _both(biped, gait, ctrl, **kw)
    _assert_same(fast, slow)
    if kw.get("saturate"):
        assert sum(fast.info.saturation_counts) > 0


def test_full_gain_matrices_and_other_references(biped: Any) -> None:
    rng = np.random.default_rng(3)
    X = rng.normal(size=(6, 6))
    kp = 1000.0 * np.eye(6) + 30.0 * (X + X.T)
    kv = 60.0 * np.eye(6) + 2.0 * (X @ X.T)
    q_rest = biped.q_rest
    t = np.linspace(0.0, 0.5, 6)
    pos = q_rest + 0.2 * np.sin(2 * np.pi * t / 0.5)[:, None] * np.ones(6)
    spline = QuinticSpline(t, pos, periodic=True)
    _assert_same(*_both(biped, spline, PDGravity(kp, kv), duration=0.8))
    _assert_same(*_both(biped, SetPoint(q_rest + 0.1), PD(kp, kv), duration=0.3))
    _assert_same(*_both(biped, q_rest - 0.1, ComputedTorque(kp, kv), duration=0.3))


def test_auto_uses_the_compiled_kernel_for_the_biped(biped: Any, gait: Any) -> None:
    res = simulate(biped, gait, PDGravity(1600.0, 80.0), duration=0.05)
    assert res.info.kernel == "compiled"


def test_not_applicable_cases_fall_back_or_raise(biped: Any, gait: Any) -> None:
    def law(t: float, q: Any, v: Any, qd: Any, vd: Any, ad: Any) -> Any:
        return 1000.0 * (qd - q) + 50.0 * (vd - v)

    cases: list[tuple[Any, Any, dict[str, Any], str]] = [
        (gait, law, {}, "controller 'custom'"),
        (gait, PDGravity(1600.0, 80.0), {"integrator": "rk45"}, "fixed-step rk4"),
        (lambda t: gait(t), PDGravity(1600.0, 80.0), {}, "not a piecewise quintic"),
    ]
    for ref, ctrl, kw, reason in cases:
        auto = simulate(biped, ref, ctrl, duration=0.02, check_step=False, **kw)
        assert auto.info.kernel == "pinocchio"
        with pytest.raises(ConfigError, match=reason):
            simulate(biped, ref, ctrl, duration=0.02, check_step=False, kernel="compiled", **kw)


def test_non_planar_model_is_rejected_with_the_reason(gait: Any) -> None:
    talos = biped_pin.load_robot("talos")
    pb, reason = try_planar_biped(talos)
    assert pb is None and "joint axis" in reason
    ref = SetPoint(np.zeros(6))
    with pytest.raises(ConfigError, match="joint axis"):
        simulate(talos, ref, PDGravity(400.0, 40.0), duration=0.01, kernel="compiled")
    auto = simulate(talos, ref, PDGravity(400.0, 40.0), duration=0.01, check_step=False)
    assert auto.info.kernel == "compiled-tree"  # the general compiled kernel, fast.tree


def test_a_model_off_the_closed_form_is_not_used(biped: Any) -> None:
    model = biped.model.copy()
    jid = biped.roles["right_knee"].joint_id
    inertia = model.inertias[jid]
    model.inertias[jid] = pin.Inertia(
        inertia.mass, inertia.lever + np.array([0.0, 1e-3, 0.0]), inertia.inertia
    )
    bent = dataclasses.replace(biped, model=model, data=model.createData())
    pb, reason = try_planar_biped(bent)
    assert pb is None and "off the link line" in reason
    with pytest.raises(ModelError, match="off the link line"):
        planar_biped(bent)


def test_divergence_raises_with_the_same_partial_result(biped: Any, gait: Any) -> None:
    kw = {"duration": 0.5, "dt": 4e-3, "check_step": False, "record_every": 2}
    errors = []
    for kernel in ("compiled", "pinocchio"):
        with pytest.raises(DivergenceError) as info:
            simulate(biped, gait, PDGravity(1600.0, 400.0), kernel=kernel, **kw)
        errors.append(info.value)
    fast, slow = errors
    assert fast.time == slow.time and fast.joint == slow.joint
    assert str(fast) == str(slow)
    assert fast.partial.info.status == "diverged"
    _assert_same(fast.partial, slow.partial)


def test_batch_equals_single_runs(biped: Any, gait: Any, tmp_path: Any) -> None:
    kp = np.array([900.0, 1600.0, 2500.0])
    kv = np.array([[50.0] * 6, [80.0] * 6, [100.0] * 3 + [90.0] * 3])
    path = tmp_path / "traj.npy"
    q0 = gait(0.0)[0] + 0.2
    kw: dict[str, Any] = {"duration": 0.5, "saturate": True, "q0": q0}
    batch = simulate_batch(biped, gait, kp, kv, record_every=5, trajectory_file=path, **kw)
    assert len(batch) == 3 and np.all(batch.status == 0)
    stored = np.load(path, mmap_mode="r")
    for i in range(3):
        single = simulate(biped, gait, PDGravity(kp[i], np.diag(kv[i])), check_step=False, **kw)
        a, b = single.summary(), batch.summary(i)
        assert a.duration == pytest.approx(b.duration, abs=1e-12)
        for ja, jb in zip(a.joints, b.joints, strict=True):
            for f in dataclasses.fields(ja):
                x, y = getattr(ja, f.name), getattr(jb, f.name)
                if isinstance(x, float):
                    assert y == pytest.approx(x, rel=1e-9, abs=1e-9), f.name
                else:
                    assert x == y, f.name
        np.testing.assert_allclose(stored[i, :, 0], single.q[::5], atol=TOL)
        np.testing.assert_allclose(stored[i, :, 1], single.v[::5], atol=TOL)
        np.testing.assert_allclose(stored[i, :, 2], single.tau[::5], atol=TOL)
        np.testing.assert_allclose(batch.q_final[i], single.q[-1], atol=TOL)
        assert batch.V_max_increase[i] == pytest.approx(float(np.diff(single.V).max()), abs=1e-9)
    np.testing.assert_allclose(batch.t, np.arange(0, 501, 5) * 1e-3, atol=1e-15)


def test_batch_reports_divergence_per_run(biped: Any, gait: Any) -> None:
    batch = simulate_batch(
        biped, gait, [400.0, 1600.0], [20.0, 400.0], duration=0.5, dt=4e-3, record_every=1
    )
    assert batch.status.tolist() == [0, 1]
    with pytest.raises(DivergenceError) as info:
        simulate(biped, gait, PDGravity(1600.0, 400.0), duration=0.5, dt=4e-3, check_step=False)
    assert batch.fail_time[1] == pytest.approx(info.value.time)
    assert biped.joint_names[batch.fail_joint[1]] == info.value.joint
    assert np.isnan(batch.trajectories[1, -1]).all()


def test_batch_rejects_bad_input(biped: Any, gait: Any) -> None:
    with pytest.raises(ConfigError, match="positive definite"):
        simulate_batch(biped, gait, [1600.0, -1.0], [80.0, 80.0], duration=0.01)
    with pytest.raises(ConfigError, match="2 runs"):
        simulate_batch(biped, gait, [1600.0, 900.0], [80.0], duration=0.01)
    with pytest.raises(ConfigError, match="joint axis"):
        simulate_batch(biped_pin.load_robot("talos"), np.zeros(6), [1.0], [1.0], duration=0.01)


def test_batch_full_gains_zoh_computed_torque_equal_single_runs(biped: Any, gait: Any) -> None:
    rng = np.random.default_rng(11)
    X = rng.normal(size=(2, 6, 6))
    kp = np.stack([900.0 * np.eye(6) + 20.0 * (x + x.T) for x in X])
    kv = np.stack([50.0 * np.eye(6) + 1.0 * (x @ x.T) for x in X])
    kw: dict[str, Any] = {"duration": 0.4, "control": "zoh", "control_period": 2e-3}
    batch = simulate_batch(biped, gait, kp, kv, controller="computed-torque", **kw)
    for i in range(2):
        single = simulate(biped, gait, ComputedTorque(kp[i], kv[i]), check_step=False, **kw)
        np.testing.assert_allclose(batch.q_final[i], single.q[-1], atol=TOL)
        np.testing.assert_allclose(batch.v_final[i], single.v[-1], atol=TOL)
        rms = np.sqrt(np.trapezoid(single.tau**2, single.t, axis=0) / single.duration)
        np.testing.assert_allclose(batch.rms_torque[i], rms, rtol=1e-9)


def test_progress_runs_in_chunks_with_the_same_result(biped: Any, gait: Any) -> None:
    kw: dict[str, Any] = {"duration": 0.3, "check_step": False, "control": "zoh"}
    kw["control_period"] = 3e-3
    ctrl = PDGravity(900.0, 30.0)
    plain = simulate(biped, gait, ctrl, **kw)
    chunked = simulate(biped, gait, ctrl, progress=True, **kw)
    for key in ARRAY_KEYS:
        np.testing.assert_array_equal(getattr(plain, key), getattr(chunked, key))


@pytest.mark.parametrize(
    "ctrl, saturate",
    [(PDGravity(1600.0, 80.0), False), (ComputedTorque(400.0, 30.0), False),
     (PDGravity(1600.0, 80.0), True)],
)  # fmt: skip
def test_compiled_jacobians_equal_the_pinocchio_ones(
    biped: Any, gait: Any, ctrl: Any, saturate: bool
) -> None:
    """The step check's closed-loop linearisation through the kernel = Pinocchio's ABA and
    the Python law (same central differences), and the same largest stable dt. (Kv^2 != 4 Kp:
    a critically damped loop has defective double eigenvalues that rounding splits by
    sqrt(eps), so their dt limits would agree only to about 1e-5.)"""
    import functools

    from biped_pin.control.laws import bind_controller
    from biped_pin.control.stability import (
        closed_loop_eigenvalues,
        closed_loop_jacobians,
        rk4_max_stable_step,
    )
    from biped_pin.sim import _compiled_path
    from biped_pin.sim._job import Job, Progress

    bound = bind_controller(ctrl, biped)
    lim = biped.effort_limit * 0.05 if saturate else None  # some joints saturate
    q0, v0, _ = gait(0.0)
    job = Job(biped, gait, bound, lim, q0, v0, 1e-3, 100, 0, 1, 1e3, "rk4", "continuous",
              Progress(False, 0.1))  # fmt: skip
    prep, reason = _compiled_path.prepare_planar(job)
    assert prep is not None, reason
    times = np.linspace(0.0, 1.5, 7)
    slow = closed_loop_jacobians(biped, bound, gait, times, saturate=lim)
    states = np.array([np.stack(gait(float(t))) for t in times])
    fast = _compiled_path.jacobians(prep, states)
    assert np.max(np.abs(fast - slow)) <= 1e-6 * np.max(np.abs(slow))
    eig = functools.partial(closed_loop_eigenvalues, biped, bound, gait, times, saturate=lim)
    dt_slow = rk4_max_stable_step(eig())
    dt_fast = rk4_max_stable_step(eig(jacobians=functools.partial(_compiled_path.jacobians, prep)))
    assert dt_fast == pytest.approx(dt_slow, rel=1e-6)


def test_compiled_results_are_read_only_and_own_their_buffer(biped: Any, gait: Any) -> None:
    a = simulate(biped, gait, PDGravity(1600.0, 80.0), duration=0.3)
    b = simulate(biped, gait, PDGravity(1600.0, 80.0), duration=0.3)
    assert a.info.kernel == "compiled"
    for key in ARRAY_KEYS:
        arr = getattr(a, key)
        assert not arr.flags.writeable and arr.dtype == np.float64
        assert not np.shares_memory(arr, getattr(b, key))  # each run its own buffer
        np.testing.assert_array_equal(arr, getattr(b, key))
    with pytest.raises(ValueError):
        a.q[0, 0] = 1.0


@pytest.mark.parametrize(
    "kind, control, saturate, kv_fast",
    [(kind, control, saturate, 2e4 if kind == "computed-torque" else 900.0)
     for kind in ("pd-gravity", "pd", "computed-torque") for control in ("continuous", "zoh")
     for saturate in (False, True)],
)  # fmt: skip
def test_runs_stepped_together_equal_runs_one_at_a_time(
    biped: Any,
    gait: Any,
    monkeypatch: pytest.MonkeyPatch,
    kind: str,
    control: str,
    saturate: bool,
    kv_fast: float,
) -> None:
    """The lane kernel (diagonal gains, hand-specialised) = the one-run-at-a-time kernel (the
    truth) to rounding on every law x control mode x saturation (the same operations; the
    compiler may fuse multiply-adds differently): 11 runs (a padded group of 8), one with an
    RK4-unstable Kv (it may diverge mid-run), trajectories every 3 steps."""
    from biped_pin.fast import batch as fb

    # gains the lightest joint (the Winter foot, ~0.013 kg m^2 about the ankle, no armature)
    # holds stably with a 4 ms zero-order hold: Kv T / I < 1
    kp = np.linspace(20.0, 90.0, 11)
    kv = np.linspace(1.0, 3.0, 11)
    kv[4] = kv_fast
    kw: dict[str, Any] = dict(controller=kind, duration=0.6, dt=2e-3, record_every=3,
                              control=control, control_period=4e-3, saturate=saturate)  # fmt: skip
    lanes = simulate_batch(biped, gait, kp, kv, **kw)

    def one_at_a_time(mo, pw, code, kp_, kv_, lim, Q0, V0, *rest):  # type: ignore[no-untyped-def]
        fb.run_batch(mo, pw, code, kp_, kv_, lim, np.ones(len(kp_), bool), Q0, V0, *rest)

    monkeypatch.setattr(fb, "run_lanes", one_at_a_time)
    single_runs = simulate_batch(biped, gait, kp, kv, **kw)
    assert not lanes.status[np.arange(11) != 4].any()  # only the fast-Kv run may diverge
    for name in ("status", "fail_time", "fail_joint", "duration", "saturated", "V_monotone"):
        np.testing.assert_array_equal(getattr(lanes, name), getattr(single_runs, name), name)
    for name in ("rms_error", "peak_error", "rms_torque", "peak_torque", "peak_velocity",
                 "peak_power", "net_work", "positive_work", "V_max_increase", "Vdot_max",
                 "q_final", "v_final", "trajectories"):  # fmt: skip
        a, b = getattr(lanes, name), getattr(single_runs, name)
        scale = float(np.nanmax(np.abs(b[np.isfinite(b)]), initial=1.0))
        np.testing.assert_allclose(a, b, rtol=0.0, atol=1e-12 * scale, err_msg=name)
    if saturate:
        assert lanes.saturated.sum() > 0


@pytest.mark.parametrize("law", [PDGravity, PD])
@pytest.mark.parametrize("gains", ["scalar", "per-joint"])
@pytest.mark.parametrize("reference", ["gait", "set point"])
def test_lean_legs_equal_the_general_legs(
    biped: Any, gait: Any, law: Any, gains: str, reference: str
) -> None:
    """Continuous PD(+g), diagonal gains, no limits take kernel.leg_lean (hand-specialised);
    a limit of 1e300 (never reached) forces the general kernel.leg (the truth): the same
    arrays to rounding on every law, gain pattern and reference (the same operations; the
    compiler contracts multiply-adds differently, 8e-13 here)."""
    import dataclasses as dc

    from biped_pin.control.laws import bind_controller
    from biped_pin.fast import single

    if gains == "scalar":
        ctrl = law(1600.0, 80.0)
    else:
        ctrl = law(np.linspace(900.0, 1900.0, 6), np.linspace(40.0, 90.0, 6))
    ref = gait if reference == "gait" else SetPoint(biped.q_rest + 0.2)
    bound = bind_controller(ctrl, biped)
    prep, reason = single.prepare(biped, ref, bound, None, 0.8, "rk4")
    assert prep is not None, reason
    q0, v0, _ = gait(0.0)
    lean = single.run(prep, q0, v0, 1e-3, 800, 0, 1, 1e3)
    lean6, lean1 = lean.rec6.copy(), lean.rec1.copy()
    co = prep.co._replace(lim=np.full(6, 1e300))
    general = single.run(dc.replace(prep, co=co), q0, v0, 1e-3, 800, 0, 1, 1e3)
    for a, b in ((lean6, general.rec6), (lean1, general.rec1)):
        assert a.shape == b.shape
        assert float(np.max(np.abs(a - b))) <= 1e-11 * max(1.0, float(np.max(np.abs(b))))
