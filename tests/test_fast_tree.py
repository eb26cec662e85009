"""The compiled general kernel (biped_pin.fast.tree): dynamics vs Pinocchio, runs vs the
Pinocchio path of simulate."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
import pytest

import biped_pin
from biped_pin import simulate
from biped_pin.control.laws import PD, PDGravity
from biped_pin.errors import DivergenceError
from biped_pin.fast import tree
from biped_pin.gait.reference import SetPoint
from conftest import GEARED

TOL = 1e-9
ARRAYS = ("t", "q", "v", "a", "tau", "q_des", "v_des", "a_des", "error", "power")
SCALARS = ("V", "Vdot", "kinetic", "potential")


def _load(name: str) -> Any:
    return biped_pin.load_model() if name == "biped" else biped_pin.load_robot(name)


@pytest.fixture(scope="module", params=["talos", "human"])
def robot_gait(request: pytest.FixtureRequest) -> tuple[Any, Any]:
    from biped_pin.gait.normative import gait_reference

    # the human model has no armature: these gains (Kv up to 100 on a 0.0085 kg m^2 ankle)
    # need the rotor inertia of an exoskeleton actuator (0.05 kg m^2 reflected) at dt = 1 ms
    actuator = biped_pin.Actuator(100.0, 5e-6) if request.param == "human" else None
    bm = biped_pin.load_robot(request.param, actuator=actuator)
    return bm, gait_reference(bm, cycles=1, transition_time=0.2)


@pytest.mark.parametrize("name", ["talos", "human", "bolt", "biped"])
def test_aba_and_gravity_match_pinocchio(name: str) -> None:
    bm = _load(name)
    tr, reason = tree.try_tree(bm)
    assert tr is not None, reason
    m = bm.model
    d = m.createData()
    rng = np.random.default_rng(20141023)
    for _ in range(50):
        q, v, tau = rng.uniform(-3.0, 3.0, (3, m.nv))
        tau *= 10.0
        assert np.max(np.abs(tree.aba(tr, q, v, tau) - pin.aba(m, d, q, v, tau))) < 1e-10
        g = pin.computeGeneralizedGravity(m, d, q)
        assert np.max(np.abs(tree.gravity(tr, q) - g)) < 1e-10


def _random_tree(seed: int) -> Any:
    """A fixed-base tree no shipped robot has: two branches off the base, one joint with two
    children, every joint type the kernel takes (RX, RY, RZ, a random unaligned axis), random
    placements (rotations too), inertias with full tensors, armature, tilted gravity."""
    rng = np.random.default_rng(seed)
    m = pin.Model()
    m.gravity.linear = np.array([0.3, -0.2, -9.81])
    kinds = [pin.JointModelRX(), pin.JointModelRY(), pin.JointModelRZ()]
    parents = [0, 1, 2, 2, 4, 0, 6]  # joint 2 has children 3 and 4; 6 and 7 a second branch
    for i, parent in enumerate(parents, start=1):
        axis = rng.normal(size=3)
        joint = (
            pin.JointModelRevoluteUnaligned(axis / np.linalg.norm(axis))
            if i in (3, 6)
            else kinds[i % 3]
        )
        place = pin.SE3(pin.exp3(rng.uniform(-1.0, 1.0, 3)), rng.uniform(-0.3, 0.3, 3))
        jid = m.addJoint(parent, joint, place, f"j{i}")
        a = rng.uniform(-0.1, 0.1, (3, 3))
        inertia = pin.Inertia(
            rng.uniform(0.5, 5.0), rng.uniform(-0.2, 0.2, 3), a @ a.T + 0.01 * np.eye(3)
        )
        m.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
    m.armature[:] = rng.uniform(0.0, 0.05, m.nv)
    return type("Robot", (), {"model": m})()


def test_generated_dynamics_of_a_general_tree_match_pinocchio() -> None:
    """The code generated for a branched tree with rotated placements and unaligned axes:
    accelerations, gravity, kinetic and potential energy against Pinocchio."""
    bm = _random_tree(7)
    kern, reason = tree.try_tree(bm)
    assert kern is not None, reason
    m = bm.model
    d = m.createData()
    rng = np.random.default_rng(11)
    for _ in range(30):
        q, v, tau = rng.uniform(-3.0, 3.0, (3, m.nv))
        tau *= 10.0
        np.testing.assert_allclose(tree.aba(kern, q, v, tau), pin.aba(m, d, q, v, tau),
                                   rtol=0.0, atol=1e-9)  # fmt: skip
        np.testing.assert_allclose(tree.gravity(kern, q), pin.computeGeneralizedGravity(m, d, q),
                                   rtol=0.0, atol=1e-10)  # fmt: skip
        law = tree._law(m.nv, tree.CONTROLLERS["pd"], np.zeros((7, 7)), np.zeros((7, 7)))
        _, _, kin, pot, gpow, _ = tree.terms(kern, law, q[None], v[None], q[None], v[None])
        M = pin.crba(m, d, q)
        M = np.triu(M) + np.triu(M, 1).T
        assert kin[0] == pytest.approx(0.5 * v @ M @ v, abs=1e-10)
        assert pot[0] == pytest.approx(pin.computePotentialEnergy(m, d, q), abs=1e-10)
        assert gpow[0] == pytest.approx(v @ pin.computeGeneralizedGravity(m, d, q), abs=1e-10)


def test_the_check_rejects_dynamics_that_differ_from_pinocchio() -> None:
    """The first-use check can fail: bolt's code generated with one armature 0.01 kg m^2 off."""
    from biped_pin.fast._tree_codegen import compile_dynamics

    bm = biped_pin.load_robot("bolt")
    kern, _ = tree.try_tree(bm)
    assert kern is not None
    wrong = kern.tree._replace(armature=kern.tree.armature + np.array([0.0, 0.01, 0.0, 0.0]))
    library, fns = compile_dynamics(wrong, "test_wrong_bolt")  # a unique name each call
    bad = tree.CompiledTree(wrong, np.array(fns, dtype=np.int64), library)
    reason = tree._verify(bm.model, bad)
    assert "differ from Pinocchio" in reason
    assert tree._verify(bm.model, kern) == ""


