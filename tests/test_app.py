"""The app without a browser: the form maps onto the run config, a run equals the direct API
call with the same inputs, the drop-downs offer what the config accepts, bad input is one
clear error, and ``biped-pin app`` refuses a bad or busy port with exit code 2.

The page itself, in Chromium: tests/test_app_browser.py.
"""

from __future__ import annotations

import socket
import sys
from typing import Any

import numpy as np
import pytest

import biped_pin
from biped_pin.app.choices import choice_lists
from biped_pin.app.form import (
    DURATION,
    FIELDS,
    URDF_CHOICE,
    available_fields,
    default_values,
    form_config,
)
from biped_pin.app.runner import STAGES, run_app, simulate_form
from biped_pin.cli import main
from biped_pin.config import RunConfig
from biped_pin.control.laws import PDGravity
from biped_pin.control.stability import AccuracyWarning
from biped_pin.errors import ConfigError, MissingDependencyError
from biped_pin.gait.normative import gait_reference
from biped_pin.outputs.figures import FIGURES
from biped_pin.run import run_config

KP, KV, PERIOD, T = 900.0, 20.0, 1.2, 1.5  # [N m/rad], [N m s/rad], [s], [s]
# (scalar gains: with Kv = 20 the ankle's fastest pole stays inside RK4's region at dt = 1 ms)


def _values(**changes: Any) -> dict[str, Any]:
    values = default_values()
    values.update({k.replace("__", ".", 1): v for k, v in changes.items()})
    return values


def test_the_default_form_is_the_default_run() -> None:
    config, duration = form_config(default_values())
    assert duration is None
    assert config.to_dict() == RunConfig().with_overrides(model={"robot": "biped"}).to_dict()
    assert biped_pin.load_robot("biped").fingerprint == biped_pin.load_model().fingerprint


def test_every_form_row_is_a_config_key_and_missing_tables_are_skipped() -> None:
    base = RunConfig()
    has = {f.name for f in FIELDS if hasattr(getattr(base, f.table, None), f.key)}
    assert {f.name for f in available_fields()} == has
    assert {"controller.kp", "controller.kv", "simulation.dt", "gait.period"} <= has
    assert all(f.label.count("[") == f.label.count("]") for f in FIELDS)
    assert DURATION.name not in {f.name for f in FIELDS}  # not a config key


def test_a_run_from_the_form_equals_the_direct_simulate_call() -> None:
    config, duration = form_config(
        _values(controller__kp=KP, controller__kv=KV, gait__period=PERIOD, gait__cycles=1,
                run__duration=T)
    )  # fmt: skip
    app_result = simulate_form(config, duration)
    bm = biped_pin.load_model()
    ref = gait_reference(bm, period=PERIOD, cycles=1)  # transitions: one period, as [gait]
    direct = biped_pin.simulate(bm, ref, PDGravity(kp=KP, kv=KV), duration=T, dt=1e-3)
    assert app_result.t[-1] == pytest.approx(T, abs=1e-12) == direct.t[-1]
    for key in ("q", "v", "tau"):
        np.testing.assert_allclose(
            getattr(app_result, key), getattr(direct, key), rtol=0, atol=1e-12
        )
    assert app_result.summary().to_text() == direct.summary().to_text()


def test_subject_and_actuator_boxes_reach_the_model() -> None:
    """50 kg / 1.55 m and J = 5e-6 kg m^2 behind N = 100 (armature J N^2 = 0.05 kg m^2)."""
    from biped_pin.model.actuator import Actuator
    from biped_pin.model.subject import Subject

    config, _ = form_config(
        _values(subject__mass=50.0, subject__height=1.55, actuator__gear_ratio=100.0,
                actuator__rotor_inertia=5e-6, gait__cycles=1, run__duration=1.0)
    )  # fmt: skip
    app_result = simulate_form(config, 1.0)
    bm = biped_pin.load_model(
        subject=Subject(mass=50.0, height=1.55),
        actuator=Actuator(gear_ratio=100.0, rotor_inertia=5e-6),
    )
    assert app_result.info.model_fingerprint == bm.fingerprint
    assert bm.fingerprint != biped_pin.load_model().fingerprint
    kp, kv = config.controller.gains(bm)  # empty gain boxes: the bandwidth gains of this model
    direct = biped_pin.simulate(
        bm, gait_reference(bm, cycles=1), PDGravity(kp=kp, kv=kv), duration=1.0, dt=1e-3
    )
    np.testing.assert_allclose(app_result.tau, direct.tau, rtol=0, atol=1e-12)


