"""The summary: steady-cycle statistics against a synthetic run whose per-cycle values are
known in closed form, transitions apart, units in every header."""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np
import pytest

from biped_pin.outputs.actuator_summary import MOTOR_METRICS
from biped_pin.outputs.summary import CYCLE_METRICS, role_column_names
from biped_pin.sim.result import ARRAY_KEYS, GaitTiming, RunInfo, SimulationResult

PERIOD = 1.0
AMPLITUDES = (10.0, 20.0, 30.0)  # torque amplitude of cycle k [N m]
ERRORS = (0.01, 0.02, 0.04)  # error amplitude of cycle k [rad]
RAMP_PEAKS = (50.0, 70.0)  # torque peaks of the transitions into and out of the gait [N m]


def _synthetic(cycle_start: float, dt: float = 1e-3) -> SimulationResult:
    """One joint: tau = A_k sin(2 pi (t - cycle_start) / P) in cycle k, a half sine of
    peak B in each transition (0.5 s), v = 1 rad/s, e = E_k sin(...)."""
    ttr, n = 0.5, len(AMPLITUDES)
    t_end = cycle_start + n * PERIOD + ttr
    t = np.arange(0.0, t_end + dt / 2, dt)
    tau, err = np.zeros_like(t), np.zeros_like(t)
    for k, (amp, e_amp) in enumerate(zip(AMPLITUDES, ERRORS, strict=True)):
        a = cycle_start + k * PERIOD
        inside = (t >= a) & (t < a + PERIOD)
        tau[inside] = amp * np.sin(2 * np.pi * (t[inside] - a) / PERIOD)
        err[inside] = e_amp * np.sin(2 * np.pi * (t[inside] - a) / PERIOD)
    first = t < cycle_start
    tau[first] = RAMP_PEAKS[0] * np.sin(np.pi * t[first] / cycle_start)
    last = t >= cycle_start + n * PERIOD
    tau[last] = RAMP_PEAKS[1] * np.sin(np.pi * (t[last] - (t_end - ttr)) / ttr)
    col = lambda x: x[:, None]  # noqa: E731
    v = np.ones_like(t)
    arrays = {k: np.zeros((len(t), 1)) for k in ARRAY_KEYS}
    arrays.update(t=t, tau=col(tau), v=col(v), error=col(err), power=col(tau * v))
    for key in ("V", "Vdot", "kinetic", "potential"):
        arrays[key] = np.zeros(len(t))
    info = RunInfo(
        model_name="synthetic",
        model_fingerprint="0" * 16,
        model_source="test",
        joint_names=("right_knee_joint",),
        roles={"right_knee": {"index": 0, "joint": "right_knee_joint", "sign": -1, "offset": 0}},
        controller="pd-gravity",
        kp=None,
        kv=None,
        integrator="rk4",
        dt=dt,
        control="continuous",
        control_period=None,
        gait=GaitTiming(0.0, cycle_start, PERIOD, n, t_end),
    )
    return SimulationResult(**arrays, info=info)


