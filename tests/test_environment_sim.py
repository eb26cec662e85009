"""``simulate(..., environment=...)``: the biped on the treadmill, checked against physics.

Truths: the static balance of a standing body (vertical forces = weight, joint torques = g - J^T
F from Pinocchio's gravity and frame Jacobians with the Hunt-Crossley law evaluated by hand);
the work-energy theorem (the work of every force = change of the whole body's mechanical
energy, converging with dt; the contact never returns more than it stored); the paper's run
unchanged bit for bit; the fixed pelvis with passive moments = the Pinocchio path with the same
moments written into a custom law; the npz/CSV round trip.
"""

from __future__ import annotations

import csv
import math

import numpy as np
import pinocchio as pin
import pytest

import biped_pin
from biped_pin.control.laws import ComputedTorque, PDGravity
from biped_pin.control.lyapunov import lyapunov_certificate
from biped_pin.environment import (
    FOOT_GROUND,
    BodyWeightSupport,
    Environment,
    PassiveMoments,
    build_scenario,
    critical_damping,
)
from biped_pin.environment.resistance import riener_edrich
from biped_pin.errors import ConfigError, ResultsFileError, StepSizeError
from biped_pin.gait.normative import gait_reference
from biped_pin.sim.environment_record import WORK_TERMS
from biped_pin.sim.result import SimulationResult

KP = 1600.0  # [N m/rad] a stiff exoskeleton joint; Kv critically damped per joint


@pytest.fixture(scope="module")
def bm():
    return biped_pin.load_model()


def _gains(bm, kp=KP, pose=None):
    scn = build_scenario(bm, "treadmill")
    kv = critical_damping(scn, kp, bm.q_rest if pose is None else pose)
    return {r: kv[r] for r in bm.roles}


def _stand(bm, support, duration=1.5, **env):
    e = Environment(pelvis="treadmill", support=BodyWeightSupport(support), **env)
    return biped_pin.simulate(
        bm, bm.q_rest, PDGravity(KP, _gains(bm)), duration=duration, environment=e
    )


def _static_balance(bm, result):
    """Pinocchio's g of the scenario and J^T F of the contact forces written out by hand
    (Hunt-Crossley normal force, Hollars friction against the stopped belt, from the points'
    Pinocchio velocities) at the final state: the actuator torque that holds the legs [N m]
    and the total F_z [N]. The regularised friction lets a loaded foot creep, so the slip is
    small but not zero."""
    scn = build_scenario(bm, "treadmill")
    q = scn.q_from_legs(result.q[-1], tuple(result.environment.root_q[-1]))
    v = np.zeros(scn.nv)
    v[: len(scn.root_names)] = result.environment.root_v[-1]
    v[scn.leg_indices] = result.v[-1]
    model, data = scn.model, scn.data
    pin.forwardKinematics(model, data, q, v)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    g = pin.computeGeneralizedGravity(model, data, q)
    law = FOOT_GROUND
    world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    jtf = np.zeros(scn.nv)
    total = 0.0
    for cp, frame in zip(scn.contacts, scn.contact_frames, strict=True):
        depth = scn.ground_z - data.oMf[frame].translation[2]
        if depth <= 0.0:
            continue
        vel = pin.getFrameVelocity(model, data, frame, world).linear
        k = law.heel_stiffness if cp.kind == "heel" else law.forefoot_stiffness
        fz = k * depth**1.5 * (1.0 + 1.5 * law.dissipation * (-vel[2]))
        slip = vel[1]
        r = abs(slip) / law.transition_velocity
        mu = min(r, 1.0) * (law.mu_dynamic + 2 * (law.mu_static - law.mu_dynamic) / (1 + r * r))
        fy = -math.copysign(fz * (mu + law.mu_viscous * abs(slip)), slip)
        jac = pin.getFrameJacobian(model, data, frame, world)
        jtf += jac[1] * fy + jac[2] * fz
        total += fz
    legs = scn.leg_indices
    return (g - jtf)[legs], total, scn.weight


