"""What a run from a user's gait file shows: the report's run information carries the file's
record, Fig. 8 and the summary take the cycle from the run's own gait timing (a trial's
measured window, a ``period = "file"`` cycle), and the app's period box takes ``file``.

Each gait file is written here with known content (timing, heel strikes, columns), so the
truths are the file's: its SHA-256 (hashlib), its span and period, and the fit RMS worked out
from the recorded desired angles at the file's own samples (docs/conventions.md, shipped
biped: knee flexion = -q)."""

from __future__ import annotations

import hashlib
import html
import re
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from biped_pin.app.choices import choice_lists
from biped_pin.app.form import FIELDS, default_values, field_choices, form_config
from biped_pin.cli import main
from biped_pin.config import RunConfig
from biped_pin.errors import ConfigError
from biped_pin.run import build_model, build_reference
from biped_pin.sim.result import SimulationResult
from biped_pin.viz.compare import distinguishing_settings
from biped_pin.viz.results import model_for_result

JOINTS = ("hip", "knee", "ankle")
NAMES = ["time", *(f"{s}_{j}_angle" for s in ("right", "left") for j in JOINTS)]
TRIAL_PERIOD = 0.3  # [s] of the trial file's motion: fast, so the fit error shows
STRIKES = (0.1, 1.3, 2.5)  # right heel strikes [s] of the cycle file: two cycles of 1.2 s


def _angles(p: np.ndarray) -> np.ndarray:
    """Hip, knee, ankle [deg] at p cycles: periodic, of gait size, knee flexed."""
    w = 2 * np.pi * p
    return np.stack(
        [20 * np.sin(w) - 5, 30 - 25 * np.cos(w) + 5 * np.sin(2 * w), 7 * np.sin(w + 0.3)], -1
    )