@pytest.mark.parametrize("cycle_start", [0.5, 0.5004])  # on and between samples
def test_steady_cycles_against_closed_form(cycle_start: float) -> None:
    s = _synthetic(cycle_start).summary(mass=80.0)
    assert s.n_cycles == 3 and s.period == PERIOD
    (c,) = s.cycles
    amp, e_amp = np.array(AMPLITUDES), np.array(ERRORS)
    tol = dict(rel=2e-5)
    # peak |A sin| = A; mean, sample sd (ddof 1), max over the cycles
    assert c.peak_torque.mean == pytest.approx(amp.mean(), **tol)
    assert c.peak_torque.sd == pytest.approx(amp.std(ddof=1), **tol)
    assert c.peak_torque.max == pytest.approx(amp.max(), **tol)
    assert c.peak_torque.min == pytest.approx(amp.min(), **tol)
    # RMS of a sine over its period: A / sqrt(2)
    assert c.rms_torque.mean == pytest.approx(np.mean(amp / math.sqrt(2)), **tol)
    # power = tau * 1 rad/s: net work 0, positive work A P / pi
    # (between samples the window's ends are interpolated: an O(A dt^2 / P) error)
    assert c.net_work.mean == pytest.approx(0.0, abs=10 * 30.0 * 1e-6 / PERIOD)
    assert c.positive_work.mean == pytest.approx(np.mean(amp * PERIOD / np.pi), **tol)
    assert c.peak_power.max == pytest.approx(30.0, **tol)
    assert c.peak_error_deg.mean == pytest.approx(np.degrees(e_amp).mean(), **tol)
    assert c.rms_error_deg.max == pytest.approx(math.degrees(0.04 / math.sqrt(2)), **tol)
    assert c.peak_velocity.sd == pytest.approx(0.0, abs=1e-12)
    # the transitions apart: their peaks, not the cycles'
    (tr,) = s.transitions
    assert tr.peak_torque == pytest.approx(max(RAMP_PEAKS), **tol)
    # no error in the transitions, up to one interpolated sample of the next cycle's
    assert tr.peak_error_deg == pytest.approx(0.0, abs=math.degrees(2 * np.pi * 0.04 * 1e-3))
    # the whole run includes the transitions (what the table showed before)
    (run,) = s.joints
    assert run.peak_torque == pytest.approx(max(RAMP_PEAKS), **tol)
    row = s.as_rows()[0]
    assert row["peak_torque_mean_per_kg"] == pytest.approx(20.0 / 80.0, **tol)
    assert row["transition_peak_torque"] == pytest.approx(70.0, **tol)


def test_tables_carry_units_and_conventions() -> None:
    s = _synthetic(0.5).summary()
    text = s.to_text()
    assert "3 cycle(s)" in text and "extensor +" in text and "20.00 +- 10.00" in text
    head = next(csv.reader(io.StringIO(s.to_csv())))
    assert "peak_torque_mean [N m]" in head and "peak_power_max [W]" in head
    assert "positive_work_sd [J]" in head and "rms_error_deg_mean [deg]" in head
    assert all("[" in h for h in head if h not in ("joint", "role", "saturated_samples"))
    data = json.loads(s.to_json())
    assert data["steady_cycles"][0]["peak_torque"]["mean"] == pytest.approx(20.0, rel=2e-5)
    assert data["units"]["peak_power"] == "W" and "extensor" in data["conventions"]
    cols = s.role_columns()
    assert list(cols) == role_column_names(["right_knee"])
    assert cols["cycle_peak_torque_max:right_knee"] == pytest.approx(30.0, rel=2e-5)
    assert len(cols) == 3 * len(CYCLE_METRICS) + 3 + 3 * len(MOTOR_METRICS) + 3
    assert math.isnan(cols["cycle_peak_motor_torque_mean:right_knee"])  # no actuator


def test_without_cycles_the_whole_run_is_the_headline() -> None:
    r = _synthetic(0.5)
    import dataclasses

    bare = SimulationResult(
        **{k: getattr(r, k) for k in ARRAY_KEYS}, info=dataclasses.replace(r.info, gait=None)
    )
    s = bare.summary()
    assert s.cycles == () and s.transitions == ()
    assert "whole run" in s.to_text()
    assert s.joints[0].peak_torque == pytest.approx(70.0, rel=2e-5)


def test_gait_timing_is_recorded_and_read_back(biped, tmp_path) -> None:
    from biped_pin.control.laws import PDGravity
    from biped_pin.gait.normative import gait_reference
    from biped_pin.sim.closed_loop import simulate

    ref = gait_reference(biped, period=0.8, cycles=2, transition_time=0.4)
    r = simulate(biped, ref, PDGravity(1600.0, 80.0))
    g = r.info.gait
    assert (g.t0, g.cycle_start, g.period, g.cycles) == (0.0, 0.4, 0.8, 2)
    assert g.t_end == pytest.approx(2.4) and g.cycle_end == pytest.approx(2.0)
    back = SimulationResult.from_npz(r.to_npz(tmp_path / "r.npz"))
    assert back.info == r.info and back.summary().n_cycles == 2
    # the anatomical moment is extensor +: -sign * tau (the knee's sign is -1)
    j = r.index("right_knee")
    np.testing.assert_array_equal(r.anatomical_moments()["right_knee"], r.tau[:, j])


