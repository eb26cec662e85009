"""Scenarios and the environment's generalised forces, against mechanics.

Truth: Winter 2009 fractions (HAT mass and centre of mass); the fixed-base model's dynamics;
the contact potential U = sum k d^(n+1) / (n+1) (tau = -dU/dq by finite differences);
virtual power; the centre-of-pressure moment balance; static equilibrium of the standing
biped on the treadmill (vertical force balance and J^T F + gravity at the joints).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import biped_pin
from biped_pin.environment.belt import belt_speed, gait_belt_speed, stride_length
from biped_pin.environment.contact import FOOT_GROUND, ContactLaw
from biped_pin.environment.forces import (
    BodyWeightSupport,
    Environment,
    GuidanceSpring,
    environment_forces,
)
from biped_pin.environment.scenario import build_scenario, foot_contact_points
from biped_pin.environment.standing import critical_damping, hold_pose
from biped_pin.errors import ConfigError

D = math.pi / 180.0
FRICTIONLESS = ContactLaw(dissipation=0.0, mu_static=0.0, mu_dynamic=0.0, mu_viscous=0.0)


@pytest.fixture(scope="module")
def bm():
    return biped_pin.load_model()


@pytest.fixture(scope="module")
def crouch(bm):
    """Hip and knee flexed 10 / 20 deg, ankle dorsiflexed 10 deg: the foot stays flat."""
    angles = {"hip": 10 * D, "knee": 20 * D, "ankle": 10 * D}
    return bm.anatomical_to_q({f"{s}_{j}": a for s in ("right", "left") for j, a in angles.items()})


@pytest.mark.parametrize("pelvis", ["treadmill", "planar"])
def test_the_hat_rides_on_the_pelvis_with_winter_fractions(bm, pelvis):
    scn = build_scenario(bm, pelvis)
    total = sum(i.mass for i in scn.model.inertias)
    legs = sum(i.mass for i in bm.model.inertias)
    assert legs == pytest.approx(0.322 * 75.0, rel=1e-12)  # shipped 75 kg subject
    assert total == pytest.approx(75.0, rel=1e-12)
    assert scn.hat_mass == pytest.approx(0.678 * 75.0, rel=1e-12)
    assert scn.weight == pytest.approx(75.0 * 9.81, rel=1e-12)
    # the whole-body centre of mass: legs (from the fixed model) + HAT 0.626 x 0.288 H above
    q = scn.q_from_legs(bm.q_rest)
    com = pin.centerOfMass(scn.model, scn.data, q)
    legs_com = pin.centerOfMass(bm.model, bm.model.createData(), bm.q_rest)
    hat_z = 0.626 * (0.818 - 0.530) * 1.75
    expected = (legs * legs_com + 0.678 * 75.0 * np.array([0.0, 0.0, hat_z])) / 75.0
    assert com == pytest.approx(expected, abs=1e-12)
    # a model without a Subject: mass and height inferred from the legs (Winter 0.322, 0.491)
    import dataclasses

    bare = build_scenario(dataclasses.replace(bm, subject=None), pelvis)
    assert bare.body_mass == pytest.approx(75.0, rel=1e-12)
    assert pin.centerOfMass(bare.model, bare.data, q) == pytest.approx(expected, abs=1e-12)
    # a 50 kg, 1.55 m subject: legs and HAT scale together, the weight stays right
    small = build_scenario(biped_pin.load_model(subject=biped_pin.Subject(50.0, 1.55)), pelvis)
    assert small.body_mass == pytest.approx(50.0, rel=1e-12)
    assert small.hat_mass == pytest.approx(0.678 * 50.0, rel=1e-12)


def test_fixed_mode_has_exactly_the_models_dynamics(bm):
    scn = build_scenario(bm, "fixed")
    rng = np.random.default_rng(0)
    d0 = bm.model.createData()
    for _ in range(5):
        q, v = rng.normal(size=bm.nq), rng.normal(size=bm.nq)
        assert np.array_equal(pin.crba(scn.model, scn.data, q), pin.crba(bm.model, d0, q))
        assert np.array_equal(
            pin.nonLinearEffects(scn.model, scn.data, q, v),
            pin.nonLinearEffects(bm.model, d0, q, v),
        )


def test_treadmill_mode_adds_only_the_vertical_pelvis(bm):
    scn = build_scenario(bm, "treadmill")
    rng = np.random.default_rng(1)
    legs = scn.leg_indices
    iz = scn.index("pelvis_z")
    d0 = bm.model.createData()
    for _ in range(5):
        q_legs = rng.normal(size=bm.nq)
        q = scn.q_from_legs(q_legs, (rng.normal(),))
        m = pin.crba(scn.model, scn.data, q)
        m = np.triu(m) + np.triu(m, 1).T
        m0 = pin.crba(bm.model, d0, q_legs)
        m0 = np.triu(m0) + np.triu(m0, 1).T
        assert m[np.ix_(legs, legs)] == pytest.approx(m0, abs=1e-12)
        assert m[iz, iz] == pytest.approx(75.0, rel=1e-12)
        g = pin.computeGeneralizedGravity(scn.model, scn.data, q)
        assert g[iz] == pytest.approx(scn.weight, rel=1e-12)
        assert g[legs] == pytest.approx(pin.computeGeneralizedGravity(bm.model, d0, q_legs))


def test_contact_forces_are_minus_the_gradient_of_the_contact_potential(bm):
    scn = build_scenario(bm, "planar")
    env = Environment(contact=FRICTIONLESS)
    rng = np.random.default_rng(2)
    q0 = scn.q_from_legs(bm.q_rest + rng.normal(scale=0.05, size=bm.nq), (0.01, -0.01, 0.02))

    def potential(q):
        pin.framesForwardKinematics(scn.model, scn.data, q)
        u = 0.0
        for cp, f in zip(scn.contacts, scn.contact_frames, strict=True):
            d = max(scn.ground_z - scn.data.oMf[f].translation[2], 0.0)
            u += FRICTIONLESS.stiffness_of(cp.kind) * d**2.5 / 2.5
        return u

    tau = environment_forces(scn, env, q0, np.zeros(scn.nv)).contact
    h = 1e-7
    grad = np.array(
        [(potential(q0 + h * e) - potential(q0 - h * e)) / (2 * h) for e in np.eye(scn.nv)]
    )
    assert np.count_nonzero(tau) > 3
    assert tau == pytest.approx(-grad, rel=1e-6, abs=1e-6)


def test_contact_generalised_force_does_the_points_power(bm):
    scn = build_scenario(bm, "planar")
    env = Environment(belt_speed=0.0)
    rng = np.random.default_rng(4)
    q = scn.q_from_legs(bm.q_rest, (0.0, -0.005, 0.0))
    for _ in range(5):
        v = rng.normal(scale=0.3, size=scn.nv)
        f = environment_forces(scn, env, q, v)
        assert np.abs(f.point_forces[:, 0]).max() > 1.0  # friction active
        assert f.contact @ v == pytest.approx(f.contact_power, rel=1e-12)


def test_centre_of_pressure_of_a_flat_foot_is_the_stiffness_weighted_point(bm):
    scn = build_scenario(bm, "treadmill")
    depth = 0.004
    q = scn.q_from_legs(bm.q_rest, (-depth,))
    f = environment_forces(scn, Environment(), q, np.zeros(scn.nv))
    pin.framesForwardKinematics(scn.model, scn.data, q)
    for side in ("right", "left"):
        rows = [i for i, cp in enumerate(scn.contacts) if cp.side == side]
        k = np.array([FOOT_GROUND.stiffness_of(scn.contacts[i].kind) for i in rows])
        y = np.array([scn.data.oMf[scn.contact_frames[i]].translation[1] for i in rows])
        z = np.array([scn.data.oMf[scn.contact_frames[i]].translation[2] for i in rows])
        assert z == pytest.approx(scn.ground_z - depth, abs=1e-12)  # a flat sole
        r = f.reactions[side]
        assert r.fz == pytest.approx(k.sum() * depth**1.5, rel=1e-9)
        assert r.fy == 0.0
        assert r.cop_y == pytest.approx(np.sum(k * y) / k.sum(), rel=1e-9)


def test_centre_of_pressure_carries_no_moment_with_friction(bm):
    scn = build_scenario(bm, "planar")
    q = scn.q_from_legs(bm.q_rest, (0.0, -0.006, 0.03))  # pitched: unequal depths
    v = np.zeros(scn.nv)
    env = Environment(belt_speed=1.1)
    f = environment_forces(scn, env, q, v)
    pin.framesForwardKinematics(scn.model, scn.data, q)
    for side in ("right", "left"):
        rows = [i for i, cp in enumerate(scn.contacts) if cp.side == side]
        r = f.reactions[side]
        assert r.fy < 0.0  # belt drags the resting foot backwards
        moment = 0.0
        for i in rows:
            p = scn.data.oMf[scn.contact_frames[i]].translation
            arm = np.array([0.0, p[1] - r.cop_y, p[2] - scn.ground_z])
            moment += np.cross(arm, [0.0, *f.point_forces[i]])[0]
        assert abs(moment) < 1e-9 * r.fz


@pytest.mark.parametrize(
    "support",
    [BodyWeightSupport(0.0), BodyWeightSupport(0.3), BodyWeightSupport(0.6),
     BodyWeightSupport(0.3, stiffness=5000.0)],
)  # fmt: skip
def test_standing_on_the_stopped_treadmill_balances_weight_and_joint_torques(bm, crouch, support):
    scn = build_scenario(bm, "treadmill", stance=crouch)
    env = Environment(support=support)
    kv = critical_damping(scn, 1600.0, crouch)
    res = hold_pose(scn, env, crouch, kp=1600.0, kv=kv, duration=1.5, dt=5e-4)
    fz = sum(r.fz for r in res.forces.reactions.values())
    if support.stiffness == 0.0:
        assert fz == pytest.approx((1.0 - support.fraction) * scn.weight, rel=5e-3)
    assert fz + res.forces.support_force == pytest.approx(scn.weight, rel=5e-3)
    # static balance at the joints: actuator = gravity - J^T F (contact), per leg joint
    legs = scn.leg_indices
    g = pin.computeGeneralizedGravity(scn.model, scn.data, res.q)
    balance = g[legs] - res.forces.contact[legs]
    assert res.actuator[legs] == pytest.approx(balance, abs=5e-3 * np.abs(balance).max())
    assert np.abs(res.forces.contact[legs]).max() > 5.0  # the ground carries real load


def test_standing_with_a_free_pelvis_balances_forces_and_moments(bm, crouch):
    # planar pelvis (y, z, tilt) held only by 30 % support and a horizontal guidance spring:
    # once settled, the external forces (contact points, support, guidance, weight at the
    # whole-body centre of mass, HAT included) have zero resultant and zero moment
    scn = build_scenario(bm, "planar", stance=crouch)
    env = Environment(support=BodyWeightSupport(0.3), guidance=GuidanceSpring(2000.0, 300.0))
    kv = critical_damping(scn, 1600.0, crouch)
    res = hold_pose(scn, env, crouch, kp=1600.0, kv=kv, duration=4.0, dt=5e-4)
    f = res.forces
    pin.framesForwardKinematics(scn.model, scn.data, res.q)
    com = pin.centerOfMass(scn.model, scn.data, res.q)
    ground = np.array([0.0, 0.0, scn.ground_z])
    pelvis = np.array([0.0, res.q[scn.index("pelvis_y")], res.q[scn.index("pelvis_z")]])
    forces = [(scn.data.oMf[fr].translation, np.array([0.0, *f.point_forces[i]]))
              for i, fr in enumerate(scn.contact_frames)]  # fmt: skip
    pull = f.support[[scn.index("pelvis_y"), scn.index("pelvis_z")]]
    forces.append((pelvis, np.array([0.0, *pull])))
    forces.append((com, np.array([0.0, 0.0, -scn.weight])))
    resultant = sum(force for _, force in forces)
    moment = sum(np.cross(p - ground, force)[0] for p, force in forces)
    assert abs(pull[0]) > 5.0  # the guidance spring does hold the pelvis
    assert np.abs(resultant).max() < 5e-3 * scn.weight
    assert abs(moment) < 5e-3 * scn.weight * 0.152 * 1.75  # foot length as the lever


def test_support_spring_carries_its_fraction_at_the_reference_and_never_pushes(bm):
    scn = build_scenario(bm, "treadmill")
    env = Environment(contact=None, support=BodyWeightSupport(0.3, stiffness=4000.0, z_ref=0.0))
    iz = scn.index("pelvis_z")
    w = 0.3 * scn.weight
    for z, lift in ((0.0, w), (-0.02, w + 80.0), (0.02, w - 80.0), (1.0, 0.0)):
        f = environment_forces(scn, env, scn.q_from_legs(bm.q_rest, (z,)), np.zeros(scn.nv))
        assert f.support_force == pytest.approx(lift)
        assert f.support[iz] == pytest.approx(lift)
        assert np.count_nonzero(f.support) == (1 if lift else 0)


def test_guidance_spring_pulls_the_pelvis_back(bm):
    scn = build_scenario(bm, "planar")
    env = Environment(contact=None, guidance=GuidanceSpring(stiffness=800.0, damping=50.0))
    q = scn.q_from_legs(bm.q_rest, (0.05, 0.0, 0.0))
    v = np.zeros(scn.nv)
    v[scn.index("pelvis_y")] = 0.2
    f = environment_forces(scn, env, q, v)
    assert f.support[scn.index("pelvis_y")] == pytest.approx(-800.0 * 0.05 - 50.0 * 0.2)


def test_the_winter_foot_gives_three_contact_points_on_a_flat_sole(bm):
    points = foot_contact_points(bm)
    assert [(p.side, p.kind, p.frame) for p in points] == [
        (s, k, f"{s}_{k}") for s in ("right", "left") for k in ("heel", "mtp", "toe")
    ]
    scn = build_scenario(bm, "treadmill")
    pin.framesForwardKinematics(scn.model, scn.data, scn.q_from_legs(bm.q_rest))
    ys = [scn.data.oMf[f].translation[1] for f in scn.contact_frames[:3]]
    zs = [scn.data.oMf[f].translation[2] for f in scn.contact_frames]
    assert ys[0] < 0.0 < ys[1] < ys[2]  # heel behind the ankle, metatarsal head, toe ahead
    assert zs == pytest.approx([scn.ground_z] * 6, abs=1e-12)  # standing: flat on the belt


def test_a_model_without_sole_frames_gets_a_point_foot():
    bolt = biped_pin.load_robot("bolt")  # spherical feet, no ankles
    assert [(p.side, p.kind, p.frame) for p in foot_contact_points(bolt)] == [
        ("right", "sole", "FR_FOOT"), ("left", "sole", "FL_FOOT"),
    ]  # fmt: skip
    scn = build_scenario(bolt, "fixed")
    assert len(scn.contact_frames) == 2


def test_belt_speed_is_stride_over_period():
    assert belt_speed(1.43, 1.1) == pytest.approx(1.3)
    with pytest.raises(ConfigError, match="period"):
        belt_speed(1.4, 0.0)


def test_stride_length_is_two_steps_between_the_ankles_at_heel_strike(bm):
    # by hand for the planar legs: ankle y = l1 sin(h) - l2 sin(k - h) (knee q = -flexion),
    # at 0 % (right) and 50 % (left) of each table; thigh 0.245 H, shank 0.246 H
    from biped_pin.gait.tables import gait_sources, load_gait_table

    l1, l2 = 0.245 * 1.75, 0.246 * 1.75
    strides = []
    for source in gait_sources():
        t = load_gait_table(source)
        h, k = np.radians(t.hip), np.radians(t.knee)
        y = l1 * np.sin(h) - l2 * np.sin(k - h)
        strides.append(stride_length(bm, source))
        assert strides[-1] == pytest.approx(2.0 * (y[0] - y[25]), rel=1e-12)
    # the three normative tables agree on the step: 1.27 m +- 1 %, 1.15 m/s at 1.1 s
    assert np.ptp(strides) < 0.01 * np.mean(strides)
    assert gait_belt_speed(bm, 1.1) == pytest.approx(strides[0] / 1.1, rel=1e-12)
    assert 1.0 < gait_belt_speed(bm, 1.1) < 1.4


@pytest.mark.parametrize(
    ("pelvis", "env", "match"),
    [
        ("fixed", Environment(support=BodyWeightSupport(0.3)), "free pelvis"),
        ("treadmill", Environment(guidance=GuidanceSpring(100.0)), "planar"),
    ],
)
def test_support_and_guidance_need_a_free_pelvis(bm, pelvis, env, match):
    scn = build_scenario(bm, pelvis)
    with pytest.raises(ConfigError, match=match):
        environment_forces(scn, env, scn.q_from_legs(bm.q_rest), np.zeros(scn.nv))


def test_bad_scenario_inputs_name_the_value(bm):
    with pytest.raises(ConfigError, match="'hanging'"):
        build_scenario(bm, "hanging")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="10"):
        build_scenario(bm, "treadmill", body_mass=10.0)
    with pytest.raises(ConfigError, match=r"1\.2"):
        BodyWeightSupport(1.2)
    with pytest.raises(ConfigError, match="z_ref"):
        BodyWeightSupport(0.3, z_ref=math.inf)
    with pytest.raises(ConfigError, match="belt speed"):
        Environment(belt_speed=math.nan)
    with pytest.raises(ConfigError, match="guidance damping"):
        GuidanceSpring(100.0, damping=-1.0)
    assert Environment(belt_speed=-1.0).belt_speed == -1.0  # a belt may run backwards