@pytest.mark.parametrize("support", [0.0, 0.3, 0.6])
def test_standing_on_the_stopped_belt_balances_weight_and_torques(bm, support):
    r = _stand(bm, support)
    rec = r.environment
    weight = rec.body_weight
    assert weight == pytest.approx(75.0 * 9.81, rel=1e-12)
    fz = rec.vertical_total[-1]
    assert fz == pytest.approx((1.0 - support) * weight, rel=5e-3)
    assert rec.support[-1] == pytest.approx(support * weight, rel=1e-12)
    tau, fz_hand, _ = _static_balance(bm, r)
    assert fz_hand == pytest.approx(fz, rel=5e-3)
    scale = np.abs(tau).max()
    np.testing.assert_allclose(r.tau[-1], tau, atol=5e-3 * scale)
    # the pelvis sank onto the belt and stays there; the run is marked
    assert np.abs(rec.root_v[-1]).max() < 1e-3
    assert r.info.environment["pelvis"] == "treadmill"
    assert not r.info.lyapunov_applies and any("Lyapunov" in n for n in r.info.notes)


def test_computed_torque_with_stance_feedforward_holds_the_static_balance(bm):
    """Computed torque (legs' M, C, g) + the stance feedforward: the leg error obeys
    e'' + Kv e' + Kp e = (pelvis coupling), so standing still it settles on q_rest exactly
    and its torque is the static g - J^T F."""
    e = Environment(pelvis="treadmill", support=BodyWeightSupport(0.3))
    ctrl = ComputedTorque(400.0, 40.0, feedforward="stance")
    r = biped_pin.simulate(bm, bm.q_rest, ctrl, duration=1.0, environment=e)
    tau, fz_hand, weight = _static_balance(bm, r)
    assert r.environment.vertical_total[-1] == pytest.approx(0.7 * weight, rel=5e-3)
    assert fz_hand == pytest.approx(0.7 * weight, rel=5e-3)
    np.testing.assert_allclose(r.tau[-1], tau, atol=5e-3 * np.abs(tau).max())
    assert np.abs(r.error[-1]).max() < 1e-6  # the stance loads do not bend the legs


def test_standing_feet_share_the_load_and_cop_lies_under_the_foot(bm):
    r = _stand(bm, 0.0, duration=1.0)
    fy_r, fz_r, cop_r = r.environment.foot("right")
    fy_l, fz_l, cop_l = r.environment.foot("left")
    # symmetric pose, symmetric load
    assert fz_r[-1] == pytest.approx(fz_l[-1], rel=1e-9)
    assert fy_r[-1] == pytest.approx(fy_l[-1], rel=1e-6, abs=1e-9)
    assert cop_r[-1] == pytest.approx(cop_l[-1], rel=1e-9)
    scn = build_scenario(bm, "treadmill")
    pin.framesForwardKinematics(scn.model, scn.data, scn.q_from_legs(r.q[-1]))
    ys = [scn.data.oMf[f].translation[1] for f in scn.contact_frames[:3]]
    assert min(ys) < cop_r[-1] < max(ys)


def test_energy_of_every_force_balances_and_converges_with_dt(bm):
    """Work of actuators + support + resistance + contact = change of kinetic + potential
    energy; residual shrinks with dt (RK4 with the work integrated by its own stages)."""
    ref = gait_reference(bm, period=1.1, cycles=1)
    env = Environment(pelvis="treadmill", support=BodyWeightSupport(0.3), passive=PassiveMoments())
    ctrl = PDGravity(KP, _gains(bm), feedforward="stance")
    residual = {}
    for dt in (5e-4, 2.5e-4, 1.25e-4):
        r = biped_pin.simulate(bm, ref, ctrl, duration=0.6, dt=dt, environment=env)
        w = r.environment.work[-1]
        de = (r.kinetic[-1] + r.potential[-1]) - (r.kinetic[0] + r.potential[0])
        residual[dt] = abs(w.sum() - de)
        scale = np.abs(r.environment.work).max()
        # contact dissipation = -(contact work + change of stored elastic energy) >= 0, never
        # decreasing: the contact never gives back more than it stored (belt stopped)
        dissipated = -(r.environment.work[:, 3] + r.environment.contact_energy
                       - r.environment.contact_energy[0])  # fmt: skip
        assert dissipated[-1] > 0.0
        assert np.diff(dissipated).min() > -1e-6 * scale
    print("energy residual [J] by dt:", residual)
    assert residual[1.25e-4] < 1e-4 * scale
    assert residual[2.5e-4] < residual[5e-4] / 4
    assert residual[1.25e-4] < residual[2.5e-4] / 4


