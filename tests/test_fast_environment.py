"""The compiled environment kernel (biped_pin.fast.environment) against Pinocchio and the
Python environment: accelerations = pin.aba(tau + environment_forces(...).total) on every
option, gravity and energies, a closed-loop run = the Python RK4 of hold_pose, statics."""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

import biped_pin
from biped_pin.control import PDGravity
from biped_pin.environment import (
    BodyWeightSupport,
    Environment,
    GuidanceSpring,
    JointFriction,
    PassiveMoments,
    Spasticity,
    build_scenario,
    environment_forces,
    hold_pose,
)
from biped_pin.fast import _env_loop, _sagittal, single, structs
from biped_pin.fast import environment as fe
from biped_pin.fast import kernel as kn
from biped_pin.joint_map import SIDES
from biped_pin.reference import SetPoint

GEARED = biped_pin.Actuator(100.0, 5e-6)  # 0.05 kg m^2 reflected: RK4 holds contact at 1 ms


@pytest.fixture(scope="module")
def bm() -> Any:
    return biped_pin.load_model(actuator=GEARED)


RESISTANCE: dict[str, dict[str, Any]] = {
    "none": {},
    "passive": {"passive": PassiveMoments(1.3)},
    "friction": {"friction": JointFriction(0.8, 1.5, 0.05)},
    "spasticity": {"spasticity": Spasticity(3.0, 0.4, ["right_knee", "left_ankle"])},
    "spasticity+": {"spasticity": Spasticity(2.0, 0.1, ["right_ankle"], "positive")},
    "all": {
        "passive": PassiveMoments(),
        "friction": JointFriction(0.5, 1.0),
        "spasticity": Spasticity(2.0, 0.5, ["right_knee", "left_knee"], "negative"),
    },
}
SUPPORT = {
    "none": None,
    "force": BodyWeightSupport(0.3),
    "spring": BodyWeightSupport(0.6, 2000.0, 0.01),
}
CASES = [
    (mode, contact, res, sup)
    for mode, contact, res, sup in itertools.product(
        ("treadmill", "planar"), (True, False), RESISTANCE, SUPPORT
    )
    if contact or res in ("none", "all")
]


def _env(mode: str, contact: bool, res: str, sup: str) -> Environment:
    extra: dict[str, Any] = dict(RESISTANCE[res])
    if mode == "planar" and sup != "none":
        extra["guidance"] = GuidanceSpring(400.0, 30.0)
    if not contact:
        extra["contact"] = None
    return Environment(belt_speed=1.15, support=SUPPORT[sup], **extra)


@pytest.mark.parametrize(("mode", "contact", "res", "sup"), CASES)
def test_accelerations_equal_pinocchio_with_the_environment(
    bm: Any, mode: str, contact: bool, res: str, sup: str
) -> None:
    """Independent truth: Pinocchio's 6-D ABA on the scenario model with the Python
    environment's generalised force; GRF, COP and support from environment_forces."""
    scn = build_scenario(bm, mode)
    env = _env(mode, contact, res, sup)
    ker, reason = fe.try_environment(scn, env)
    assert ker is not None, reason
    rng = np.random.default_rng(7)
    loaded = 0
    for _ in range(30):
        q, v = fe.random_state(scn, rng)
        tau = rng.uniform(-80.0, 80.0, scn.nv)
        f = environment_forces(scn, env, q, v)
        truth = pin.aba(scn.model, scn.data, q, v, tau + f.total)
        a, grf, lift, power = fe.accelerations(ker, q, v, tau)
        assert np.max(np.abs(a - truth) / (1.0 + np.abs(truth))) < 1e-10
        assert abs(lift - f.support_force) < 1e-9
        assert abs(power - f.contact_power) < 1e-9 * (1.0 + abs(f.contact_power))
        for s, side in enumerate(SIDES):
            if not contact:
                assert not f.reactions and np.all(grf[s, :2] == 0.0)
                continue
            r = f.reactions[side]
            assert np.allclose(grf[s, :2], (r.fy, r.fz), rtol=1e-12, atol=1e-9)
            if r.fz > 0.0:
                loaded += 1
                assert abs(grf[s, 2] - r.cop_y) < 1e-10
            else:
                assert np.isnan(grf[s, 2]) and np.isnan(r.cop_y)
    if contact:  # the states load the feet, so the contact terms are exercised
        assert loaded > 20


@pytest.mark.parametrize("mode", ["fixed", "treadmill", "planar"])
def test_gravity_and_energies_equal_pinocchio(bm: Any, mode: str) -> None:
    scn = build_scenario(bm, mode)
    tree, _, reason = fe.sagittal_tree(scn.model)
    assert tree is not None, reason
    m, d = scn.model, scn.data
    rng = np.random.default_rng(11)
    n = m.nv
    ws = _env_loop._workspace(n, 0)
    X, pose, vel, bias, _, _, acc, _, _, _, _, _ = ws
    g = np.empty(n)
    for _ in range(20):
        q, v = rng.uniform(-2.0, 2.0, (2, n))
        _sagittal.forward(tree, q, v, X, pose, vel, bias)
        _sagittal.gravity(tree, pose, g, acc)
        assert np.max(np.abs(g - pin.computeGeneralizedGravity(m, d, q))) < 1e-10
        kin, pot = _sagittal.energies(tree, pose, vel, v)
        M = pin.crba(m, d, q)
        M = np.triu(M) + np.triu(M, 1).T
        assert abs(kin - 0.5 * v @ M @ v) < 1e-10
        assert abs(pot - pin.computePotentialEnergy(m, d, q)) < 1e-10