def test_sweep_rows_carry_the_cycle_columns_of_the_single_run(tmp_path) -> None:
    pytest.importorskip("pyarrow")
    pytest.importorskip("pandas")
    from biped_pin.batch import SweepSpec, run_sweep
    from biped_pin.run import run_config

    base = {
        "gait": {"cycles": 2, "period": 0.6, "transition_time": 0.3},
        "simulation": {"dt": 0.002, "record_every": 5, "kernel": "pinocchio"},
    }
    spec = SweepSpec.from_dict(
        {"sweep": {"name": "c"}, "base": base, "axes": {"controller.kp": [900.0, 1600.0]}}
    )
    df = run_sweep(spec, tmp_path / "s", backend="serial").sort_values("run_index")
    for run, (_, row) in zip(spec.runs, df.iterrows(), strict=True):
        fresh = run_config(run.config).summary()
        assert fresh.n_cycles == 2
        for key, value in fresh.role_columns().items():
            assert row[key] == value or (math.isnan(row[key]) and math.isnan(value)), key
        hip = next(c for c in fresh.cycles if c.role == "right_hip")
        assert row["cycle_peak_torque_max:right_hip"] == hip.peak_torque.max
    assert df["cycle_peak_torque_mean:left_ankle"].notna().all()


def test_motor_side_columns_against_the_gear_law() -> None:
    """tau = A_k sin, v = 1 rad/s, qdd = 0: limb torque = tau (peak A_k); motor torque
    tau / (N eta) while driving (tau v >= 0), tau eta / N while braking: peak A_k / (N eta);
    motor speed N v = N."""
    import dataclasses

    r = _synthetic(0.5)
    spec = {"gear_ratio": 50.0, "rotor_inertia": 1e-5, "efficiency": 0.8}
    info = dataclasses.replace(r.info, actuator={"right_knee": spec})
    s = SimulationResult(**{k: getattr(r, k) for k in ARRAY_KEYS}, info=info).summary()
    (m,) = s.motor
    amp = np.array(AMPLITUDES)
    assert m.peak_limb_torque.mean == pytest.approx(amp.mean(), rel=2e-5)
    assert m.peak_motor_torque.max == pytest.approx(30.0 / (50.0 * 0.8), rel=2e-5)
    assert m.peak_motor_torque.sd == pytest.approx((amp / 40.0).std(ddof=1), rel=2e-5)
    assert m.peak_motor_speed.mean == pytest.approx(50.0)
    assert "peak motor tau [N m]" in s.to_text() and "gear N [-]" in s.to_text()
    head = next(csv.reader(io.StringIO(s.to_csv())))
    assert "peak_motor_torque_mean [N m]" in head and "peak_motor_speed_max [rad/s]" in head
    assert json.loads(s.to_json())["motor"][0]["actuator"]["gear_ratio"] == 50.0


def _with_actuator(r: SimulationResult, **arrays: np.ndarray) -> SimulationResult:
    """``r`` with arrays replaced and ``actuator`` (by role) recorded."""
    import dataclasses

    spec = arrays.pop("actuator")
    data = {k: getattr(r, k) for k in ARRAY_KEYS} | {k: v[:, None] for k, v in arrays.items()}
    info = dataclasses.replace(r.info, actuator={"right_knee": spec})
    return SimulationResult(**data, info=info)


