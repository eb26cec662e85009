"""The run TOML schema: defaults, strict keys and types, docs and example kept in sync."""

from __future__ import annotations

import re
import sys
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from biped_pin.config import RunConfig, load_config
from biped_pin.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]


def test_example_holds_every_key_with_its_default() -> None:
    data = tomllib.loads((ROOT / "examples" / "run.toml").read_text())
    example = RunConfig.from_dict(data)
    default = RunConfig()
    for section in ("gait", "controller", "simulation", "environment"):
        assert getattr(example, section) == getattr(default, section)
    for section in fields(RunConfig):
        sub = getattr(default, section.name)
        documented = set(
            re.findall(r"^#? ?(\w+) =", (ROOT / "examples" / "run.toml").read_text(), re.M)
        )
        for f in fields(sub):
            assert f.name in documented, f"{section.name}.{f.name} missing from examples/run.toml"


def test_docs_list_every_key() -> None:
    doc = (ROOT / "docs" / "configuration.md").read_text()
    for section in fields(RunConfig):
        assert f"## `[{section.name}]`" in doc
        for f in fields(getattr(RunConfig(), section.name)):
            assert f"| `{f.name}` |" in doc, f"{section.name}.{f.name} undocumented"


def test_digest_is_stable_and_discriminates() -> None:
    a, b = RunConfig(), RunConfig.from_dict({"controller": {"bandwidth": 50.0}})
    assert a.digest() == b.digest()
    assert a.digest() != a.with_overrides(controller={"kp": 900.0}).digest()
    assert RunConfig.from_dict(a.to_dict()) == a


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({"simulaton": {}}, r"unknown table\(s\) \['simulaton'\]"),
        ({"simulation": {"dtt": 1}}, r"unknown key\(s\) \['dtt'\]; valid keys are"),
        ({"simulation": {"dt": "fast"}}, "dt = 'fast' must be float/int"),
        ({"simulation": {"dt": -1.0}}, r"\[simulation\] dt = -1.0 must be finite and > 0"),
        ({"simulation": {"dt": float("nan")}}, "must be finite"),
        ({"simulation": {"integrator": "euler"}}, "integrator = 'euler' is unknown; choose one of"),
        ({"simulation": {"kernel": "gpu"}}, "kernel = 'gpu' is unknown"),
        ({"simulation": {"saturate": 1}}, "saturate = 1 must be bool"),
        ({"simulation": {"record_every": True}}, "wrong type"),
        ({"controller": {"kind": "lqr"}}, "kind = 'lqr' is unknown; choose one of"),
        ({"controller": {"kp": -5.0}}, "kp = -5.0 must be > 0"),
        ({"controller": {"kv": [1.0, "x"]}}, "gains must be finite numbers"),
        ({"gait": {"period": 0}}, r"\[gait\] period = 0 must be finite and > 0"),
        ({"gait": {"cycles": 0}}, "cycles = 0 must be >= 1"),
        ({"gait": {"phase_shift": 1.5}}, r"phase_shift = 1.5 must be in \[0, 1\)"),
        ({"model": {"robot": "bolt", "urdf": "x.urdf"}}, "either robot or urdf"),
        ({"model": []}, "must be a table"),
    ],
)
def test_bad_config_values_name_the_key(data, match) -> None:
    with pytest.raises(ConfigError, match=match):
        RunConfig.from_dict(data)


def test_load_config_errors(tmp_path) -> None:
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[simulation\ndt = 1")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(bad)


def test_cli_and_api_defaults_are_one_run() -> None:
    """The run the CLI makes from defaults = the README's Python example: the same reference
    (transition_time: one period in both) and the same gains (bandwidth_gains)."""
    import biped_pin
    from biped_pin.config import bandwidth_gains
    from biped_pin.gait.normative import gait_reference
    from biped_pin.run import prepare

    run = prepare(RunConfig())
    bm = biped_pin.load_model()
    ref = gait_reference(bm, period=1.1, cycles=3)
    assert run.reference.duration == ref.duration == 1.1 * 5
    for t in np.linspace(0.0, ref.duration, 37):
        for a, b in zip(run.reference(t), ref(t), strict=True):
            np.testing.assert_array_equal(a, b)
    kp, kv = bandwidth_gains(bm)
    assert run.controller.kp == kp and run.controller.kv == kv


def test_subject_and_actuator_tables() -> None:
    import biped_pin
    from biped_pin.run import build_model

    cfg = RunConfig.from_dict(
        {"subject": {"mass": 50.0}, "actuator": {"gear_ratio": 100, "rotor_inertia": 5e-6}}
    )
    bm = build_model(cfg)
    assert bm.subject == biped_pin.Subject(mass=50.0, height=1.75)
    np.testing.assert_allclose(bm.armature, 0.05)
    for data, words in (
        ({"subject": {"mass": 500.0}}, "[subject] subject mass 500.0 [kg] is outside 20..200"),
        ({"actuator": {"rotor_inertia": 1e-6}}, "[actuator]: unknown key(s) [], missing"),
        ({"subject": {"height": 1.6}, "model": {"robot": "talos"}}, "only the shipped biped"),
        ({"actuator": {"gear_ratio": 9, "rotor_inertia": 1e-6}, "model": {"armature": 0.1}},
         "not both"),
        ({"controller": {"bandwidth": 0.0}}, "[controller] bandwidth = 0.0 must be"),
    ):  # fmt: skip
        with pytest.raises(ConfigError) as info:
            RunConfig.from_dict(data)
        assert words in str(info.value)
