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
from biped_pin.control.laws import PDGravity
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
from biped_pin.fast import environment as fe
from biped_pin.fast import kernel as kn
from biped_pin.fast import single, structs
from biped_pin.gait.reference import SetPoint
from biped_pin.model.joint_map import SIDES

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
def test_energies_equal_pinocchio(bm: Any, mode: str) -> None:
    """The kernel's kinetic energy = 1/2 v'Mv (Pinocchio's CRBA, armature included) and its
    potential = Pinocchio's at random states."""
    scn = build_scenario(bm, mode)
    ker, reason = fe.try_environment(scn, Environment(contact=None))
    assert ker is not None, reason
    m, d = scn.model, scn.data
    rng = np.random.default_rng(11)
    Q, V = rng.uniform(-2.0, 2.0, (2, 20, m.nv))
    kin, pot, _ = fe.terms(ker, Q, V)
    for k in range(20):
        M = pin.crba(m, d, Q[k])
        M = np.triu(M) + np.triu(M, 1).T
        assert abs(kin[k] - 0.5 * V[k] @ M @ V[k]) < 1e-10
        assert abs(pot[k] - pin.computePotentialEnergy(m, d, Q[k])) < 1e-10


@pytest.mark.parametrize("mode", ["fixed", "treadmill", "planar"])
def test_the_controllers_gravity_is_the_legs_only_models(bm: Any, mode: str) -> None:
    """PD + gravity's g in a scenario is the fixed-base legs' g_legs(q_legs) (the Pinocchio
    path binds the law to bm): equal to pin.computeGeneralizedGravity(bm.model) on the leg
    rows at any pelvis height, position and tilt (in ``fixed`` the scenario's whole g)."""
    scn = build_scenario(bm, mode)
    ker, reason = fe.try_environment(scn, Environment(contact=None))
    assert ker is not None, reason
    rng = np.random.default_rng(5)
    Q = rng.uniform(-1.0, 1.0, (20, scn.nv))
    _, _, g = fe.terms(ker, Q, np.zeros_like(Q))
    data = bm.model.createData()
    for k in range(20):
        truth = pin.computeGeneralizedGravity(bm.model, data, Q[k, scn.leg_indices])
        assert np.max(np.abs(g[k] - truth)) < 1e-10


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


def test_a_run_equals_the_python_rk4_of_hold_pose(bm: Any) -> None:
    """hold_pose: Pinocchio ABA + environment_forces + PD + gravity (the scenario's g on the
    legs, = the legs' g on the treadmill) in Python RK4, the same stage formula; 0.1 s
    dropped 5 mm onto the moving belt."""
    mode = "treadmill"
    scn = build_scenario(bm, mode)
    env = Environment(
        belt_speed=0.8,
        support=BodyWeightSupport(0.3, 1500.0),
        passive=PassiveMoments(),
        friction=JointFriction(0.3, 0.5),
        spasticity=Spasticity(2.0, 0.2, ["right_ankle", "left_knee"]),
    )
    root = (0.005,)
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


ARRAYS = ("t", "q", "v", "a", "tau", "q_des", "v_des", "a_des", "error", "power", "kinetic",
          "potential")  # fmt: skip


@pytest.mark.parametrize(
    ("mode", "feedforward", "saturate"),
    [("treadmill", "stance", False), ("treadmill", "none", True), ("planar", "stance", False)],
)
def test_simulate_compiled_equals_the_pinocchio_path(
    bm: Any, mode: str, feedforward: str, saturate: bool
) -> None:
    """simulate(environment=...) under kernel='auto' (the compiled kernel) against
    kernel='pinocchio' (biped_pin.sim._environment_path: Pinocchio ABA, environment_forces, the
    law bound to bm): every array, the environment record and the run info, 0.25 s of gait
    from rest at the static pelvis height (heel strike, stance loads); one case decimated."""
    from biped_pin import simulate
    from biped_pin.gait.normative import gait_reference
    from biped_pin.sim.environment_record import RECORD_KEYS

    ref = gait_reference(bm, period=1.1, cycles=1, transition_time=0.2)
    env = Environment(
        pelvis=mode, belt_speed=1.15, support=BodyWeightSupport(0.3), passive=PassiveMoments(),
        friction=JointFriction(0.2, 0.3),
        guidance=GuidanceSpring(500.0, 50.0) if mode == "planar" else None,
    )  # fmt: skip
    ctrl = PDGravity(1600.0, 80.0, feedforward=feedforward)
    kw: dict[str, Any] = {"environment": env, "duration": 0.25, "check_step": False}
    if saturate:
        kw["saturate"] = True  # the URDF's effort limits: 120, 100, 60 N m
        kw["record_every"] = 7  # and a decimated record (501 steps: the last sample too)
    fast = simulate(bm, ref, ctrl, **kw)
    slow = simulate(bm, ref, ctrl, kernel="pinocchio", **kw)
    assert fast.info.kernel == "compiled-environment" and slow.info.kernel == "pinocchio"
    for name in ARRAYS:
        a, b = getattr(fast, name), getattr(slow, name)
        assert a.shape == b.shape, name
        scale = 1.0 + float(np.max(np.abs(b)))
        assert float(np.max(np.abs(a - b))) < 1e-9 * scale, name
    for key in RECORD_KEYS:
        a, b = getattr(fast.environment, key), getattr(slow.environment, key)
        assert a.shape == b.shape and np.array_equal(np.isnan(a), np.isnan(b)), key
        if a.size:
            scale = 1.0 + float(np.nanmax(np.abs(b)))
            assert float(np.nanmax(np.abs(a - b))) < 1e-9 * scale, key
    assert float(np.max(fast.environment.grf_fz)) > 100.0  # stance happened
    assert fast.info.environment == slow.info.environment
    assert fast.info.notes == slow.info.notes
    assert fast.info.saturation_counts == slow.info.saturation_counts


