"""One truth for every integration path: the compiled kernels never run dynamics or a law
other than the ones the Pinocchio path runs, and every path applies the same rules.

Each test failed before the fix (issue 15): a cache keyed by object identity kept edited
dynamics, a user law labelled "pd-gravity" was replaced by the built-in one after a spot
check, and ZOH with a recording stride that is not a multiple of the hold gave a result on
one path and an error after the whole run on the other.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

import biped_pin
from biped_pin import simulate
from biped_pin.control.laws import PD, BoundController, PDGravity, bind_controller
from biped_pin.errors import ConfigError
from biped_pin.gait.normative import gait_reference

ARRAYS = ("t", "q", "v", "a", "tau", "q_des", "v_des", "a_des", "error", "power")


# the paper's gains (1600, 80) at dt = 1 ms need a geared motor's reflected inertia:
# J N^2 = 5e-6 kg m^2 x 100^2 = 0.05 kg m^2 at every joint
GEARED = biped_pin.Actuator(gear_ratio=100.0, rotor_inertia=5e-6)


def _assert_same(a: Any, b: Any, tol: float = 1e-9) -> None:
    for name in ARRAYS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape, name
        assert float(np.max(np.abs(x - y))) <= tol * max(1.0, float(np.max(np.abs(y)))), name


@pytest.mark.parametrize("kernel", ["compiled", "compiled-tree"])
@pytest.mark.parametrize("edit", ["armature", "gravity", "mass"])
def test_edited_model_is_reverified_by_every_compiled_kernel(kernel: str, edit: str) -> None:
    """Edit bm.model in place after a compiled run: the next compiled run uses the edited
    dynamics (it equals the Pinocchio path on the edited model), not the cached ones."""
    bm = biped_pin.load_model(actuator=GEARED)  # our own copy: edited below
    ref = gait_reference(bm, cycles=1, transition_time=0.1)
    ctrl = PD(1600.0, 80.0)  # gravity is not compensated: its edit shows too
    kw: dict[str, Any] = {"duration": 0.3, "check_step": False}
    before = simulate(bm, ref, ctrl, kernel=kernel, **kw)
    if edit == "armature":
        bm.model.armature[:] = 0.5
    elif edit == "gravity":
        bm.model.gravity.linear = np.array([0.0, 0.0, -3.7])  # Mars
    else:
        jid = bm.roles["right_knee"].joint_id
        old = bm.model.inertias[jid]
        bm.model.inertias[jid] = pin.Inertia(2.0 * old.mass, old.lever, 2.0 * old.inertia)
    after = simulate(bm, ref, ctrl, kernel=kernel, **kw)
    truth = simulate(bm, ref, ctrl, kernel="pinocchio", **kw)
    assert after.info.kernel == kernel
    assert float(np.max(np.abs(before.q - truth.q))) > 1e-5  # the edit matters
    _assert_same(after, truth)


def test_one_clear_cache_forgets_every_verified_model() -> None:
    from biped_pin import fast
    from biped_pin.environment import Environment, build_scenario
    from biped_pin.fast import environment, planar, tree

    bm = biped_pin.load_model()
    planar.try_planar_biped(bm)
    tree.try_tree(bm)
    environment.try_environment(build_scenario(bm, "treadmill"), Environment(contact=None))
    assert all(n > 0 for n in fast.cache_sizes().values())
    fast.clear_cache()
    assert fast.cache_sizes() == {"planar": 0, "tree": 0, "environment": 0}


def _drifting(bm: Any) -> BoundController:
    """PD + gravity plus a time-dependent term zero at t = 0 (where a spot check looks)."""
    base = PDGravity(1600.0, 80.0).bind(bm)

    def law(t: float, q: Any, v: Any, qd: Any, vd: Any, ad: Any) -> Any:
        return base(t, q, v, qd, vd, ad) + 30.0 * np.sin(2.0 * np.pi * t)

    return BoundController("pd-gravity", law, base.kp, base.kv)


@pytest.mark.parametrize("robot", ["biped", "talos"])
def test_a_user_law_labelled_as_builtin_takes_the_general_path(robot: str) -> None:
    bm = biped_pin.load_model(actuator=GEARED) if robot == "biped" else biped_pin.load_robot(robot)
    ref = gait_reference(bm, cycles=1, transition_time=0.1)
    bound = _drifting(bm)
    kw: dict[str, Any] = {"duration": 0.4, "check_step": False}
    auto = simulate(bm, ref, bound, **kw)
    truth = simulate(bm, ref, bound, kernel="pinocchio", **kw)
    assert auto.info.kernel == "pinocchio"
    _assert_same(auto, truth)
    # the law really is not PD + gravity: the built-in one gives another trajectory
    builtin = simulate(bm, ref, PDGravity(1600.0, 80.0), **kw)
    assert float(np.max(np.abs(builtin.q - truth.q))) > 1e-3
    forced = "compiled" if robot == "biped" else "compiled-tree"
    with pytest.raises(ConfigError, match="not a built-in law"):
        simulate(bm, ref, bound, kernel=forced, **kw)


def test_builtin_law_with_replaced_gains_runs_its_own_gains(biped: Any) -> None:
    """A built-in law's torque comes from its fields: replacing the gains changes the
    law on every path the same way (the compiled path reads the same fields)."""
    ref = gait_reference(biped, cycles=1, transition_time=0.1)
    bound = bind_controller(PDGravity(1600.0, 80.0), biped)
    soft = dataclasses.replace(bound, kp=bound.kp / 4.0)
    q, v, qd, vd, ad = np.random.default_rng(3).uniform(-1.0, 1.0, (5, 6))
    g = bound(0.0, q, v, q, v, ad)  # zero error: the gravity term alone
    np.testing.assert_allclose(
        soft(0.0, q, v, qd, vd, ad) - g, soft.kp @ (qd - q) + soft.kv @ (vd - v), rtol=0, atol=1e-9
    )
    kw: dict[str, Any] = {"duration": 0.3, "check_step": False}
    fast = simulate(biped, ref, soft, **kw)
    assert fast.info.kernel == "compiled"
    _assert_same(fast, simulate(biped, ref, soft, kernel="pinocchio", **kw))


def test_a_law_bound_to_another_model_takes_the_general_path(biped: Any) -> None:
    other = biped_pin.load_model(armature=0.2)
    ref = gait_reference(biped, cycles=1, transition_time=0.1)
    bound = PDGravity(1600.0, 80.0).bind(other)
    res = simulate(biped, ref, bound, duration=0.05, check_step=False)
    assert res.info.kernel == "pinocchio"


@pytest.mark.parametrize("every", [2, 5, 7])
@pytest.mark.parametrize(
    ("kernel", "integrator"), [("compiled", "rk4"), ("pinocchio", "rk4"), ("pinocchio", "rk45")]
)
def test_zoh_records_any_stride_the_same_on_every_path(
    biped: Any, every: int, kernel: str, integrator: str
) -> None:
    """ZOH holding 3 steps recorded every `every` steps (5, 7: not multiples of the hold):
    every path returns the samples of the record_every = 1 run, torque included (the torque
    held since the last tick, computed at the tick's state)."""
    ref = gait_reference(biped, cycles=1, transition_time=0.1)
    kw: dict[str, Any] = {
        "duration": 0.2,
        "dt": 1e-3,
        "control": "zoh",
        "control_period": 3e-3,
        "check_step": False,
        "kernel": kernel,
        "integrator": integrator,
    }
    full = simulate(biped, ref, PDGravity(900.0, 30.0), **kw)
    strided = simulate(biped, ref, PDGravity(900.0, 30.0), record_every=every, **kw)
    rows = np.r_[np.arange(0, len(full.t), every), len(full.t) - 1]
    rows = np.unique(rows)
    for name in ARRAYS:  # the same samples, to rounding (the compiler may fuse differently)
        want = getattr(full, name)[rows]
        np.testing.assert_allclose(
            getattr(strided, name),
            want,
            rtol=0,
            atol=1e-12 * max(1.0, float(np.max(np.abs(want)))),
            err_msg=name,
        )
    held = full.tau[(np.arange(len(full.t)) // 3) * 3]
    np.testing.assert_array_equal(full.tau[:-1], held[:-1])
    if kernel == "compiled":  # and the two paths agree
        kw["kernel"] = "pinocchio"
        slow = simulate(biped, ref, PDGravity(900.0, 30.0), record_every=every, **kw)
        _assert_same(strided, slow)


def test_every_choice_list_is_the_one_the_docs_and_the_cli_give() -> None:
    """The run-TOML table of docs/configuration.md lists each choice list of biped_pin.choices;
    the CLI offers the same lists; the API refuses a name outside them the same way."""
    from pathlib import Path

    from biped_pin import choices
    from biped_pin.cli import build_parser

    doc = (Path(__file__).parents[1] / "docs" / "configuration.md").read_text("utf-8")
    rows = {line.split("|")[1].strip(" `"): line for line in doc.splitlines() if "|" in line}
    lists = {
        "source": choices.gait_sources(),
        "kind": choices.CONTROLLERS,
        "integrator": choices.INTEGRATORS,
        "control": choices.CONTROL_MODES,
        "kernel": choices.KERNELS,
        "pelvis": choices.PELVIS_MODES,
        "feedforward": choices.FEEDFORWARDS,
        "reference": choices.ENVIRONMENT_REFERENCES,
        "belt_preset": choices.BELT_PRESETS,
    }
    for key, names in lists.items():
        assert all(f"`{n}`" in rows[key] for n in names), (key, names, rows[key])
    sim = build_parser()._subparsers._group_actions[0].choices["simulate"]  # type: ignore[union-attr]
    offered = {a.dest: a.choices for a in sim._actions if a.choices}
    assert offered == {
        "controller": choices.CONTROLLERS,
        "integrator": choices.INTEGRATORS,
        "kernel": choices.KERNELS,
        "pelvis": choices.PELVIS_MODES,
        "feedforward": choices.FEEDFORWARDS,
        "reference": choices.ENVIRONMENT_REFERENCES,
        "belt_preset": choices.BELT_PRESETS,
    }
    assert choices.robots() == biped_pin.list_robots()
    with pytest.raises(ConfigError, match=r"kernel = 'gpu' is unknown; choose one of \['auto'"):
        choices.check_choice("kernel", "gpu", choices.KERNELS)


@pytest.mark.parametrize(
    "value",
    [0, -1.0, float("nan"), float("inf"), 10**400, True, "1", None, np.float64(-2.0)],
    ids=["0", "-1", "nan", "inf", "10^400", "True", "str", "None", "np-2"],
)
def test_one_positive_checker_refuses_what_is_not_a_finite_positive_number(value: Any) -> None:
    from biped_pin._checks import positive
    from biped_pin.config import RunConfig

    with pytest.raises(ConfigError, match="dt = "):
        positive("dt", value)
    if isinstance(value, int | float) and not isinstance(value, bool):
        with pytest.raises(ConfigError, match=r"\[simulation\] dt "):
            RunConfig().with_overrides(simulation={"dt": value}).validate()
    assert positive("dt", 2) == 2.0 and positive("dt", np.float32(0.5)) == 0.5


def test_a_reference_exposing_a_trajectory_is_not_trusted_after_a_spot_check(biped: Any) -> None:
    """An object whose .trajectory is the gait's but whose values differ between the times a
    spot check would look at (t0, the middle, the end): the compiled kernel would silently
    track .trajectory; it takes the general path, the same result as Pinocchio's."""
    gait = gait_reference(biped, cycles=1, transition_time=0.1)

    class Bumped:
        trajectory = gait.trajectory
        duration = 0.4

        def __call__(self, t: Any, derivatives: int = 2) -> Any:
            q, v, a = gait(t, derivatives)
            bump = 0.05 * ((np.asarray(t) > 0.1) & (np.asarray(t) < 0.2))
            return q + np.asarray(bump)[..., None], v, a

    ref = Bumped()
    kw: dict[str, Any] = {"duration": 0.4, "check_step": False}
    auto = simulate(biped, ref, PDGravity(1600.0, 80.0), **kw)
    assert auto.info.kernel == "pinocchio"
    _assert_same(auto, simulate(biped, ref, PDGravity(1600.0, 80.0), kernel="pinocchio", **kw))
    with pytest.raises(ConfigError, match="not a piecewise quintic the kernel reads"):
        simulate(biped, ref, PDGravity(1600.0, 80.0), kernel="compiled", **kw)


def test_an_integer_beyond_a_float_is_refused_by_name_everywhere() -> None:
    """float(10**400) overflows: every check of a user number names it instead (one
    is_finite; found by the property tests in the joint map and the gait waypoints)."""
    from biped_pin._checks import is_finite
    from biped_pin.dynamics.paper import LegParams
    from biped_pin.model.subject import Subject
    from biped_pin.viz.animation import AnimationOptions

    huge = 10**400
    assert not is_finite(huge) and not is_finite(True) and not is_finite("1")
    assert is_finite(3) and is_finite(np.float64(2.5)) and not is_finite(np.nan)
    with pytest.raises(ConfigError, match="subject mass 1000"):
        Subject(mass=huge, height=1.75)
    with pytest.raises(ConfigError, match="fps = 1000"):
        AnimationOptions(fps=huge)
    leg = LegParams.from_model(biped_pin.load_model(), "right")
    with pytest.raises(ConfigError, match="armature"):
        dataclasses.replace(leg, armature=(huge, 0.0, 0.0))