def _over(c: float) -> float:
    """Fraction of a sine's period with sin > c (0 <= c < 1): (pi - 2 asin c) / (2 pi)."""
    return (math.pi - 2.0 * math.asin(c)) / (2.0 * math.pi)


def test_envelope_flags_against_the_hand_count() -> None:
    """tau = A_k sin in cycle k (A = 10, 20, 30 N m), v = 1 rad/s, N = 50, eta = 0.8, motor
    torque limit 0.4 N m: driving (tau > 0) tau / 40 > 0.4 when tau > 16 N m, driven back
    (tau < 0) |tau| 0.016 > 0.4 when tau < -25 N m. Per cycle of 1000 samples that is
    1000 (f(16/20) + f(16/30) + f(25/30)) outside, f(c) the fraction with sin > c; the worst
    torque is 30 / 40 / 0.4 = 1.875 x the limit. The transitions (half sines of 50 and 70 N m,
    driving) are outside only in the whole-run count."""
    r = _synthetic(0.5)
    spec = {"gear_ratio": 50.0, "rotor_inertia": 1e-5, "efficiency": 0.8, "torque_limit": 0.4}
    s = _with_actuator(r, actuator=spec).summary()
    (m,) = s.motor
    e = m.envelope
    assert e.samples == 3001  # t in [0.5, 3.5] at 1 ms, both ends included
    expected = 1000 * (_over(16 / 20) + _over(16 / 30) + _over(25 / 30))
    assert abs(e.either - expected) <= 3 and e.torque == e.either and e.speed == 0
    assert e.fraction == pytest.approx(expected / 3001, abs=1e-3)
    assert e.worst_torque == pytest.approx(1.875, rel=1e-9) and math.isnan(e.worst_speed)
    # transitions: 500 samples each, tau / 40 > 0.4 when B sin > 16 (B = 50, 70)
    ramps = 500 * (2 * _over(16 / 50) + 2 * _over(16 / 70))  # a half sine: twice f(c)
    assert abs(m.envelope_run.either - (expected + ramps)) <= 6
    text = s.to_text()
    assert "worst right_knee_joint" in text and "torque up to 1.88 x its limit" in text
    cols = s.role_columns()
    assert cols["envelope_samples:right_knee"] == e.either
    assert cols["envelope_run_samples:right_knee"] == m.envelope_run.either


@pytest.mark.parametrize(("limit", "outside"), [(49.0, True), (50.0, False)])
def test_speed_limit_flags_every_sample_above_it(limit: float, outside: bool) -> None:
    """v = 1 rad/s behind N = 50: the motor turns at 50 rad/s at every sample; a 49 rad/s
    limit flags all of them, 50 rad/s (on the limit) none."""
    spec = {"gear_ratio": 50.0, "rotor_inertia": 0.0, "speed_limit": limit}
    s = _with_actuator(_synthetic(0.5), actuator=spec).summary()
    (m,) = s.motor
    assert m.envelope.speed == (3001 if outside else 0) and m.envelope.torque == 0
    assert m.envelope_run.either == (4001 if outside else 0)  # t in [0, 4] s
    assert m.envelope.worst_speed == pytest.approx(50.0 / limit)
    assert ("every sample inside" in s.to_text()) is not outside


def test_motor_work_is_the_integral_of_motor_torque_times_speed() -> None:
    """tau = A_k sin, v = 1, N = 50, eta = 0.8: the shaft power tau_m N v is tau / eta while
    driving and tau eta while driven back, so per cycle net work A P / pi (1/eta - eta),
    positive work A P / (pi eta); peak power 30 / 0.8 W; RMS motor torque of the cycle
    sqrt((1/eta^2 + eta^2) / 2) A / (N sqrt 2)."""
    spec = {"gear_ratio": 50.0, "rotor_inertia": 1e-5, "efficiency": 0.8}
    (m,) = _with_actuator(_synthetic(0.5004), actuator=spec).summary().motor
    amp, eta, tol = np.array(AMPLITUDES), 0.8, dict(rel=1e-5)
    assert m.motor_net_work.mean == pytest.approx(np.mean(amp) / np.pi * (1 / eta - eta), **tol)
    assert m.motor_positive_work.max == pytest.approx(30.0 / (np.pi * eta), **tol)
    assert m.peak_motor_power.max == pytest.approx(30.0 / eta, **tol)
    rms = np.sqrt((1 / eta**2 + eta**2) / 2) * amp / (50.0 * math.sqrt(2))
    assert m.rms_motor_torque.mean == pytest.approx(rms.mean(), **tol)
    assert m.rms_motor_torque.sd == pytest.approx(rms.std(ddof=1), **tol)