def test_the_compiling_note_comes_only_when_the_tree_kernel_runs(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from biped_pin.fast import _disk_cache

    monkeypatch.setattr(_disk_cache, "first_use", lambda kernel: "compile")
    bm = biped_pin.load_robot("talos")
    ref = SetPoint(np.zeros(6))
    args: dict[str, Any] = {"duration": 0.05, "check_step": False, "progress": True}
    ran = simulate(bm, ref, PDGravity(400.0, 40.0), **args)
    assert ran.info.kernel == "compiled-tree"
    assert "compiling the tree kernel" in capsys.readouterr().err
    monkeypatch.setattr(tree, "try_tree", lambda bm: (None, "rejected for this test"))
    fell_back = simulate(bm, ref, PDGravity(400.0, 40.0), **args)
    assert fell_back.info.kernel == "pinocchio"
    assert "compiling the tree kernel" not in capsys.readouterr().err


def test_a_model_with_other_joints_is_not_used() -> None:
    m = pin.Model()
    m.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "slide")
    bm = type("Fake", (), {"model": m})()
    tr, reason = tree.try_tree(bm)
    assert tr is None and "JointModelPX" in reason


def _assert_same(fast: Any, slow: Any) -> None:
    assert fast.info.kernel == "compiled-tree" and slow.info.kernel == "pinocchio"
    for name in ARRAYS + SCALARS:
        a, b = getattr(fast, name), getattr(slow, name)
        assert a.shape == b.shape, name
        assert np.allclose(a, b, rtol=0.0, atol=TOL, equal_nan=True), (
            name,
            float(np.nanmax(np.abs(a - b))),
        )
    assert fast.info.saturation_counts == slow.info.saturation_counts
    assert fast.info.status == slow.info.status


@pytest.mark.parametrize(
    ("ctrl", "kw"),
    [
        (PDGravity(400.0, 40.0), {}),
        (PD(np.diag([500.0, 400.0, 300.0, 500.0, 400.0, 300.0]), 30.0), {"record_every": 7}),
        (PDGravity(3000.0, 100.0), {"saturate": True}),
    ],
)
def test_gait_tracking_equals_the_pinocchio_path(
    robot_gait: tuple[Any, Any], ctrl: Any, kw: dict[str, Any]
) -> None:
    bm, ref = robot_gait
    args = {"duration": 0.3, "check_step": False, **kw}
    fast = simulate(bm, ref, ctrl, kernel="auto", **args)
    slow = simulate(bm, ref, ctrl, kernel="pinocchio", **args)
    _assert_same(fast, slow)


