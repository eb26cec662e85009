"""The ``[environment]`` table and the CLI flags of ``biped-pin simulate``: what reaches the
physics (the support force is the fraction of body weight), bad input as one clear error."""

from __future__ import annotations

import math

import numpy as np
import pytest

import biped_pin
from biped_pin.cli import main
from biped_pin.config import RunConfig
from biped_pin.environment import (
    FOOT_GROUND,
    BodyWeightSupport,
    Environment,
    GuidanceSpring,
    JointFriction,
    PassiveMoments,
    Spasticity,
    gait_belt_speed,
)
from biped_pin.errors import ConfigError
from biped_pin.model.joint_map import ROLES
from biped_pin.sim.result import SimulationResult

G = 9.81  # [m/s^2], docs/conventions.md
# a short treadmill run: one 0.6 s cycle, 0.3 s transitions, an exoskeleton drive on every
# joint (its armature J N^2 keeps the light foot stable at the contact step of 0.5 ms)
SHORT = ["--cycles", "1", "--period", "0.6", "--gear-ratio", "100", "--rotor-inertia", "5e-6"]
_BELT = {"pelvis": "treadmill", "reference": "belt"}


def test_no_environment_table_is_the_papers_run() -> None:
    """No key set: nothing acts, no environment reaches simulate, and the table is left out
    of the config's data, so the run's identity (digest) is that of a config without it."""
    assert RunConfig().environment.build(biped_pin.load_model(), period=1.1) is None
    assert "environment" not in RunConfig().to_dict()
    explicit = RunConfig.from_dict({"environment": {"pelvis": "fixed", "support": 0.0}})
    assert explicit.digest() == RunConfig().digest()
    moved = RunConfig.from_dict({"environment": {"pelvis": "treadmill"}})
    assert moved.digest() != RunConfig().digest()


def test_every_key_builds_the_environment_it_names(biped) -> None:
    table = {
        "pelvis": "treadmill",
        "support": 0.3,
        "support_stiffness": 5000.0,
        "passive": True,
        "passive_scale": 1.5,
        "friction_viscous": 0.2,
        "friction_coulomb": 0.5,
        "spasticity_gain": 2.0,
        "spasticity_threshold": 1.0,
        "spasticity_joints": ["right_ankle", "left_ankle"],
        "spasticity_direction": "positive",
    }
    config = RunConfig.from_dict({"environment": table, "gait": {"period": 1.2}})
    env = config.environment.build(biped, period=1.2)
    assert env == Environment(
        pelvis="treadmill",
        contact=FOOT_GROUND,
        belt_speed=gait_belt_speed(biped, 1.2),  # the default: stride / period
        support=BodyWeightSupport(0.3, 5000.0),
        passive=PassiveMoments(1.5),
        friction=JointFriction(0.2, 0.5),
        spasticity=Spasticity(2.0, 1.0, ("right_ankle", "left_ankle"), "positive"),
    )


def test_defaults_that_depend_on_the_pelvis(biped) -> None:
    """Contact is on with a free pelvis and off with the fixed one; spasticity without joints
    acts on every mapped joint; a stopped belt is 0 m/s."""
    free = RunConfig.from_dict({"environment": {"pelvis": "planar", "belt_speed": 0}})
    env = free.environment.build(biped, period=1.1)
    assert env.contact == FOOT_GROUND and env.belt_speed == 0.0 and env.support is None
    assert env.guidance is None and env.foot_points == ("heel", "mtp", "toe")
    guided = free.with_overrides(
        environment={"guidance_tilt_stiffness": 400.0, "foot_points": ["heel", "mtp"]}
    )
    env = guided.environment.build(biped, period=1.1)
    assert env.guidance == GuidanceSpring(0.0, 0.0, 400.0, 0.0)
    assert env.foot_points == ("heel", "mtp")
    hanging = RunConfig.from_dict(
        {"environment": {"spasticity_gain": 1.0, "spasticity_threshold": 0.5}}
    )
    env = hanging.environment.build(biped, period=1.1)
    assert env.pelvis == "fixed" and env.contact is None
    assert set(env.spasticity.joints) == set(ROLES)