def test_fixed_environment_without_forces_is_the_papers_run_bit_for_bit(bm):
    ref = gait_reference(bm, period=1.1, cycles=1)
    kp, kv = 900.0, _gains(bm, 900.0)
    for kernel in ("auto", "pinocchio"):
        base = biped_pin.simulate(bm, ref, PDGravity(kp, kv), duration=0.5, kernel=kernel)
        none = biped_pin.simulate(
            bm, ref, PDGravity(kp, kv), duration=0.5, kernel=kernel, environment=None
        )
        empty = biped_pin.simulate(
            bm, ref, PDGravity(kp, kv), duration=0.5, kernel=kernel,
            environment=Environment(pelvis="fixed", contact=None), dt=1e-3,
        )  # fmt: skip
        for other in (none, empty):
            assert other.environment is None and other.info.environment is None
            assert other.info.kernel == base.info.kernel
            for key in ("t", "q", "v", "a", "tau", "V", "Vdot", "kinetic", "potential"):
                assert np.array_equal(getattr(base, key), getattr(other, key)), key
        assert lyapunov_certificate(base).applies


def test_fixed_pelvis_with_passive_moments_equals_the_same_law_written_by_hand(bm):
    """The environment path (fixed pelvis, no contact, Riener & Edrich moments) against the
    general Pinocchio path with the passive moments added inside a custom torque law."""
    ref = gait_reference(bm, period=1.1, cycles=1)
    kv = _gains(bm, 900.0)
    env = Environment(pelvis="fixed", contact=None, passive=PassiveMoments())
    with_env = biped_pin.simulate(
        bm, ref, PDGravity(900.0, kv), duration=0.4, dt=5e-4, environment=env
    )
    bound = PDGravity(900.0, kv).bind(bm)
    roles = bm.roles

    def law(t, q, v, qd, vd, ad):
        tau = np.array(bound(t, q, v, qd, vd, ad))
        for side in ("right", "left"):
            names = [f"{side}_{j}" for j in ("hip", "knee", "ankle")]
            anat = [roles[n].sign * (q[roles[n].index] - roles[n].offset) for n in names]
            for n, m in zip(names, riener_edrich(*anat), strict=True):
                tau[roles[n].index] += roles[n].sign * m
        return tau

    by_hand = biped_pin.simulate(bm, ref, law, duration=0.4, dt=5e-4, kernel="pinocchio")
    np.testing.assert_allclose(with_env.q, by_hand.q, rtol=0, atol=1e-11)
    np.testing.assert_allclose(with_env.v, by_hand.v, rtol=0, atol=1e-9)
    # the record: no root, no ground reaction, the passive work is the resistance column
    assert with_env.environment.root_q.shape == (len(with_env.t), 0)
    assert not with_env.environment.grf_fz.any()


def test_result_file_round_trip_keeps_the_environment_record(bm, tmp_path):
    r = _stand(bm, 0.3, duration=0.1)
    back = SimulationResult.from_npz(r.to_npz(tmp_path / "r.npz"))
    for key in ("root_q", "root_v", "grf_fy", "grf_fz", "cop_y", "support", "work"):
        assert np.array_equal(getattr(r.environment, key), getattr(back.environment, key), True)
    assert back.info.environment == r.info.environment
    assert back.info.notes == r.info.notes
    assert not lyapunov_certificate(back).certified
    text = back.summary().to_text()
    assert "pelvis treadmill" in text and "body-weight support: 30 % (constant)" in text
    assert "Lyapunov certificate of eq. 29 does not hold" in text
    path = r.to_csv(tmp_path / "r.csv")
    with open(path) as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    col = header.index("grf_fz:right [N]")
    assert float(rows[-1][col]) == pytest.approx(r.environment.grf_fz[-1, 0], rel=1e-9)
    assert "root:pelvis_z [m]" in header and "support [N]" in header
    assert [h for h in header if h.startswith("work:")] == [f"work:{w} [J]" for w in WORK_TERMS]


