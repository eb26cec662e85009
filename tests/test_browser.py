"""The exported animation in a real headless Chromium (Debian's, driven by Playwright).

Opens the standalone HTML from ``file://`` (no server) and checks: a live WebGL context, the
meshes of the scene, the clip duration (== simulated time), pause and seek (two different
images at two times, the same image at the same time), both leg colours in the pixels.
Thresholds, no golden images. Without Chromium these tests skip locally and fail in CI.
"""

from __future__ import annotations

import io
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import biped_pin
from biped_pin.control.laws import PDGravity
from biped_pin.sim.closed_loop import simulate
from biped_pin.sim.result import SimulationResult
from conftest import GEARED

FPS = 30.0
DURATION = 2.0  # [s]
VIEWPORT = {"width": 800, "height": 600}
_READY = "() => window.viewer && viewer.animator && viewer.animator.actions.length > 0"


@pytest.fixture(scope="module")
def run() -> tuple[SimulationResult, biped_pin.BipedModel]:
    bm = biped_pin.load_model(actuator=GEARED)  # Kv = 40 at dt = 2 ms needs the armature
    swing = {"right_hip": 0.5, "right_knee": 0.7, "left_hip": -0.5, "left_knee": 0.7}  # [rad]
    idx = np.array([bm.index(r) for r in swing])
    amp = np.array([a * bm.roles[r].sign for r, a in swing.items()])
    w = 2 * np.pi / 1.0

    def ref(t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        tt = np.asarray(t, float)[..., None]
        q = np.broadcast_to(bm.q_rest, (*np.shape(t), bm.nq)).copy()
        v, a = np.zeros_like(q), np.zeros_like(q)
        q[..., idx] += amp * np.sin(w * tt) ** 2
        v[..., idx] = amp * w * np.sin(2 * w * tt)
        a[..., idx] = 2 * amp * w**2 * np.cos(2 * w * tt)
        return q, v, a

    result = simulate(bm, ref, PDGravity(kp=400.0, kv=40.0), duration=DURATION, dt=2e-3)
    return result, bm


@pytest.fixture(scope="module")
def scene_file(run: Any, tmp_path_factory: pytest.TempPathFactory) -> Path:
    from biped_pin.viz import export_animation_html

    result, bm = run
    return export_animation_html(result, bm, tmp_path_factory.mktemp("html") / "a.html", fps=FPS)


@pytest.fixture
def log() -> dict[str, list[str]]:
    return {"requests": [], "errors": []}


@pytest.fixture
def page(browser: Any, scene_file: Path, log: dict[str, list[str]]) -> Iterator[Any]:
    pg = browser.new_page(viewport=VIEWPORT)
    pg.on("request", lambda r: log["requests"].append(r.url))
    pg.on("pageerror", lambda e: log["errors"].append(str(e)))
    pg.goto(scene_file.as_uri())
    pg.wait_for_function(_READY, timeout=30_000)
    yield pg
    pg.close()
    assert log["errors"] == []


def _seek(pg: Any, t: float) -> float:
    """Pause, seek to t [s], wait for two rendered frames; return the clip's time [s]."""
    return float(
        pg.evaluate(
            """async (t) => {
                viewer.animator.pause();
                viewer.animator.seek(t);
                await new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)));
                return viewer.animator.actions[0].time;
            }""",
            t,
        )
    )


def _pixels(pg: Any) -> np.ndarray:
    from PIL import Image

    img = Image.open(io.BytesIO(pg.locator("canvas").screenshot()))
    return np.asarray(img.convert("RGB"), dtype=float) / 255.0


def _hue_mask(rgb: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Saturated, not dark pixels whose hue [deg] lies in [lo, hi]."""
    mx, mn = rgb.max(axis=-1), rgb.min(axis=-1)
    c = np.where(mx - mn > 1e-9, mx - mn, 1.0)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    h = np.select([mx == r, mx == g], [((g - b) / c) % 6, (b - r) / c + 2], (r - g) / c + 4) * 60.0
    sat = np.where(mx > 0, (mx - mn) / np.maximum(mx, 1e-9), 0)
    return (sat > 0.45) & (mx > 0.2) & (h >= lo) & (h <= hi)


def test_webgl_context_is_live(page: Any) -> None:
    info = page.evaluate(
        """() => {
            const gl = viewer.renderer.getContext();
            const fresh = document.createElement('canvas').getContext('webgl');
            return {
                kind: gl.constructor.name, lost: gl.isContextLost(),
                fresh: fresh !== null, canvases: document.querySelectorAll('canvas').length,
                renderer: gl.getParameter(gl.RENDERER),
            };
        }"""
    )
    assert info["kind"] in ("WebGLRenderingContext", "WebGL2RenderingContext"), info
    assert not info["lost"] and info["fresh"] and info["canvases"] == 1


def test_scene_holds_the_expected_meshes(page: Any, run: Any) -> None:
    _, bm = run
    counts = page.evaluate(
        """() => {
            const count = (path, test) => {
                let n = 0;
                viewer.scene_tree.find(path).object.traverse(o => { if (test(o)) n++; });
                return n;
            };
            return {
                robot: count(["meshcat", "biped", "visuals"], o => o.isMesh),
                ghost: count(["meshcat", "ghost", "visuals"], o => o.isMesh),
                traces: count(["meshcat", "traces"], o => o.isLine),
                actions: viewer.animator.actions.length,
                commands: window.meshcatCommandCount,
            };
        }"""
    )
    n = len(bm.visual_model.geometryObjects)
    assert (counts["robot"], counts["ghost"], counts["traces"]) == (n, n, 2) == (13, 13, 2)
    assert counts["actions"] == 2 * n
    assert counts["commands"] >= 2 * n + 1


def test_animation_lasts_the_simulated_time(page: Any, run: Any) -> None:
    result, _ = run
    durations = page.evaluate(
        "() => [viewer.animator.duration, ...viewer.animator.actions.map(a => a._clip.duration)]"
    )
    assert result.duration == pytest.approx(DURATION)
    assert all(abs(d - result.duration) < 1.0 / FPS for d in durations), durations
    assert abs(durations[0] - result.duration) < 1e-6  # float32 times in three.js


def test_pause_and_seek_give_different_images(page: Any) -> None:
    t1, t2 = 0.25 * DURATION, 0.6 * DURATION
    assert _seek(page, t1) == pytest.approx(t1, abs=1e-6)
    a = _pixels(page)
    assert _seek(page, t2) == pytest.approx(t2, abs=1e-6)
    b = _pixels(page)
    _seek(page, t1)
    page.wait_for_timeout(300)  # paused: nothing moves
    a_again = _pixels(page)
    changed = np.abs(a - b).max(axis=-1) > 0.1
    assert changed.mean() > 0.01, f"only {changed.mean():.4%} of the pixels changed"
    assert np.abs(a - b).mean() > 0.003
    assert (np.abs(a - a_again).max(axis=-1) > 0.1).mean() < 0.0005


def test_play_advances_and_pause_holds(page: Any) -> None:
    _seek(page, 0.0)
    page.evaluate("() => viewer.animator.play()")
    page.wait_for_timeout(700)
    t_play = page.evaluate("() => { viewer.animator.pause(); return viewer.animator.time; }")
    page.wait_for_timeout(400)
    t_paused = page.evaluate("() => viewer.animator.actions[0].time")
    assert 0.2 < t_play < 1.6, t_play
    assert t_paused == pytest.approx(t_play, abs=0.05)


def test_both_leg_colours_are_visible(page: Any) -> None:
    _seek(page, 0.25 * DURATION)
    rgb = _pixels(page)
    blue = _hue_mask(rgb, 195.0, 228.0).sum()  # right leg: rgb 0.12 0.47 0.85, hue 211 deg
    orange = _hue_mask(rgb, 15.0, 42.0).sum()  # left leg: rgb 0.95 0.50 0.10, hue 28 deg
    total = rgb.shape[0] * rgb.shape[1]
    assert blue > 0.0025 * total and orange > 0.0025 * total, (blue, orange, total)


def test_no_network_is_used(page: Any, log: dict[str, list[str]]) -> None:
    page.wait_for_timeout(300)
    assert log["requests"] and all(u.startswith(("file:", "data:")) for u in log["requests"])


def test_report_animation_runs_in_its_iframe(browser: Any, run: Any, tmp_path: Path) -> None:
    from biped_pin.viz import write_report

    result, bm = run
    out = write_report(result, tmp_path / "report.html", fps=15, model=bm)
    pg = browser.new_page(viewport={"width": 1200, "height": 900})
    pg.goto(out.as_uri())
    frame = pg.frame_locator("#animation")
    frame.locator("canvas").wait_for(timeout=30_000)
    inner = pg.frames[1]
    inner.wait_for_function(_READY, timeout=30_000)
    info = inner.evaluate(
        "() => ({d: viewer.animator.duration, lost: viewer.renderer.getContext().isContextLost()})"
    )
    assert abs(info["d"] - result.duration) < 1.0 / 15 and not info["lost"]
    assert pg.locator("img").count() == 6
    pg.close()


def test_live_player_reaches_a_browser(browser: Any, run: Any) -> None:
    """The live path: meshcat's own page from the Player's 127.0.0.1 server, over websocket."""
    from biped_pin.viz import Player

    result, bm = run
    with Player(bm) as player:
        pg = browser.new_page(viewport=VIEWPORT)
        pg.goto(player.url)
        pg.wait_for_function(
            """() => { try {
                let n = 0;
                viewer.scene_tree.find(["meshcat", "biped", "visuals"]).object
                    .traverse(o => { if (o.isMesh) n++; });
                return n === 13;
            } catch (e) { return false; } }""",
            timeout=30_000,
        )
        info = player.record(result)
        pg.wait_for_function(_READY, timeout=30_000)
        duration = pg.evaluate("() => viewer.animator.duration")
        assert abs(duration - info.duration) < 1.0 / FPS and info.duration == result.duration
        assert player.play(result, speed=8.0, fps=10) >= 2
        pg.close()