def test_a_shorter_simulation_time_is_the_start_of_the_full_run() -> None:
    """Causality of the initial-value problem: the first T seconds do not depend on how long
    the run goes on (fixed-step RK4: the same steps, the same numbers)."""
    config, _ = form_config(_values(gait__cycles=1))
    full = run_config(config)
    short = simulate_form(config, T)
    n = len(short.t)
    assert full.duration > T + 1.0 and short.duration == pytest.approx(T)
    np.testing.assert_array_equal(short.t, full.t[:n])
    np.testing.assert_allclose(short.q, full.q[:n], rtol=0, atol=1e-13)
    np.testing.assert_allclose(short.tau, full.tau[:n], rtol=0, atol=1e-9)
    assert simulate_form(config).summary().to_text() == full.summary().to_text()


def test_the_drop_downs_offer_exactly_what_the_config_accepts(biped: Any) -> None:
    lists = choice_lists()
    tables = {"kind": "controller", "integrator": "simulation", "kernel": "simulation",
              "control": "simulation", "file_mode": "gait"}  # fmt: skip
    assert set(lists) == {*tables, "source", "robot"}
    for key, entries in lists.items():
        assert len(entries) >= 2 and len(set(entries)) == len(entries), key
    for key, table in tables.items():
        for entry in lists[key]:
            assert getattr(getattr(RunConfig().with_overrides(**{table: {key: entry}}), table),
                           key) == entry  # fmt: skip
        with pytest.raises(ConfigError, match=key):
            RunConfig().with_overrides(**{table: {key: "no-such-" + key}})
    for source in lists["source"]:  # checked when the reference is built
        assert gait_reference(biped, source=source, cycles=1).duration > 0
    with pytest.raises(biped_pin.BipedError, match="no-such-source"):
        gait_reference(biped, source="no-such-source")
    with pytest.raises(biped_pin.BipedError, match="no-such-robot"):
        biped_pin.load_robot("no-such-robot")
    assert "biped" in lists["robot"] and "opensim" in lists["source"]


def test_the_form_keeps_what_it_does_not_show() -> None:
    base = RunConfig().with_overrides(
        gait={"waypoints": "events", "phase_shift": 0.4},
        simulation={"record_every": 2},
        model={"armature": 0.02},
    )
    values = default_values(base)
    config, _ = form_config({**values, "controller.kp": KP}, base)
    assert (
        config.to_dict()
        == base.with_overrides(controller={"kp": KP}, model={"robot": "biped"}).to_dict()
    )


def test_gains_per_joint_from_a_toml_are_kept_not_shown(biped: Any) -> None:
    kp = {"hip": 1200.0, "knee": 900.0, "ankle": 300.0}  # [N m/rad] by role
    base = RunConfig().with_overrides(controller={"kp": kp})
    names = {f.name for f in available_fields(base)}
    assert "controller.kp" not in names and "controller.kv" in names
    config, _ = form_config({**default_values(base), "controller.kv": 70.0}, base)
    assert dict(config.controller.kp) == kp and config.controller.kv == 70.0