def test_limb_side_takes_the_rotor_torque_out() -> None:
    """Limb torque B sin(w t), v = V sin(w t), qdd = V w cos(w t), tau = limb + J N^2 qdd,
    eta = 1: limb peak B, RMS B / sqrt 2, peak limb power B V; the rotor's torque is in
    quadrature with v, so the motor's net work per cycle is the limb's, B V P / 2, and the
    motor torque's peak and RMS are |B + i J N^2 V w| / N and that / sqrt 2."""
    r = _synthetic(0.5)
    w = 2 * np.pi / PERIOD
    b, vv, n, j = 30.0, 2.0, 100.0, 5e-6
    t = r.t
    ph = w * (t - 0.5)
    rotor = j * n**2 * vv * w * np.cos(ph)
    spec = {"gear_ratio": n, "rotor_inertia": j}
    res = _with_actuator(
        r,
        tau=b * np.sin(ph) + rotor,
        v=vv * np.sin(ph),
        a=vv * w * np.cos(ph),
        power=(b * np.sin(ph) + rotor) * vv * np.sin(ph),
        actuator=spec,
    )
    (m,) = res.summary().motor
    tol = dict(rel=1e-5)
    assert m.peak_limb_torque.mean == pytest.approx(b, **tol)
    assert m.rms_limb_torque.mean == pytest.approx(b / math.sqrt(2), **tol)
    assert m.peak_limb_power.max == pytest.approx(b * vv, **tol)
    assert m.peak_limb_speed.mean == pytest.approx(vv, **tol)
    assert m.motor_net_work.mean == pytest.approx(b * vv * PERIOD / 2, **tol)
    amp = math.hypot(b, j * n**2 * vv * w) / n
    assert m.peak_motor_torque.mean == pytest.approx(amp, **tol)
    assert m.rms_motor_torque.mean == pytest.approx(amp / math.sqrt(2), **tol)
    assert m.peak_motor_speed.max == pytest.approx(n * vv, **tol)


def test_operating_point_figure_only_with_an_actuator_and_its_outside_points() -> None:
    """The figure list draws the torque-speed figure for a result with an actuator only; its
    black points are the samples the summary counts outside the envelope (whole run), at
    (N v, tau_m) of the gear law."""
    from biped_pin.outputs.figures import figure_specs

    spec = {"gear_ratio": 50.0, "rotor_inertia": 0.0, "efficiency": 0.8, "torque_limit": 0.4}
    plain = _synthetic(0.5)
    geared = _with_actuator(plain, actuator=spec)
    assert "actuator_envelope" not in [f.stem for f in figure_specs(plain)]
    (fig_spec,) = [f for f in figure_specs(geared) if f.stem == "actuator_envelope"]
    fig = fig_spec.draw(geared, None, None)
    (m,) = geared.summary().motor
    ax = next(a for a in fig.axes if a.get_title().startswith("right_knee"))
    black = next(line for line in ax.lines if line.get_color() == "k" and line.get_marker() == ".")
    x, y = black.get_data()
    assert len(x) == m.envelope_run.either > 0
    np.testing.assert_array_equal(x, 50.0)  # v = 1 rad/s behind N = 50
    assert np.all(np.abs(y) > 0.4) and y.max() == pytest.approx(70.0 / 40.0, rel=1e-6)
