"""The summary: steady-cycle statistics against a synthetic run whose per-cycle values are
known in closed form, transitions apart, units in every header."""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np
import pytest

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
    assert len(cols) == 3 * len(CYCLE_METRICS) + 3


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
            assert row[key] == value, key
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