def test_a_law_the_kernel_does_not_run_falls_back_with_the_reason(bm: Any) -> None:
    from biped_pin import simulate
    from biped_pin.control.laws import ComputedTorque
    from biped_pin.errors import ConfigError

    env = Environment(pelvis="treadmill", support=BodyWeightSupport(0.3))
    ref = SetPoint(bm.q_rest)
    res = simulate(bm, ref, ComputedTorque(100.0, 20.0), environment=env, duration=0.01)
    assert res.info.kernel == "pinocchio"
    assert any("compiled environment kernel not used" in n and "computed-torque" in n
               for n in res.info.notes)  # fmt: skip
    with pytest.raises(ConfigError, match="compiled environment kernel does not apply"):
        simulate(bm, ref, ComputedTorque(100.0, 20.0), environment=env, duration=0.01,
                 kernel="compiled-environment")  # fmt: skip
    with pytest.raises(ConfigError, match="runs environments only"):
        simulate(bm, ref, PDGravity(100.0, 20.0), duration=0.01, kernel="compiled-environment")


def test_the_numba_stamp_covers_the_environment_laws(monkeypatch: pytest.MonkeyPatch) -> None:
    """The kernel compiles the laws of environment/contact.py and resistance.py in: an edit
    of either must recompile it, so both are part of the package stamp."""
    from biped_pin.fast import _disk_cache

    with_laws = _disk_cache.kernel_stamp()
    monkeypatch.setattr(_disk_cache, "_LAWS", ("contact.py",))
    only_contact = _disk_cache.kernel_stamp()
    monkeypatch.setattr(_disk_cache, "_LAWS", ())
    without = _disk_cache.kernel_stamp()
    assert len({with_laws, only_contact, without}) == 3


def _c(name: str) -> Any:
    """The C function of the generated kernel's law wrapper ``name`` (ctypes)."""
    import ctypes

    from biped_pin.fast import _env_laws

    sig = _env_laws.SIGNATURES[name]

    def ct(t: Any) -> Any:
        return {"float64": ctypes.c_double, "int64": ctypes.c_int64}.get(str(t), ctypes.c_void_p)

    res = None if str(sig.return_type) == "none" else ct(sig.return_type)
    return ctypes.CFUNCTYPE(res, *map(ct, sig.args))(_env_laws.addresses((name,))[name])