def _write(path: Path, t: np.ndarray, p: np.ndarray, header: list[str]) -> Path:
    rows = np.column_stack([t, _angles(p), _angles(p - 0.5)])
    lines = [f"# {h}" for h in ["in_degrees = yes", *header]] + [",".join(NAMES)]
    lines += [",".join(repr(float(x)) for x in row) for row in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def _trial_file(folder: Path) -> Path:
    t = np.round(np.arange(0.0, 1.0 + 1e-9, 0.01), 10)  # a 1.0 s trial at 100 Hz
    return _write(folder / "trial.csv", t, t / TRIAL_PERIOD, [])


def _cycle_file(folder: Path) -> Path:
    t = np.round(np.arange(STRIKES[0], STRIKES[-1] + 1e-9, 0.01), 10)
    heel = "heel_strikes = " + ", ".join(f"{s:g}" for s in STRIKES)
    return _write(folder / "cycles.csv", t, (t - STRIKES[0]) / 1.2, [heel])


def _simulate(tmp_path: Path, gait: str, capsys: Any) -> tuple[Path, str]:
    toml = tmp_path / "run.toml"
    toml.write_text(f"[gait]\n{gait}\n")
    out = tmp_path / "run"
    args = ["simulate", "--config", str(toml), "--out", str(out), "--quiet", "--no-report",
            "--no-figures", "--kernel", "pinocchio"]  # fmt: skip
    assert main(args) == 0
    return out, capsys.readouterr().out


def _report(tmp_path: Path, out: Path) -> tuple[str, str]:
    """``biped-pin report`` of a run folder: the page's text and Fig. 8's SVG."""
    page, figs = tmp_path / "report.html", tmp_path / "figs"
    args = ["report", str(out), "-o", str(page), "--no-animation", "--figures-dir", str(figs)]
    assert main(args) == 0
    return html.unescape(page.read_text()), (figs / "fig8_sequence.svg").read_text()


def _rms_in(page: str, role: str) -> float:
    match = re.search(rf"{role.replace('_', ' ')} (\d+\.\d+) deg", page)
    assert match is not None, role
    return float(match.group(1))


def test_a_trial_run_shows_its_file_and_its_measured_window(tmp_path, capsys) -> None:
    path = _trial_file(tmp_path)
    # config.json will say period 1.1 s, 1 cycle, 0.3 s transitions: a cycle [0.3, 1.4] s,
    # not the trial's window [0.3, 1.3] s (0.3 s transition + the file's 1.0 s)
    gait = f'file = "{path.name}"\nfile_mode = "trial"\ncycles = 1\ntransition_time = 0.3'
    out, printed = _simulate(tmp_path, gait, capsys)
    result = SimulationResult.from_npz(out / "results.npz")
    assert result.info.gait is not None and result.info.gait.trial
    window = "the measured trial window, 1.000 s (the gait file followed in time"
    assert window in printed and "cycle(s)" not in printed.split("gait file ")[0]
    assert window in result.summary().to_text()
    page, fig8 = _report(tmp_path, out)
    assert "t = 0.30 .. 1.30 s" in fig8  # Fig. 8 draws the trial window
    assert "The measured trial window, 1.000 s" in page and "1 cycle(s)" not in page
    # the run-information table: path, SHA-256, columns, periods, fit RMS per role [deg]
    assert f"<td>gait file</td><td>{path} (SHA-256 " in page
    assert hashlib.sha256(path.read_bytes()).hexdigest() in page
    assert "time [s]; angles [deg]: " in page and "right knee <- right_knee_angle" in page
    assert "mode trial: followed in time, 1.000 s" in page
    t_file = np.round(np.arange(0.0, 1.0 + 1e-9, 0.01), 10)
    rows = np.searchsorted(result.t, t_file + 0.3 - 1e-9)
    np.testing.assert_allclose(result.t[rows], t_file + 0.3, atol=1e-9)
    k = result.index("right_knee")
    knee = np.degrees(-result.q_des[rows, k])  # shipped biped: q = -knee flexion
    rms = float(np.sqrt(np.mean((knee - _angles(t_file / TRIAL_PERIOD)[:, 1]) ** 2)))
    assert rms > 0.01  # a fast trial: the 0.044 s knots leave a visible error
    assert _rms_in(page, "right_knee") == pytest.approx(rms, abs=6e-4)  # printed to 1e-3
    for role in ("right_hip", "right_ankle", "left_hip", "left_knee", "left_ankle"):
        assert 0 < _rms_in(page, role) < 1.0, role


def test_a_period_from_the_file_gives_fig8_its_cycle(tmp_path, capsys) -> None:
    path = _cycle_file(tmp_path)
    gait = f'file = "{path.name}"\nperiod = "file"\ncycles = 2\ntransition_time = 0.4'
    out, printed = _simulate(tmp_path, gait, capsys)
    assert "steady gait, 2 cycle(s) of 1.200 s" in printed  # the heel strikes' 1.2 s
    page, fig8 = _report(tmp_path, out)
    # cycles start after the 0.4 s transition, 1.2 s each: the middle one (k = 1)
    assert "t = 1.60 .. 2.80 s" in fig8
    assert "Steady gait, 2 cycle(s) of 1.200 s" in page
    assert "mode cycle: mean of 2 cycle(s), measured period 1.200 s, run at period 1.2 s" in page
    # side by side with a run without a gait file, the file's rows tell the runs apart
    result = SimulationResult.from_npz(out / "results.npz")
    plain = replace(result, info=replace(result.info, extra={}))
    model = model_for_result(result)
    names, rows = distinguishing_settings([("plain", plain, model), ("file", result, model)])
    row = rows[names.index("gait file")]
    assert row[0] == "" and row[1].startswith(f"{path} (SHA-256 ")


def test_the_app_period_box_takes_a_number_or_file(tmp_path) -> None:
    path = _cycle_file(tmp_path)
    field = next(f for f in FIELDS if f.name == "gait.period")
    assert field_choices(field) == ("file",) == choice_lists()["period"]
    values = default_values()
    assert (
        values["gait.period"] == "1.1" and float(values["gait.period"]) == RunConfig().gait.period
    )
    values.update({"gait.file": str(path), "gait.period": "file"})
    config, _ = form_config(values)
    assert config.gait.period == "file"
    assert build_reference(config, build_model(config)).period == pytest.approx(1.2, abs=1e-12)
    assert form_config({**values, "gait.period": " 1.25 "})[0].gait.period == 1.25
    assert form_config({**values, "gait.period": 0.9})[0].gait.period == 0.9
    with pytest.raises(ConfigError, match=r"\[gait\] period = 'fast': type a number or one of"):
        form_config({**values, "gait.period": "fast"})
    with pytest.raises(ConfigError, match=r"period = 'file': give a number \[s\], or \"file\""):
        form_config({**values, "gait.file": "", "gait.period": "file"})  # no file to measure


def test_the_app_widget_shows_the_period_as_text() -> None:
    pytest.importorskip("panel")
    from biped_pin.app import BipedApp

    app = BipedApp(fps=10.0)
    assert app.widgets["gait.period"].value == "1.1"
    app.set(gait__period=1.3)
    assert form_config(app.values())[0].gait.period == 1.3
    app.set(gait__period="file")
    assert app.values()["gait.period"] == "file"