def test_the_urdf_choice_uses_the_typed_paths() -> None:
    config, _ = form_config(_values(model__robot=URDF_CHOICE, model__urdf=" my.urdf ",
                                    model__joint_map="map.toml"))  # fmt: skip
    assert (config.model.robot, config.model.urdf, config.model.joint_map) == (
        None, "my.urdf", "map.toml",
    )  # fmt: skip
    config, _ = form_config(_values(model__robot="talos", model__urdf="ignored.urdf"))
    assert (config.model.robot, config.model.urdf) == ("talos", None)
    with pytest.raises(ConfigError, match="needs a URDF"):
        form_config(_values(model__robot=URDF_CHOICE))


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"gait__period": -1.0}, r"\[gait\] period = -1.0"),
        ({"controller__kp": 0.0}, r"\[controller\] kp = 0.0 must be > 0"),
        ({"simulation__dt": float("nan")}, r"dt = nan must be finite"),
        ({"run__duration": "long"}, r"simulation time = 'long'"),
    ],
)
def test_bad_form_input_is_one_config_error(changes: dict[str, Any], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        form_config(_values(**changes))


def test_run_app_reports_every_stage_in_order_and_builds_what_the_page_shows() -> None:
    seen: list[tuple[float, str]] = []
    config, _ = form_config(_values(gait__cycles=1))
    out = run_app(config, 1.0, fps=10.0, on_stage=lambda f, s: seen.append((f, s)))
    assert seen == [(i / 5, s) for i, s in enumerate(STAGES)]
    assert out.result.duration == pytest.approx(1.0) == out.animation.duration
    assert out.animation.n_frames == 11  # t = 0, 0.1, ... 1.0 [s] at 10 frames/s
    n = len(out.model.visual_model.geometryObjects)
    assert out.animation.n_meshes == out.animation.n_ghost_meshes == n > 0
    assert [f.spec.stem for f in out.figures] == [
        f.stem for f in FIGURES if f.applies is None or f.applies(out.result)
    ]
    assert all(f.png[:8] == b"\x89PNG\r\n\x1a\n" for f in out.figures)
    assert out.scene_html.lstrip().lower().startswith("<!doctype html")


@pytest.fixture
def panel() -> Any:
    return pytest.importorskip("panel")


def test_the_app_object_runs_and_shows_the_direct_result(panel: Any) -> None:
    from biped_pin.app import BipedApp

    app = BipedApp(fps=10.0).set(
        controller__kp=KP, controller__kv=KV, gait__cycles=1, run__duration=T
    )
    out = app.run()
    assert out is not None and app.last is out
    bm = biped_pin.load_model()
    with pytest.warns(AccuracyWarning) as caught:  # Kv = 20: RK4 at 1 ms is a few % off
        direct = biped_pin.simulate(
            bm, gait_reference(bm, cycles=1), PDGravity(kp=KP, kv=KV), duration=T, dt=1e-3
        )
    assert out.warnings == tuple(f"AccuracyWarning: {w.message}" for w in caught)
    import html

    assert html.escape(direct.summary().to_text()) in app.summary.object
    assert app.progress.value == 100 and 'data-state="done"' in app.status.object
    assert app.status_text.endswith("1 warning (see the summary)")
    assert html.escape(out.warnings[0]) in app.summary.object
    assert "srcdoc=" in app.animation.object
    assert [p.alt_text for p in app.plots.objects[1::2]] == [
        f.stem for f in FIGURES if f.applies is None or f.applies(direct)
    ]
    assert app.run_button.disabled is False


def test_the_app_shows_a_failed_run_and_survives(panel: Any) -> None:
    from biped_pin.app import BipedApp

    app = BipedApp().set(simulation__dt=0.5, gait__cycles=1)  # far outside RK4's region
    assert app.run() is None
    assert 'data-state="error"' in app.status.object and "dt" in app.status.object
    assert app.progress.value == 0 and app.last is None
    app.set(simulation__dt=1e-3, run__duration=0.2)
    assert app.run() is not None and 'data-state="done"' in app.status.object
    with pytest.raises(ConfigError, match=r"no input 'controller\.gain'"):
        app.set(controller__gain=1.0)


def test_a_bad_frame_rate_is_refused_when_the_app_is_made(panel: Any) -> None:
    from biped_pin.app import BipedApp

    with pytest.raises(ConfigError, match=r"fps = 0.5 must lie in \[1, 240\]"):
        BipedApp(fps=0.5)


def test_without_panel_the_app_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    from biped_pin.app.ui import require_panel

    monkeypatch.setitem(sys.modules, "panel", None)
    with pytest.raises(MissingDependencyError, match=r"app"):
        require_panel()


@pytest.mark.parametrize("port", ["70000", "-1"])
def test_a_bad_port_is_one_line_and_exit_2(port: str, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("panel")
    assert main(["app", "--port", port]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"port = {port}" in err[0] and "0..65535" in err[0]


def test_a_busy_port_is_one_line_and_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("panel")
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        busy = s.getsockname()[1]
        assert main(["app", "--port", str(busy)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"127.0.0.1:{busy}" in err[0] and "--port 0" in err[0]