def test_a_non_sagittal_joint_is_refused() -> None:
    m = pin.Model()
    j = m.addJoint(0, pin.JointModelRY(), pin.SE3.Identity(), "abduction")
    m.appendBodyToJoint(j, pin.Inertia.Random(), pin.SE3.Identity())
    tree, _, reason = fe.sagittal_tree(m)
    assert tree is None and "JointModelRY" in reason
    m2 = pin.Model()
    tilted = pin.SE3(pin.utils.rotate("z", 0.3), np.zeros(3))
    j = m2.addJoint(0, pin.JointModelRX(), tilted, "tilted")
    m2.appendBodyToJoint(j, pin.Inertia.Random(), pin.SE3.Identity())
    tree, _, reason = fe.sagittal_tree(m2)
    assert tree is None and "rotation not about x" in reason


def _hold_run(bm: Any, scn: Any, env: Environment, kp: float, kv: float, t: float, dt: float,
              root: tuple[float, ...]) -> fe.EnvRun:  # fmt: skip
    ker, reason = fe.try_environment(scn, env)
    assert ker is not None, reason
    bound = PDGravity(kp, kv).bind(bm)
    law = ker.with_law(kn.PD_GRAVITY, bound.kp, bound.kv, np.full(bm.nq, np.inf))
    curve = single.piecewise_of(SetPoint(bm.q_rest), t)
    assert not isinstance(curve, str)
    grid = structs.steps(dt, round(t / dt), 0, 10, 1e3)
    return fe.run(ker, law, curve, scn.q_from_legs(bm.q_rest, root), np.zeros(scn.nv), grid)


@pytest.mark.parametrize("mode", ["treadmill", "planar"])
def test_a_run_equals_the_python_rk4_of_hold_pose(bm: Any, mode: str) -> None:
    """hold_pose: Pinocchio ABA + environment_forces + PD + gravity (the scenario's g on the
    legs) in Python RK4, the same stage formula; 0.1 s dropped 5 mm onto the moving belt."""
    scn = build_scenario(bm, mode)
    env = Environment(
        belt_speed=0.8,
        support=BodyWeightSupport(0.3, 1500.0),
        guidance=GuidanceSpring(300.0, 20.0) if mode == "planar" else None,
        passive=PassiveMoments(),
        friction=JointFriction(0.3, 0.5),
        spasticity=Spasticity(2.0, 0.2, ["right_ankle", "left_knee"]),
    )
    root = (0.005,) if mode == "treadmill" else (0.0, 0.005, 0.0)
    fast = _hold_run(bm, scn, env, 900.0, 60.0, 0.1, 1e-3, root)
    slow = hold_pose(scn, env, bm.q_rest, kp=900.0, kv=60.0, duration=0.1, dt=1e-3, root=root)
    assert fast.failure is None and fast.t[-1] == pytest.approx(0.1)
    assert np.max(np.abs(fast.q[-1] - slow.q)) < 1e-11
    assert np.max(np.abs(fast.v[-1] - slow.v)) < 1e-9
    legs = scn.leg_indices
    assert np.max(np.abs(fast.tau[-1, legs] - slow.actuator[legs])) < 1e-8
    for s, side in enumerate(SIDES):
        r = slow.forces.reactions[side]
        assert np.allclose(fast.grf[-1, s, :2], (r.fy, r.fz), rtol=0.0, atol=1e-7)
    assert fast.support[-1] == pytest.approx(slow.forces.support_force, abs=1e-8)
    assert float(np.max(fast.grf[:, :, 1])) > 50.0  # the feet did land


@pytest.mark.parametrize("fraction", [0.0, 0.3, 0.6])
def test_standing_on_the_stopped_belt_carries_the_rest_of_body_weight(
    bm: Any, fraction: float
) -> None:
    """Statics, after settling (1.5 s): sum of vertical GRF + support = body weight to 0.5 %,
    the support the set fraction of it."""
    scn = build_scenario(bm, "treadmill")
    env = Environment(support=BodyWeightSupport(fraction) if fraction else None)
    out = _hold_run(bm, scn, env, 1600.0, 80.0, 1.5, 1e-3, (0.0,))
    assert out.failure is None
    fz = out.grf[-1, :, 1].sum()
    assert fz + out.support[-1] == pytest.approx(scn.weight, rel=5e-3)
    assert fz == pytest.approx((1.0 - fraction) * scn.weight, rel=5e-3)
