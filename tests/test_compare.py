"""Several runs side by side (``biped-pin report RUN_A RUN_B ... -o compare.html``) without a
browser: the page holds every run's samples, the settings that differ, the summaries side by
side; bad input is refused with one clear error."""

from __future__ import annotations

import base64
import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import biped_pin
from biped_pin.control.laws import PDGravity
from biped_pin.errors import ConfigError
from biped_pin.sim.closed_loop import simulate


def _swing(bm: biped_pin.BipedModel, duration: float) -> Any:
    """Both hips and knees swinging (period 1 s) from the rest pose."""
    idx = np.array([bm.index(r) for r in ("right_hip", "right_knee", "left_hip", "left_knee")])
    amp = np.array([0.4, 0.6, -0.4, 0.6]) * [bm.roles[r].sign for r in
                   ("right_hip", "right_knee", "left_hip", "left_knee")]  # fmt: skip
    w = 2 * np.pi

    class Ref:
        def __init__(self) -> None:
            self.duration = duration

        def __call__(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            tt = np.asarray(t, float)[..., None]
            q = np.broadcast_to(bm.q_rest, (*np.shape(t), bm.nq)).copy()
            v, a = np.zeros_like(q), np.zeros_like(q)
            q[..., idx] += amp * np.sin(w * tt) ** 2
            v[..., idx] = amp * w * np.sin(2 * w * tt)
            a[..., idx] = 2 * amp * w**2 * np.cos(2 * w * tt)
            return q, v, a

    return Ref()


@pytest.fixture(scope="module")
def runs(biped: biped_pin.BipedModel) -> list[tuple[str, Any, Any]]:
    a = simulate(biped, _swing(biped, 1.2), PDGravity(1600.0, 80.0), duration=1.2, dt=5e-4)
    b = simulate(biped, _swing(biped, 0.8), PDGravity(400.0, 40.0), duration=0.8, dt=1e-3)
    return [("stiff", a, biped), ("soft", b, biped)]


def _data(page: str) -> dict[str, Any]:
    return json.loads(page.split("window.BIPED_DATA = ", 1)[1].split(";</script>", 1)[0])


def _f32(b64: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(b64), dtype="<f4")


def test_compare_overlays_every_runs_curves_on_its_own_time(runs) -> None:
    from biped_pin.viz.compare import compare_html

    page = compare_html(runs)
    data = _data(page)
    assert [r["name"] for r in data["runs"]] == ["stiff", "soft"]
    for r, (_, result, _) in zip(data["runs"], runs, strict=True):  # different durations
        np.testing.assert_array_equal(_f32(r["t"]), result.t.astype(np.float32))
    torques = next(p for p in data["plots"] if p["id"] == "torques")
    series = torques["panels"][0]["series"]
    labels = [s["label"] for s in series]
    assert labels == [f"{n}: {k}" for n in ("stiff", "soft") for k in ("hip", "knee", "ankle")]
    colours = {s["label"].split(":")[0]: s["colour"] for s in series}
    assert colours["stiff"] != colours["soft"]  # one colour per run
    assert len({s["dash"] for s in series if s["run"] == 0}) == 3  # joints told apart by dash
    for s in series:  # the anatomical moment of each run: -sign * tau
        _, result, bm = runs[s["run"]]
        role = f"right_{s['label'].split(': ')[1]}"
        expected = -bm.roles[role].sign * result.tau[:, result.index(role)]
        np.testing.assert_allclose(_f32(s["y"]), expected, rtol=1e-6, atol=1e-6)


def test_compare_names_what_differs_and_puts_summaries_side_by_side(runs) -> None:
    from biped_pin.viz.compare import compare_html, distinguishing_settings

    names, rows = distinguishing_settings(runs)
    table = dict(zip(names, rows, strict=True))
    assert "Kp = 1600 I" in table["controller"][0] and "Kp = 400 I" in table["controller"][1]
    assert table["model"][0] == table["model"][1]
    assert table["simulated time"][0].startswith("1.200 s")
    assert table["simulated time"][1].startswith("0.800 s")
    page = compare_html(runs)
    legend = page.split('<ul class="runlegend">', 1)[1].split("</ul>", 1)[0]
    assert "Kp = 1600 I" in legend and "Kp = 400 I" in legend and "model:" not in legend
    assert page.count('<tr class="diff"><th>controller</th>') == 1
    assert page.count('<tr class=""><th>model</th>') == 1
    block = page.split('<div class="runs">', 1)[1]
    assert block.count("<h3>") == 2 and block.index("<h3>stiff</h3>") < block.index("<h3>soft")
    assert page.count('<iframe id="animation"') == 0 and '<button id="play"' in page


def test_compare_refuses_what_it_cannot_overlay(runs, tmp_path) -> None:
    from biped_pin.viz.compare import MAX_RUNS, compare_html, write_compare

    with pytest.raises(ConfigError, match="2 or more runs, got 1"):
        compare_html(runs[:1])
    with pytest.raises(ConfigError, match=f"at most {MAX_RUNS}"):
        compare_html(runs * MAX_RUNS)
    name, result, bm = runs[1]
    other = dataclasses.replace(result, info=dataclasses.replace(result.info, roles={"x": {}}))
    with pytest.raises(ConfigError, match="share no joint role"):
        compare_html([runs[0], (name, other, bm)])
    # a run of another robot is compared by role: a role it lacks has no curve
    few = {r: v for r, v in result.info.roles.items() if r.startswith("right_")}
    fewer = dataclasses.replace(result, info=dataclasses.replace(result.info, roles=few))
    data = _data(compare_html([runs[0], (name, fewer, bm)]))
    assert [p["id"] for p in data["plots"]] == ["fig7_right", "fig7_left", "torques", "lyapunov"]
    left = next(p for p in data["plots"] if p["id"] == "fig7_left")
    assert {s["run"] for s in left["panels"][0]["series"]} == {0}
    assert not (tmp_path / "c.html").exists()
    assert write_compare(runs, tmp_path / "c.html").stat().st_size > 100_000


def test_cli_report_of_several_runs(runs, tmp_path: Path, capsys) -> None:
    from biped_pin.cli import main

    folders = []
    for name, result, _ in runs:
        (tmp_path / name).mkdir()
        result.to_npz(tmp_path / name / "results.npz")
        folders.append(str(tmp_path / name))
    out = tmp_path / "compare.html"
    assert main(["report", *folders, "-o", str(out)]) == 0
    assert "2 runs: stiff, soft" in capsys.readouterr().out
    assert [r["name"] for r in _data(out.read_text())["runs"]] == ["stiff", "soft"]
    bad = [
        ([*folders, str(tmp_path / "none")], "does not exist"),
        ([*folders, "--figures-dir", str(tmp_path)], "apply to the report of one run"),
    ]
    for argv, message in bad:
        assert main(["report", *argv, "-o", str(tmp_path / "x.html")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0]
    assert not (tmp_path / "x.html").exists()