def test_contact_step_check_refuses_an_unstable_step(bm):
    """Standing without the stance feedforward, the light foot (0.010 kg m^2) on the contact's
    damping and friction: RK4 at 1 ms is refused (measured divergent), 0.5 ms is the default."""
    env = Environment(pelvis="treadmill")
    with pytest.raises(StepSizeError, match="largest stable step"):
        biped_pin.simulate(bm, bm.q_rest, PDGravity(KP, _gains(bm)), duration=0.2, dt=1e-3,
                           environment=env)  # fmt: skip
    r = biped_pin.simulate(bm, bm.q_rest, PDGravity(KP, _gains(bm)), duration=0.05,
                           environment=env)  # fmt: skip
    assert r.info.dt == 5e-4


def test_bad_environment_runs_are_refused_with_the_fix(bm):
    ctrl = PDGravity(KP, _gains(bm))
    paper = biped_pin.simulate(bm, bm.q_rest, ctrl, duration=0.01)
    with pytest.raises(ResultsFileError, match="no environment"):
        paper.gait_events()
    with pytest.raises(ConfigError, match="free pelvis"):
        biped_pin.simulate(bm, bm.q_rest, ctrl, duration=0.01,
                           environment=Environment(support=BodyWeightSupport(0.3)))  # fmt: skip
    with pytest.raises(ConfigError, match="no environment with foot contact"):
        biped_pin.simulate(bm, bm.q_rest, PDGravity(KP, _gains(bm), feedforward="stance"),
                           duration=0.01)  # fmt: skip
    with pytest.raises(ConfigError, match="rk4 and continuous"):
        biped_pin.simulate(bm, bm.q_rest, ctrl, duration=0.01, integrator="rk45",
                           environment=Environment(pelvis="treadmill"))  # fmt: skip
    with pytest.raises(ConfigError, match="does not run environments"):
        biped_pin.simulate(bm, bm.q_rest, ctrl, duration=0.01, kernel="compiled",
                           environment=Environment(pelvis="treadmill"))  # fmt: skip
    with pytest.raises(ConfigError, match="feedforward"):
        PDGravity(KP, _gains(bm), feedforward="inverse").bind(bm)
    with pytest.raises(ConfigError, match="pelvis mode"):
        Environment(pelvis="hanging")
    with pytest.raises(ConfigError, match="Environment"):
        biped_pin.simulate(bm, bm.q_rest, ctrl, duration=0.01, environment="treadmill")


def test_initial_pelvis_height_is_the_static_balance(bm):
    """At t = 0 (legs at rest) the vertical forces balance: the contact carries the weight."""
    r = _stand(bm, 0.0, duration=0.01)
    rec = r.environment
    assert rec.vertical_total[0] == pytest.approx(rec.body_weight, rel=1e-9)
    z0 = rec.root("pelvis_z")[0]
    assert -0.02 < z0 < 0.0
    assert math.isfinite(z0)


def test_pelvis_tilt_guidance_and_foot_points(bm):
    from biped_pin.environment import GuidanceSpring, environment_forces

    scn = build_scenario(bm, "planar", points=("heel", "mtp"))
    assert [c.kind for c in scn.contacts] == ["heel", "mtp"] * 2
    env = Environment(
        pelvis="planar", contact=None, guidance=GuidanceSpring(100.0, 10.0, 2e3, 50.0)
    )
    q = scn.q_from_legs(bm.q_rest, (0.02, 0.0, 0.05))
    v = np.zeros(scn.nv)
    v[scn.index("pelvis_tilt")] = 0.2
    v[scn.index("pelvis_y")] = -0.1
    f = environment_forces(scn, env, q, v)
    assert f.support[scn.index("pelvis_tilt")] == pytest.approx(-2e3 * 0.05 - 50.0 * 0.2, rel=1e-14)
    assert f.support[scn.index("pelvis_y")] == pytest.approx(-100.0 * 0.02 + 10.0 * 0.1, rel=1e-14)
    with pytest.raises(ConfigError, match="heel"):
        Environment(foot_points=("toe",))
