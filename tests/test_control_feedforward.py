"""The scheduled feedforward of walking (biped_pin.control.feedforward).

Truths: the inertial feedforward equals M(q) a + C(q, v) v of the reference, with Pinocchio's
CRBA mass matrix and Coriolis matrix (not the RNEA the module calls), in swing, and is zero in
stance; the stance weight equals the step response of the first-order lag y' = (1 - y) / T,
integrated numerically from the stance onset (5 % of the cycle before each heel strike), and
scales the stance feedforward of a synthetic contact force; the compiled environment kernel
runs the same law as the Pinocchio path on every feedforward option (same torques, states).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import biped_pin
from biped_pin.choices import FEEDFORWARDS
from biped_pin.config import bandwidth_gains
from biped_pin.control.feedforward import (
    INERTIAL_RISE,
    STANCE_ONSET,
    TABLE_STEP,
    feedforward_table,
    swing_weight,
)
from biped_pin.control.laws import PDGravity, make_controller
from biped_pin.environment import Environment, gait_belt_speed
from biped_pin.errors import ConfigError
from biped_pin.gait.normative import gait_reference
from biped_pin.gait.reference import SetPoint
from biped_pin.gait.treadmill import BELT_STANCE_END, adapt_to_belt

PERIOD = 1.1


@pytest.fixture(scope="module")
def setting():
    bm = biped_pin.load_model()
    ref = gait_reference(bm, period=PERIOD, cycles=1)
    return bm, adapt_to_belt(bm, ref, gait_belt_speed(bm, PERIOD)).reference


def _legs(bm, side):
    return [bm.index(f"{side}_{k}") for k in ("hip", "knee", "ankle")]


def test_inertial_feedforward_is_the_references_mass_and_coriolis_torque(setting):
    bm, ref = setting
    table = feedforward_table(bm, ref, "stance+inertial", 0.0, ref.t_end)
    data = bm.model.createData()
    right = _legs(bm, "right")
    checked = {"swing": 0, "stance": 0}
    rng = np.random.default_rng(3)
    first, last = round(ref.cycle_start / TABLE_STEP), round(ref.cycle_end / TABLE_STEP)
    for k in rng.integers(first, last, 400):  # the cycles (the transitions are faded)
        t = k * TABLE_STEP
        q, v, a = (np.asarray(x, float) for x in ref(t))
        M = pin.crba(bm.model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        C = pin.computeCoriolisMatrix(bm.model, data, q, v)
        truth = M @ a + C @ v
        phase = ((t - ref.cycle_start) / PERIOD) % 1.0
        w = swing_weight(phase, BELT_STANCE_END)
        _, got = table.at(t)
        np.testing.assert_allclose(got[right], w * truth[right], rtol=1e-9, atol=1e-9)
        if BELT_STANCE_END + INERTIAL_RISE <= phase <= 1.0 - STANCE_ONSET:
            assert w == 1.0
            checked["swing"] += 1
        if phase < BELT_STANCE_END:
            assert np.all(got[right] == 0.0)
            checked["stance"] += 1
    assert min(checked.values()) > 50
    # the swing torques are real: terminal swing brakes the leg by tens of N m at the hip
    peak = np.abs(table.values[:, 1, right[0]]).max()
    assert 20.0 < peak < 200.0


def test_stance_weight_is_the_first_order_lag_step_response(setting):
    bm, ref = setting
    lag = 0.05
    table = feedforward_table(bm, ref, "stance", lag, ref.t_end)
    assert np.all(table.values[:, 1] == 0.0)  # no inertial term for "stance"
    onset = ref.cycle_start - STANCE_ONSET * PERIOD  # the right leg's
    # the lag y' = (1 - y) / T from y = 0 at the onset, RK4 with 1e-4 s steps
    h, y, t = 1e-4, 0.0, onset
    right, left = _legs(bm, "right"), _legs(bm, "left")
    for _ in range(4000):  # 0.4 s of stance
        k1 = (1 - y) / lag
        k2 = (1 - (y + 0.5 * h * k1)) / lag
        k3 = (1 - (y + 0.5 * h * k2)) / lag
        k4 = (1 - (y + h * k3)) / lag
        y += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += h
        if t < onset + TABLE_STEP:  # the drop from ~1 to 0 is interpolated over a sample
            continue
        w, _ = table.at(t)
        # linear interpolation between samples 0.25 ms apart: error <= h^2 / (8 T^2)
        assert w[right] == pytest.approx([y] * 3, abs=3e-6)
    assert y > 0.99
    # before each leg's first onset (standing, the start transition) it is built up; the
    # left's first onset is half a cycle after the right's
    assert np.all(table.at(0.0)[0] == 1.0) and np.all(table.at(onset - 0.01)[0] == 1.0)
    left_onset = onset + 0.5 * PERIOD
    w_before, _ = table.at(left_onset - 0.01)
    w_after, _ = table.at(left_onset + 0.01)
    assert np.all(w_before[left] == 1.0)
    assert w_after[left] == pytest.approx([1 - np.exp(-0.01 / lag)] * 3, abs=1e-5)
    # a synthetic contact: a constant ground force applied at the onset; the feedforward the
    # law adds is -J^T F times the lag's response (w * stance_feedforward)
    from biped_pin.control.laws import stance_feedforward

    jtf = np.linspace(-30.0, 40.0, bm.nq)  # [N m], any generalised force of a foot
    for dt in (0.0, 0.02, 0.05, 0.1):
        w, inertial = table.at(onset + dt)
        ff = w * stance_feedforward(jtf) + inertial
        expected = -jtf[right] * (1 - np.exp(-dt / lag))
        np.testing.assert_allclose(ff[right], expected, rtol=1e-5, atol=1e-9)


def test_no_schedule_without_lag_or_inertial_term(setting):
    bm, ref = setting
    assert feedforward_table(bm, ref, "stance", 0.0, 1.0) is None
    assert feedforward_table(bm, ref, "none", 0.0, 1.0) is None


def test_bad_settings_are_refused(setting):
    bm, ref = setting
    kp, kv = bandwidth_gains(bm)
    with pytest.raises(ConfigError, match="stance_lag"):
        PDGravity(kp, kv, feedforward="stance", stance_lag=-0.1).bind(bm)
    with pytest.raises(ConfigError, match="feedforward='none'"):
        PDGravity(kp, kv, stance_lag=0.05).bind(bm)
    with pytest.raises(ConfigError, match="stance_lag"):
        make_controller("pd-gravity", kp, kv, "stance", float("nan"))
    with pytest.raises(ConfigError, match="computed torque already"):
        make_controller("computed-torque", kp, kv, "stance+inertial").bind(bm)
    with pytest.raises(ConfigError, match="gait's clock"):
        feedforward_table(bm, SetPoint(bm.q_rest), "stance+inertial", 0.0, 1.0)
    env = Environment(pelvis="treadmill", foot_points=("heel", "mtp"))
    with pytest.raises(ConfigError, match="gait's clock"):
        biped_pin.simulate(bm, SetPoint(bm.q_rest), PDGravity(kp, kv, "stance", 0.05),
                           duration=0.01, environment=env)  # fmt: skip
    with pytest.raises(ConfigError, match="stance\\+inertial"):
        biped_pin.simulate(bm, ref, PDGravity(kp, kv, "stance+inertial"), duration=0.01)


_OPTIONS = [(f, 0.0) for f in FEEDFORWARDS] + [("stance", 0.05), ("stance+inertial", 0.05)]


@pytest.mark.parametrize(("feedforward", "lag"), _OPTIONS)
def test_compiled_and_pinocchio_paths_run_the_same_law(setting, feedforward, lag):
    bm, ref = setting
    kp, kv = bandwidth_gains(bm)
    env = Environment(pelvis="treadmill", belt_speed=gait_belt_speed(bm, PERIOD),
                      foot_points=("heel", "mtp"))  # fmt: skip
    law = PDGravity(kp, kv, feedforward=feedforward, stance_lag=lag)
    # 1.3 s: the start transition, the right leg's first stance onset (1.045 s), its lag
    # and its heel strike
    runs = {
        k: biped_pin.simulate(
            bm, ref, law, environment=env, duration=1.3, dt=5e-4, kernel=k, check_step=False
        )
        for k in ("pinocchio", "compiled-environment")
    }
    a, b = runs["pinocchio"], runs["compiled-environment"]
    assert b.info.kernel == "compiled-environment"
    scale = np.abs(a.tau).max()
    print(feedforward, lag, "max |tau| gap / max |tau|:", np.abs(a.tau - b.tau).max() / scale)
    np.testing.assert_allclose(b.tau, a.tau, rtol=0, atol=1e-8 * scale)
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-10)
    setting_a = a.info.environment["scenario"]
    assert setting_a["feedforward"] == feedforward
    assert setting_a["stance_lag"] == lag
    assert (
        b.info.environment["scenario"]["feedforward_schedule"] == setting_a["feedforward_schedule"]
    )


def test_energy_balances_with_the_scheduled_feedforward(setting):
    """Work of actuators (law + scheduled feedforward) + support + resistance + contact =
    change of kinetic + potential energy over 1.3 s of walking on the moving belt (through the
    right leg's first stance onset), the residual of order 4 in dt."""
    from biped_pin.environment import BodyWeightSupport, PassiveMoments

    bm, ref = setting
    kp, kv = bandwidth_gains(bm)
    env = Environment(pelvis="treadmill", belt_speed=gait_belt_speed(bm, PERIOD),
                      foot_points=("heel", "mtp"), support=BodyWeightSupport(0.3),
                      passive=PassiveMoments())  # fmt: skip
    law = PDGravity(kp, kv, feedforward="stance+inertial", stance_lag=0.05)
    residual = {}
    for dt in (5e-4, 2.5e-4, 1.25e-4):
        r = biped_pin.simulate(bm, ref, law, environment=env, duration=1.3, dt=dt,
                               check_step=False)  # fmt: skip
        w = r.environment.work[-1]
        de = (r.kinetic[-1] + r.potential[-1]) - (r.kinetic[0] + r.potential[0])
        residual[dt] = abs(w.sum() - de)
        scale = np.abs(r.environment.work).max()
    print("energy residual [J] by dt:", residual)  # 2.4e-6, 1.4e-7, 8.7e-9 of 81 J
    assert residual[1.25e-4] < 1e-8 * scale
    assert residual[2.5e-4] < residual[5e-4] / 10
    assert residual[1.25e-4] < residual[2.5e-4] / 10


def test_run_toml_sets_the_feedforward_and_its_lag():
    from biped_pin.config import RunConfig

    cfg = RunConfig.from_dict(
        {"controller": {"feedforward": "stance+inertial", "stance_lag": 0.05}}
    )
    cfg.validate()
    assert cfg.controller.stance_lag == 0.05
    assert RunConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ConfigError, match=r"\[controller\] stance_lag = -1.0"):
        RunConfig.from_dict({"controller": {"feedforward": "stance", "stance_lag": -1.0}})