def test_full_gain_matrix_on_bolt() -> None:
    bm = biped_pin.load_robot("bolt")
    rng = np.random.default_rng(3)
    a = rng.uniform(-1.0, 1.0, (4, 4))
    kp = 20.0 * np.eye(4) + a @ a.T
    ref = SetPoint(np.array([0.3, -0.6, 0.2, -0.4]))
    args = {"duration": 0.2, "check_step": False}
    _assert_same(
        simulate(bm, ref, PDGravity(kp, 1.0), **args),
        simulate(bm, ref, PDGravity(kp, 1.0), kernel="pinocchio", **args),
    )


def test_divergence_matches_the_pinocchio_path() -> None:
    bm = biped_pin.load_robot("talos")
    ref = SetPoint(np.full(6, 0.5))
    args = {"duration": 0.5, "check_step": False, "max_velocity": 0.3, "q0": np.full(6, 0.45)}
    with pytest.raises(DivergenceError) as fast:
        simulate(bm, ref, PDGravity(400.0, 40.0), **args)
    with pytest.raises(DivergenceError) as slow:
        simulate(bm, ref, PDGravity(400.0, 40.0), kernel="pinocchio", **args)
    assert str(fast.value) == str(slow.value)
    assert fast.value.partial.info.kernel == "compiled-tree"
    assert fast.value.partial.t.size > 3
    assert np.allclose(fast.value.partial.q, slow.value.partial.q, rtol=0.0, atol=TOL)


def test_other_settings_stay_on_pinocchio() -> None:
    bm = biped_pin.load_robot("talos")
    ref = SetPoint(np.zeros(6))
    args = {"duration": 0.02, "check_step": False}
    for kw in ({"integrator": "rk45"}, {"control": "zoh", "control_period": 2e-3}):
        assert simulate(bm, ref, PDGravity(400.0, 40.0), **args, **kw).info.kernel == "pinocchio"
    custom = simulate(bm, ref, lambda t, q, v, qd, vd, ad: -10.0 * v, **args)
    assert custom.info.kernel == "pinocchio"


def test_compiled_tree_can_be_forced_and_refuses_what_it_cannot_run() -> None:
    from biped_pin.errors import ConfigError
    from biped_pin.gait.normative import gait_reference

    bm = biped_pin.load_model(actuator=GEARED)
    ref = gait_reference(bm, cycles=1, transition_time=0.3)
    ctrl = PDGravity(1600.0, 80.0)
    tree = simulate(bm, ref, ctrl, duration=0.5, kernel="compiled-tree")
    slow = simulate(bm, ref, ctrl, duration=0.5, kernel="pinocchio")
    assert tree.info.kernel == "compiled-tree"
    np.testing.assert_allclose(tree.q, slow.q, atol=1e-10)
    np.testing.assert_allclose(tree.tau, slow.tau, atol=1e-8)
    with pytest.raises(ConfigError, match="compiled tree kernel does not apply"):
        simulate(bm, ref, ctrl, duration=0.5, kernel="compiled-tree", integrator="rk45")


def test_progress_runs_in_chunks_with_the_same_result(
    robot_gait: tuple[Any, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    """progress=True integrates in about 100 chunks (the bar advances every 10 % on a
    non-terminal) with bit-identical arrays."""
    bm, ref = robot_gait
    args: dict[str, Any] = {"duration": 0.25, "check_step": False, "record_every": 3}
    plain = simulate(bm, ref, PDGravity(900.0, 30.0), **args)
    chunked = simulate(bm, ref, PDGravity(900.0, 30.0), progress=True, **args)
    assert chunked.info.kernel == "compiled-tree"
    for key in (*ARRAYS, *SCALARS):
        np.testing.assert_array_equal(getattr(plain, key), getattr(chunked, key))
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.startswith("simulating")]
    assert len(lines) >= 10 and "100%" in lines[-1]  # not only the final line
