"""An explicit actuator (gear N, rotor J) adds J N^2 to the human model; motor and limb sides."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import biped_pin
from biped_pin import dynamics
from biped_pin.errors import BipedError, ConfigError
from biped_pin.gait.normative import gait_reference
from biped_pin.model.actuator import Actuator, actuators_from_dict
from biped_pin.model.joint_map import ROLES

DRIVE = Actuator(gear_ratio=100.0, rotor_inertia=5e-6, efficiency=0.8)


def test_the_shipped_biped_is_a_human_model_without_armature(human) -> None:
    np.testing.assert_array_equal(human.armature, np.zeros(6))
    assert dict(human.actuators) == {}


def test_armature_is_rotor_inertia_times_gear_ratio_squared(human, rng) -> None:
    geared = biped_pin.load_model(actuator=DRIVE)
    assert DRIVE.armature == pytest.approx(5e-6 * 100.0**2)
    assert set(geared.actuators) == set(ROLES)
    for _ in range(5):
        q = human.q_rest + rng.uniform(-0.5, 0.5, 6)
        np.testing.assert_allclose(
            dynamics.mass_matrix(geared, q) - dynamics.mass_matrix(human, q),
            np.diag(np.full(6, 0.05)),
            atol=1e-15,
        )
    assert geared.fingerprint != human.fingerprint


def test_actuator_table_by_role(human) -> None:
    ankle = Actuator(gear_ratio=50.0, rotor_inertia=4e-6)
    bm = biped_pin.load_model(actuator={"right_ankle": ankle})
    expected = np.zeros(6)
    expected[bm.index("right_ankle")] = 4e-6 * 2500.0
    np.testing.assert_allclose(bm.armature, expected)
    with pytest.raises(ConfigError, match="absent from the model"):
        biped_pin.load_robot("bolt", actuator={"right_ankle": ankle})
    with pytest.raises(ConfigError, match="not both"):
        biped_pin.load_model(actuator=ankle, armature=0.05)


def test_limb_side_torque_is_the_human_models_inverse_dynamics(human) -> None:
    """tau drives limb and rotor: tau - J N^2 qdd must equal RNEA of the rotor-less model at the
    simulated (q, v, a), and the motor's power tau/(N eta) * N v = tau v / eta when driving."""
    geared = biped_pin.load_model(actuator=DRIVE)
    ref = gait_reference(geared, cycles=1)
    result = biped_pin.simulate(geared, ref, biped_pin.PDGravity(1600.0, 80.0))
    i = result.index("right_knee")
    side = DRIVE.motor_side(result.tau[:, i], result.v[:, i], result.a[:, i])
    rnea = np.array(
        [
            pin.rnea(human.model, human.data, q, v, a)
            for q, v, a in zip(result.q, result.v, result.a, strict=True)
        ]
    )
    np.testing.assert_allclose(side.limb_torque, rnea[:, i], atol=1e-9)
    np.testing.assert_allclose(side.limb_torque + side.rotor_torque, result.tau[:, i])
    np.testing.assert_allclose(side.motor_speed, 100.0 * result.v[:, i])
    power = side.motor_torque * side.motor_speed
    tv = result.tau[:, i] * result.v[:, i]
    driving = tv >= 0
    np.testing.assert_allclose(power[driving], tv[driving] / 0.8, rtol=1e-12)
    np.testing.assert_allclose(power[~driving], tv[~driving] * 0.8, rtol=1e-12)
    assert side.torque_fraction is None and side.speed_fraction is None


def test_limits_are_reported_as_fractions() -> None:
    act = Actuator(gear_ratio=10.0, rotor_inertia=1e-5, torque_limit=2.0, speed_limit=100.0)
    side = act.motor_side(np.array([30.0, -30.0]), np.array([5.0, 5.0]), np.zeros(2))
    np.testing.assert_allclose(side.torque_fraction, [1.5, 1.5])
    np.testing.assert_allclose(side.speed_fraction, [0.5, 0.5])


def test_round_trip_through_a_table() -> None:
    act = Actuator(gear_ratio=80, rotor_inertia=1e-5, speed_limit=500)
    assert Actuator.from_dict(act.to_dict()) == act
    assert actuators_from_dict({"right_hip": act.to_dict()}) == {"right_hip": act}
    assert act.gear_ratio == 80.0 and isinstance(act.gear_ratio, float)


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"gear_ratio": 0.0, "rotor_inertia": 1e-6}, "gear_ratio 0.0 must be finite and > 0"),
        ({"gear_ratio": 100.0, "rotor_inertia": -1e-6}, "rotor_inertia -1e-06 must be"),
        ({"gear_ratio": float("nan"), "rotor_inertia": 1e-6}, "gear_ratio nan"),
        ({"gear_ratio": 100.0, "rotor_inertia": 1e-6, "efficiency": 1.5}, "in (0, 1]"),
        ({"gear_ratio": True, "rotor_inertia": 1e-6}, "gear_ratio True must be a number"),
        ({"gear_ratio": 100.0, "rotor_inertia": 1e-6, "torque_limit": 0.0}, "torque_limit 0.0"),
    ],
)
def test_bad_actuator_is_one_clear_error(kwargs, words) -> None:
    with pytest.raises(ConfigError) as info:
        Actuator(**kwargs)
    assert words in str(info.value)
    assert isinstance(info.value, BipedError)


def test_from_dict_names_missing_and_unknown_keys() -> None:
    with pytest.raises(
        ConfigError, match=r"unknown key\(s\) \['ratio'\], missing \['gear_ratio'\]"
    ):
        Actuator.from_dict({"ratio": 100.0, "rotor_inertia": 1e-6})