@pytest.mark.parametrize(
    ("table", "words"),
    [
        ({"pelvis": "floating"}, "pelvis = 'floating' is unknown; choose one of ['fixed',"),
        ({"support": 0.3}, "support = 0.3 needs a free pelvis; set pelvis = 'treadmill'"),
        ({"pelvis": "treadmill", "support": 30}, "support = 30 must be a fraction of body"),
        ({"pelvis": "treadmill", "support": -0.1}, "support = -0.1 must be finite and >= 0"),
        ({"pelvis": "treadmill", "support": "30 %"}, "support = '30 %' must be float/int"),
        ({"contact": 1}, "contact = 1 must be bool"),
        ({"pelvis": "treadmill", "guidance_stiffness": 100.0}, "set pelvis = 'planar'"),
        ({"belt_speed": math.inf}, "belt_speed = inf must be finite"),
        ({"friction_viscous": -1.0}, "friction_viscous = -1.0 must be finite and >= 0"),
        ({"spasticity_gain": 2.0}, "spasticity_gain needs spasticity_threshold [rad/s]"),
        ({"spasticity_threshold": 1.0}, "spasticity_threshold without spasticity_gain"),
        (
            {"spasticity_gain": 2.0, "spasticity_threshold": 1.0, "spasticity_direction": "up"},
            "spasticity direction 'up' unknown",
        ),
        ({"passiv": True}, "unknown key(s) ['passiv']; valid keys are ['pelvis'"),
        ({"pelvis": "treadmill", "foot_points": ["toe"]}, "need 'heel' and 'mtp'"),
        ({"pelvis": "treadmill", "guidance_tilt_stiffness": 50.0}, "set pelvis = 'planar'"),
        # the belt reference's options (one check: gait.treadmill.check_belt_options)
        ({"pelvis": "treadmill", "double_support": 0.5}, "set reference = 'belt' too, or drop"),
        ({**_BELT, "belt_preset": "run"}, "belt_preset = 'run' is unknown; choose one of"),
        ({**_BELT, "double_support": 1.5}, "double_support = 1.5, lead_in = 0.2, transition_lift"),
        ({**_BELT, "transition_lift": -0.1}, "transition_lift = -0.1: give double_support and"),
        ({**_BELT, "lead_in": 0}, "lead_in = 0.0, transition_lift = 1.0: give double_support"),
        ({**_BELT, "belt_blend": 0.4}, "belt_blend = 0.4: need 0.3 <= stance_end <= 0.8, 0 <="),
        ({**_BELT, "pre_strike": 0.2}, "pre_strike = 0.2, belt_blend = 0.1: need"),
        ({**_BELT, "double_support": "half"}, "double_support = 'half' must be float/int"),
    ],
)
def test_bad_environment_keys_name_the_key_and_the_fix(table, words) -> None:
    with pytest.raises(ConfigError) as info:
        RunConfig.from_dict({"environment": table})
    assert words in str(info.value)
    assert "[environment]" in str(info.value)


