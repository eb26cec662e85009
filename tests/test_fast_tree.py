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