def test_the_generated_kernels_laws_are_the_python_definitions() -> None:
    """Every law the generated code calls (through its compiled C wrapper) returns what the
    plain Python definition returns (``py_func``: numba's source, run by the interpreter) at
    seeded inputs on every branch: the scalar laws, the contact forces, the feedforward
    schedule, the reference's piecewise quintic (inside, periodic wrap, held ends) and the
    kernels' sine/cosine."""
    from biped_pin.environment import contact as ct
    from biped_pin.environment import resistance as rs

    rng = np.random.default_rng(1605)
    out = np.zeros(3)
    for _ in range(200):
        x = rng.uniform(-2.0, 2.0, 4)
        for kind in (kn.PD_GRAVITY, kn.PD):
            assert _c("torque")(kind, *x[:3]) == pytest.approx(kn.pd_law.py_func(kind, *x[:3]),
                                                               rel=1e-14, abs=1e-14)  # fmt: skip
        lim = abs(x[3]) if x[3] > -1.5 else np.inf
        assert _c("clip")(x[0], lim) == kn.clip.py_func(x[0], lim)
        assert _c("friction")(x[0], 0.8, 1.5, 0.05) == pytest.approx(
            rs.joint_friction(x[0], 0.8, 1.5, 0.05), rel=1e-14
        )  # libm's tanh
        for d in (-1, 0, 1):
            assert _c("reflex")(x[0], 3.0, 0.4, d) == pytest.approx(
                rs.stretch_reflex(x[0], 3.0, 0.4, d), rel=1e-14
            )
        depth = 0.01 * x[1]
        assert _c("elastic")(depth, 2e6, 1.5) == pytest.approx(
            ct.hertz_energy(depth, 2e6, 1.5), rel=1e-14
        )
        _c("passive")(*x[:3], out.ctypes.data)
        assert out == pytest.approx(rs.riener_edrich(*x[:3]), rel=1e-14)
        for big in (1.0, 1e6):  # the polynomial path and libm's beyond FAST_LIMIT
            _c("sincos")(x[0] * big, out.ctypes.data)
            assert out[:2] == pytest.approx([np.sin(x[0] * big), np.cos(x[0] * big)], abs=1e-15)
    nc = 40
    h, vel = rng.uniform(-0.02, 0.01, nc), rng.uniform(-1.0, 1.0, (nc, 2))
    k, law = rng.uniform(1e5, 1e6, nc), np.array([1.5, 2.0, 0.9, 0.8, 0.1, 0.05])
    mine, theirs = np.zeros((nc, 2)), np.zeros((nc, 2))
    _c("contact")(h.ctypes.data, vel.ctypes.data, nc, -1.1, k.ctypes.data, law.ctypes.data,
                  mine.ctypes.data)  # fmt: skip
    ct.contact_forces(h, vel, -1.1, k, *law, theirs)
    assert np.count_nonzero(theirs[:, 1]) > 10
    assert mine == pytest.approx(theirs, rel=1e-14, abs=1e-12)
    from biped_pin.fast._env_law import feedforward

    table = rng.uniform(-1.0, 1.0, (7, 2, 6))
    for t in rng.uniform(-0.01, 0.08, 50):  # before, inside and after the table (step 0.01 s)
        for i in range(6):
            _c("schedule")(table.ctypes.data, 7, 6, 0.01, t, i, out.ctypes.data)
            assert out[:2] == pytest.approx(feedforward.py_func(table, 0.01, t, i), rel=1e-14)
    breaks = np.cumsum(rng.uniform(0.1, 0.3, 6))
    coeffs = rng.uniform(-1.0, 1.0, (5, 6, 3))
    for periodic in (0, 1):
        hint = 0
        for t in rng.uniform(breaks[0] - 0.5, breaks[-1] + 0.5, 60):
            W, W2 = np.zeros((kn.NW, 3)), np.zeros((kn.NW, 3))
            hint = _c("reference")(breaks.ctypes.data, 6, coeffs.ctypes.data, 3, periodic, t,
                                   W.ctypes.data, 3, hint)  # fmt: skip
            assert hint == kn.reference.py_func(breaks, coeffs, bool(periodic), t, W2, 0)
            rows = [kn.W_QD, kn.W_VD, kn.W_AD]
            assert W[rows] == pytest.approx(W2[rows], rel=1e-13, abs=1e-13)


_TWICE = r"""
import hashlib, json
import numpy as np
import biped_pin
from biped_pin.environment import BodyWeightSupport, Environment, build_scenario
from biped_pin.fast import _env_loop
from biped_pin.fast import environment as fe

bm = biped_pin.load_model(actuator=biped_pin.Actuator(100.0, 5e-6))
scn = build_scenario(bm, "treadmill")
ker, reason = fe.try_environment(scn, Environment(pelvis="treadmill",
                                                  support=BodyWeightSupport(0.3)))
rng = np.random.default_rng(3)
states = [fe.random_state(scn, rng) for _ in range(8)]
Q, V = np.array([s[0] for s in states]), np.array([s[1] for s in states])
A, GRF, SP = fe.stage(ker, ker.law, None, np.zeros(8), Q, V)
h = hashlib.sha256(A.tobytes() + GRF.tobytes() + SP.tobytes()).hexdigest()
print(json.dumps({"origin": [c.origin for c in _env_loop._CODE.values()], "hash": h}))
"""


def test_a_second_process_loads_the_generated_code(tmp_path: Any) -> None:
    """The generated machine code is kept in the cache folder: a second process with the same
    sources loads it (no LLVM compilation) and computes the same numbers bit for bit; a
    damaged file is not loaded (its checksum fails) but compiled again."""
    import json
    import os
    import subprocess
    import sys

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path), "BIPED_PIN_CACHE_DIR": "off"}
    runs = []
    for _ in range(2):
        out = subprocess.run([sys.executable, "-c", _TWICE], env=env, capture_output=True,
                             text=True, check=True)  # fmt: skip
        runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
    assert runs[0]["origin"] == ["compiled"] and runs[1]["origin"] == ["loaded"]
    assert runs[0]["hash"] == runs[1]["hash"]
    (stored,) = tmp_path.glob("biped_pin-*/env-*.bin")
    blob = bytearray(stored.read_bytes())
    blob[-100] ^= 0xFF
    stored.write_bytes(bytes(blob))
    out = subprocess.run([sys.executable, "-c", _TWICE], env=env, capture_output=True, text=True,
                         check=True)  # fmt: skip
    third = json.loads(out.stdout.strip().splitlines()[-1])
    assert third == {**runs[0], "origin": ["compiled"]}