def test_a_spastic_joint_the_robot_lacks_is_named(biped) -> None:
    config = RunConfig.from_dict(
        {
            "model": {"robot": "bolt"},
            "environment": {"spasticity_gain": 1.0, "spasticity_threshold": 0.5},
        }
    )
    bolt = biped_pin.load_robot("bolt")
    assert config.environment.build(bolt, period=1.1).spasticity.joints == tuple(bolt.roles)
    ankles = config.with_overrides(environment={"spasticity_joints": ["right_ankle"]})
    with pytest.raises(ConfigError, match=r"\['right_ankle'\] are not roles of 'bolt'"):
        ankles.environment.build(bolt, period=1.1)


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--pelvis", "floating"], "argument --pelvis: invalid choice: 'floating'"),
        (["--support", "0.3"], "support = 0.3 needs a free pelvis; set pelvis = 'treadmill'"),
        (["--pelvis", "treadmill", "--support", "1.2"], "must be a fraction of body weight"),
        (["--spasticity-gain", "2"], "spasticity_gain needs spasticity_threshold"),
        (["--reference", "belt"], "reference = 'belt' adapts the gait to a moving belt"),
        (["--pelvis", "treadmill", "--reference", "x"], "argument --reference: invalid choice"),
        (["--pelvis", "treadmill", "--lead-in", "0.1"], "lead_in set the belt reference's"),
        (
            ["--pelvis", "treadmill", "--reference", "belt", "--double-support", "2"],
            "[environment] double_support = 2.0, lead_in = 0.2",
        ),
        (["--pelvis", "treadmill", "--belt-preset", "x"], "argument --belt-preset: invalid"),
    ],
)
def test_bad_environment_flags_are_one_line_exit_2(tmp_path, capsys, args, words) -> None:
    out = tmp_path / "o"
    assert main(["simulate", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err
    assert not any(out.glob("*.npz"))  # refused before any run


def test_treadmill_with_support_from_the_command_line(tmp_path, capsys) -> None:
    """--pelvis treadmill --support 0.3: the run stands on the belt with a constant support
    force of 0.3 x body weight = 0.3 x 75 kg x 9.81 m/s^2 = 220.725 N at every sample; the
    belt runs at stride / period; the record, the config and the printed summary say so."""
    out = tmp_path / "o"
    args = ["simulate", "--pelvis", "treadmill", "--support", "0.3", *SHORT]
    assert main([*args, "--out", str(out), "--quiet", "--no-report", "--no-figures"]) == 0
    printed = capsys.readouterr().out
    r = SimulationResult.from_npz(out / "results.npz")
    assert r.environment is not None and r.environment.pelvis == "treadmill"
    np.testing.assert_allclose(r.environment.support, 0.3 * 75.0 * G, rtol=1e-12)
    assert r.environment.body_weight == pytest.approx(75.0 * G, rel=1e-12)
    env = r.info.environment
    assert env["belt_speed"] == pytest.approx(gait_belt_speed(biped_pin.load_model(), 0.6))
    assert r.info.dt == 5e-4  # the default step of a contact run
    assert "Lyapunov certificate of eq. 29 does not hold" in printed
    assert "pelvis treadmill" in printed and "body-weight support: 30 % (constant)" in printed


def _contact_run(support: float = 0.3) -> SimulationResult:
    """A synthetic treadmill record: two 1 s cycles after a 0.5 s transition, right foot
    F_z = 600 max(sin(2 pi (t - 0.5)), 0) [N], the left foot half a cycle later, F_y = -0.1 F_z,
    at 1 ms; body weight 735.75 N."""
    from biped_pin.sim.environment_record import WORK_TERMS, EnvironmentRecord
    from biped_pin.sim.result import ARRAY_KEYS, GaitTiming, RunInfo

    t = np.arange(0.0, 3.0 + 5e-4, 1e-3)
    ph = 2 * np.pi * (t - 0.5)
    fz = np.stack([600 * np.maximum(np.sin(ph), 0), 600 * np.maximum(-np.sin(ph), 0)], axis=1)
    n = len(t)
    record = EnvironmentRecord(
        pelvis="treadmill", root_names=("pelvis_z",), sides=("right", "left"),
        body_weight=735.75, root_q=np.zeros((n, 1)), root_v=np.zeros((n, 1)),
        grf_fy=-0.1 * fz, grf_fz=fz, cop_y=np.zeros((n, 2)),
        support=np.full(n, support * 735.75), contact_energy=np.zeros(n),
        work=np.zeros((n, len(WORK_TERMS))),
    )  # fmt: skip
    arrays = {k: np.zeros((n, 1)) for k in ARRAY_KEYS}
    arrays.update(t=t, **{k: np.zeros(n) for k in ("V", "Vdot", "kinetic", "potential")})
    info = RunInfo(
        model_name="synthetic", model_fingerprint="0" * 16, model_source="test",
        joint_names=("right_knee_joint",),
        roles={"right_knee": {"index": 0, "joint": "right_knee_joint", "sign": -1, "offset": 0}},
        controller="pd-gravity", kp=None, kv=None, integrator="rk4", dt=1e-3,
        control="continuous", control_period=None, gait=GaitTiming(0.0, 0.5, 1.0, 2, 3.0),
        environment={"pelvis": "treadmill", "contact": {"dissipation": 2.0},
                     "support": {"fraction": support, "stiffness": 0.0, "z_ref": 0.0}},
    )  # fmt: skip
    return SimulationResult(**arrays, info=info, environment=record)


def test_ground_force_figure_over_the_cycle_with_events_and_weight_lines() -> None:
    """Drawn only with foot contact; per steady cycle the feet's F_z against 0..100 %; heel
    strike where F_z rises through 20 N: right at asin(20/600) / (2 pi) of the cycle, left
    half a cycle later; toe off symmetric before 50 % and 100 %; lines at W and 0.7 W."""
    from biped_pin.outputs.figures import figure_specs

    r = _contact_run()
    stems = [f.stem for f in figure_specs(r)]
    assert "ground_forces" in stems and "lyapunov" not in stems  # eq. 29 does not apply
    assert "ground_forces" not in [f.stem for f in figure_specs(_synthetic_fixed())]
    fig = next(f for f in figure_specs(r) if f.stem == "ground_forces").draw(r, None, None)
    ax_z = fig.axes[0]
    curves = [ln for ln in ax_z.lines if ln.get_label() == "right foot"]
    x, y = curves[0].get_data()
    np.testing.assert_allclose(x[[0, -1]], [0.0, 100.0])
    np.testing.assert_allclose(y, 600 * np.maximum(np.sin(2 * np.pi * x / 100), 0), atol=1e-9)
    onset = 100 * math.asin(20 / 600) / (2 * math.pi)  # [% of the cycle]

    def marks(marker: str, colour: str) -> np.ndarray:
        lines = [ln for ln in ax_z.lines if (ln.get_marker(), ln.get_color()) == (marker, colour)]
        return np.concatenate([ln.get_xdata() for ln in lines])

    # one per cycle and foot, to the sampling step (1 ms = 0.1 % of the cycle)
    np.testing.assert_allclose(marks("v", "tab:blue"), [onset, onset], atol=0.11)
    np.testing.assert_allclose(marks("v", "tab:orange"), [50 + onset] * 2, atol=0.11)
    np.testing.assert_allclose(marks("^", "tab:blue"), [50 - onset] * 2, atol=0.11)
    levels = sorted(ln.get_ydata()[0] for ln in ax_z.lines if ln.get_linestyle() in ("--", ":"))
    assert levels == pytest.approx([0.7 * 735.75, 735.75])


def _synthetic_fixed() -> SimulationResult:
    import dataclasses

    r = _contact_run()
    info = dataclasses.replace(r.info, environment=None)
    return dataclasses.replace(r, info=info, environment=None)


def test_environment_and_actuator_sweep_axes_expand_into_run_configs() -> None:
    """``environment.support``, ``environment.belt_speed``, ``environment.spasticity_gain`` and
    ``actuator.gear_ratio`` are axes of the existing <table>.<key> syntax; a bad value is
    refused when the spec loads, naming the key."""
    from biped_pin.batch import SweepSpec
    from biped_pin.errors import SweepError
    from biped_pin.run import build_model

    base = {
        "environment": {"pelvis": "treadmill", "spasticity_gain": 0.0, "spasticity_threshold": 1},
        "actuator": {"gear_ratio": 100.0, "rotor_inertia": 5e-6},
    }
    axes = {
        "environment.support": [0.0, 0.3],
        "environment.belt_speed": [0.0, 1.1],
        "environment.spasticity_gain": [1.0],
        "actuator.gear_ratio": [50.0, 100.0],
    }
    spec = SweepSpec.from_dict({"sweep": {"name": "e"}, "base": base, "axes": axes})
    assert len(spec.runs) == 8 and len({r.key for r in spec.runs}) == 8
    last = spec.runs[-1].config
    assert (last.environment.support, last.environment.belt_speed) == (0.3, 1.1)
    assert last.environment.spasticity_gain == 1.0 and last.actuator.gear_ratio == 100.0
    geared = build_model(spec.runs[0].config)  # N = 50: armature J N^2 = 5e-6 x 2500
    np.testing.assert_allclose(geared.armature, 5e-6 * 50.0**2, rtol=1e-15)
    with pytest.raises(SweepError, match=r"support = 1.5 must be a fraction of body weight"):
        SweepSpec.from_dict(
            {"sweep": {"name": "e"}, "base": base, "axes": {"environment.support": [1.5]}}
        )
    with pytest.raises(SweepError, match=r"keys of \[environment\] are \['pelvis'"):
        SweepSpec.from_dict({"sweep": {"name": "e"}, "axes": {"environment.suport": [0.1]}})


def test_a_sweep_over_support_gives_the_rows_of_single_runs(tmp_path) -> None:
    """Each row of a support sweep equals the summary of the same run made alone (every
    per-role column, motor side included); the support force of each is its fraction of
    body weight."""
    pytest.importorskip("pyarrow")
    pytest.importorskip("pandas")
    from biped_pin.batch import SweepSpec, run_sweep
    from biped_pin.run import run_config

    base = {
        "environment": {"pelvis": "treadmill"},
        "actuator": {"gear_ratio": 100.0, "rotor_inertia": 5e-6, "torque_limit": 2.0},
        "gait": {"cycles": 1, "period": 0.6, "transition_time": 0.3},
    }
    spec = SweepSpec.from_dict(
        {"sweep": {"name": "bws"}, "base": base, "axes": {"environment.support": [0.0, 0.3]}}
    )
    df = run_sweep(spec, tmp_path / "s", backend="serial").sort_values("run_index")
    assert list(df["status"]) == ["ok", "ok"], list(df["error"])
    for run, (_, row) in zip(spec.runs, df.iterrows(), strict=True):
        single = run_config(run.config)
        s = run.config.environment.support
        np.testing.assert_allclose(single.environment.support, s * 75.0 * G, rtol=1e-12)
        cols = single.summary().role_columns()
        for key, value in cols.items():
            assert row[key] == value or (math.isnan(row[key]) and math.isnan(value)), key
        assert row["environment.support"] == s
        assert row["cycle_rms_motor_torque_mean:right_knee"] > 0
    assert df["cycle_peak_motor_torque_mean:right_hip"].notna().all()


def test_belt_reference_options_from_toml_and_flags_are_the_python_api(tmp_path, capsys) -> None:
    """``belt_preset = "walk"`` is :data:`DOUBLE_SUPPORT_WALK`, a key given beside it
    overrides its value: the run's reference is ``adapt_to_belt(..., **DOUBLE_SUPPORT_WALK,
    lead_in=0.15)`` of the plain gait (1e-12 rad at every sample), the keys are in
    config.json, the options in the summary's note; the preset names are the choice list."""
    from biped_pin import choices
    from biped_pin.gait.treadmill import BELT_PRESETS, DOUBLE_SUPPORT_WALK, adapt_to_belt
    from biped_pin.run import build_reference

    assert tuple(BELT_PRESETS) == choices.BELT_PRESETS
    table = {**_BELT, "belt_preset": "walk", "lead_in": 0.15}
    config = RunConfig.from_dict({"environment": table})
    assert config.environment.belt_options() == {**DOUBLE_SUPPORT_WALK, "lead_in": 0.15}
    assert RunConfig.from_dict(config.to_dict()) == config
    # without the new keys the table's data (so a run's identity) is what it was
    assert set(RunConfig.from_dict({"environment": _BELT}).to_dict()["environment"]).isdisjoint(
        ("belt_preset", "pre_strike", "belt_blend", "double_support", "lead_in")
    )
    out = tmp_path / "o"
    args = ["simulate", "--pelvis", "treadmill", "--reference", "belt", *SHORT]
    args += ["--belt-preset", "walk", "--lead-in", "0.15", "--transition-lift", "0.5"]
    assert main([*args, "--out", str(out), "--quiet", "--no-report", "--no-figures"]) == 0
    printed = capsys.readouterr().out
    r = SimulationResult.from_npz(out / "results.npz")
    bm = biped_pin.load_model()
    plain = build_reference(RunConfig.from_dict({"gait": {"cycles": 1, "period": 0.6}}), bm)
    walk = {**DOUBLE_SUPPORT_WALK, "lead_in": 0.15, "transition_lift": 0.5}
    expected = adapt_to_belt(bm, plain, gait_belt_speed(bm, 0.6), **walk).reference
    assert np.abs(r.q_des - expected(r.t)[0]).max() < 1e-12
    assert np.abs(r.q_des - plain(r.t)[0]).max() > 0.03  # [rad]: the options act
    import json

    saved = json.loads((out / "config.json").read_text())
    env = saved["environment"]
    assert env["belt_preset"] == "walk" and env["lead_in"] == 0.15
    assert env["transition_lift"] == 0.5
    assert "rises by 0.5 of its gap to the leading heel" in printed
    assert "faded in over 0.15 of the cycle" in printed and "swing fades 0.15" in printed
    assert "rest transitions the trailing foot raised by 0.5 of its gap" in printed
