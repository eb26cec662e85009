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


def _swing(bm: biped_pin.BipedModel) -> Any:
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

    return ref


@pytest.fixture(scope="module")
def run() -> tuple[SimulationResult, biped_pin.BipedModel]:
    bm = biped_pin.load_model(actuator=GEARED)  # Kv = 40 at dt = 2 ms needs the armature
    result = simulate(bm, _swing(bm), PDGravity(kp=400.0, kv=40.0), duration=DURATION, dt=2e-3)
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
    # Fig. 8 and the actuator's operating points (the run is geared) as PNG; the time figures
    # are interactive plots
    assert pg.locator("img").count() == 3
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


# -- the interactive report: plots drawn from the run's data, linked to the animation ---------

_PLOTS_READY = "() => window.bipedReport && bipedReport.ready() && bipedReport.plots.length > 0"
_TICKS = """(id) => {  // rendered x tick labels of a plot: (value, screen x) each
    return [...document.querySelectorAll('#plot-' + id + ' text.xtick')].map(e => {
        const r = e.getBoundingClientRect();
        return [parseFloat(e.textContent), r.x + r.width / 2];
    });
}"""


@pytest.fixture(scope="module")
def report_file(run: Any, tmp_path_factory: pytest.TempPathFactory) -> Path:
    from biped_pin.viz import write_report

    result, bm = run
    return write_report(result, tmp_path_factory.mktemp("rep") / "report.html", fps=15, model=bm)


@pytest.fixture
def report(browser: Any, report_file: Path, log: dict[str, list[str]]) -> Iterator[Any]:
    pg = browser.new_page(viewport={"width": 1200, "height": 900})
    pg.on("request", lambda r: log["requests"].append(r.url))
    pg.on("pageerror", lambda e: log["errors"].append(str(e)))
    pg.goto(report_file.as_uri())
    pg.wait_for_function(_PLOTS_READY, timeout=30_000)
    yield pg
    pg.close()
    assert log["errors"] == []


def _axis(pg: Any, plot: str) -> tuple[float, float]:
    """(a, b) with screen x = a + b t [s], fitted to the plot's rendered tick labels."""
    ticks = np.array(pg.evaluate(_TICKS, plot))
    assert len(ticks) >= 3
    b, a = np.polyfit(ticks[:, 0], ticks[:, 1], 1)
    return float(a), float(b)


def _centre(pg: Any, plot: str) -> None:
    """Scroll the plot to the middle of the window (the sticky controls bar is at the top)."""
    pg.evaluate(f"() => document.getElementById('plot-{plot}').scrollIntoView({{block: 'center'}})")
    pg.wait_for_timeout(50)


def _panel_y(pg: Any, plot: str) -> float:
    box = pg.locator(f"#plot-{plot} g.panel rect").first.bounding_box()
    return box["y"] + box["height"] / 2


def _anim(pg: Any, js: str) -> Any:
    """Evaluate ``js`` with ``a`` = the meshcat animator inside the report's iframe."""
    return pg.evaluate(
        "() => { const a = document.getElementById('animation').contentWindow.viewer.animator; "
        f"return {js}; }}"
    )


def _cursor_time(pg: Any, plot: str) -> float:
    a, b = _axis(pg, plot)
    box = pg.evaluate(f"() => document.querySelector('#plot-{plot} line.cursor')"
                      ".getBoundingClientRect().x")  # fmt: skip
    return (float(box) - a) / b


def test_report_plots_exist_with_every_curve_and_no_network(report, run, log) -> None:
    from biped_pin.outputs.figures import figure_specs

    result, bm = run
    specs = [s for s in figure_specs(result, bm) if s.plot is not None]
    for spec in specs:
        n_series = sum(len(p.series) for p in spec.plot(result).panels)
        assert report.locator(f"#plot-{spec.stem} svg.plotsvg").count() == 1
        assert report.locator(f"#plot-{spec.stem} polyline.curve").count() == n_series
    ticks = report.evaluate(_TICKS, "torques")
    assert ticks[0][0] == pytest.approx(0.0) and ticks[-1][0] == pytest.approx(DURATION)
    report.wait_for_timeout(300)
    assert log["requests"] and all(u.startswith(("file:", "data:")) for u in log["requests"])


def test_hovering_a_plot_shows_the_values_with_units(report, run) -> None:
    result, bm = run
    _centre(report, "torques")
    a, b = _axis(report, "torques")
    report.mouse.move(a + b * 1.25, _panel_y(report, "torques"))
    tip = report.locator("#plot-torques .tip")
    tip.wait_for(state="visible", timeout=5000)
    text = tip.inner_text()
    lines = text.splitlines()
    t = float(lines[0].split("=")[1].split()[0])
    assert abs(t - 1.25) < 0.01 and lines[0].endswith(" s")
    hip = next(ln for ln in lines if "hip (right moment)" in ln)
    value, unit = hip.split(": ", 1)[1].split(" ", 1)
    assert unit == "N m"
    # the value is the run's anatomical hip moment (-sign * tau) at the sample nearest t
    k = int(np.argmin(np.abs(result.t - t)))
    j = result.index("right_hip")
    moment = -bm.roles["right_hip"].sign * result.tau[:, j]
    near = moment[max(0, k - 1) : k + 2]  # t is shown to 1 ms, samples are 2 ms apart
    tol = 1e-3 * np.abs(near).max()  # 4 significant digits shown
    assert near.min() - tol <= float(value) <= near.max() + tol
    _centre(report, "fig7_right")
    a, b = _axis(report, "fig7_right")
    report.mouse.move(a + b * 0.5, _panel_y(report, "fig7_right"))
    assert " deg" in report.locator("#plot-fig7_right .tip").inner_text()


def test_the_cursor_follows_the_animation_time(report) -> None:
    _centre(report, "torques")
    _anim(report, "(a.pause(), a.seek(0.5), a.display_progress(0.5), 0)")
    report.wait_for_timeout(200)
    first = _cursor_time(report, "torques")
    assert first == pytest.approx(0.5, abs=0.01)  # one pixel is about 2.6 ms here
    _anim(report, "(a.play(), 0)")
    report.wait_for_timeout(700)
    _anim(report, "(a.pause(), 0)")
    report.wait_for_timeout(200)
    later, now = _cursor_time(report, "torques"), _anim(report, "a.actions[0].time")
    assert later > first + 0.2  # it moved with the animation (0.7 s of wall time)
    assert later == pytest.approx(now, abs=0.01)  # and shows the animation's time
    assert _cursor_time(report, "lyapunov") == pytest.approx(now, abs=0.01)  # on every plot


def test_clicking_a_plot_seeks_the_animation(report) -> None:
    _centre(report, "lyapunov")
    _anim(report, "(a.pause(), 0)")
    for target in (1.5, 0.3):
        a, b = _axis(report, "lyapunov")
        report.mouse.click(a + b * target, _panel_y(report, "lyapunov"))
        report.wait_for_timeout(150)
        assert _anim(report, "a.actions[0].time") == pytest.approx(target, abs=0.01)
        shown = float(report.locator("#readout").inner_text().split()[0])  # "1.499 s / 2.000 s"
        assert shown == pytest.approx(target, abs=0.01)


def test_play_pause_slider_and_loop_outside_meshcats_panel(report) -> None:
    play = report.locator("#play")
    assert play.is_visible() and report.locator("#time").is_visible()
    _anim(report, "(a.pause(), 0)")
    report.wait_for_timeout(100)
    assert "play" in play.inner_text()
    play.click()
    report.wait_for_timeout(100)
    assert _anim(report, "a.playing") and "pause" in play.inner_text()
    play.click()
    report.wait_for_timeout(100)
    assert not _anim(report, "a.playing")
    box = report.locator("#time").bounding_box()  # the slider seeks: click at 60 % of it
    report.mouse.click(box["x"] + 0.6 * box["width"], box["y"] + box["height"] / 2)
    report.wait_for_timeout(100)
    assert _anim(report, "a.actions[0].time") == pytest.approx(0.6 * DURATION, abs=0.05)
    play.click()
    # it loops: from near the end it plays on from the start instead of stopping
    wrapped = report.evaluate(
        """async (d) => {
            const a = document.getElementById('animation').contentWindow.viewer.animator;
            a.seek(d - 0.1);
            let last = a.actions[0].time, wrapped = false;
            for (let k = 0; k < 600 && !wrapped; k++) {  // up to ~10 s of frames
                await new Promise(r => requestAnimationFrame(r));
                const t = a.actions[0].time;
                wrapped = t < last - 0.5 && t >= 0 && t < 0.5 && a.playing;
                last = t;
            }
            return wrapped;
        }""",
        DURATION,
    )
    assert wrapped and _anim(report, "a.playing")


def test_wheel_and_drag_zoom_and_reset(report) -> None:
    _centre(report, "torques")
    a, b = _axis(report, "torques")
    y = _panel_y(report, "torques")
    report.mouse.move(a + b * 1.0, y)
    report.mouse.wheel(0, -400)  # zoom in about t = 1 s
    report.wait_for_timeout(100)
    ticks = np.array(report.evaluate(_TICKS, "torques"))[:, 0]
    assert ticks.max() - ticks.min() < 0.8 * DURATION and ticks.min() <= 1.0 <= ticks.max()
    report.dblclick("#plot-torques rect.overlay")
    report.wait_for_timeout(100)
    a, b = _axis(report, "torques")
    report.mouse.move(a + b * 0.5, y)  # drag from 0.5 s to 0.9 s
    report.mouse.down()
    report.mouse.move(a + b * 0.7, y, steps=3)
    report.mouse.move(a + b * 0.9, y, steps=3)
    report.mouse.up()
    report.wait_for_timeout(100)
    ticks = np.array(report.evaluate(_TICKS, "torques"))[:, 0]
    assert ticks.min() >= 0.45 and ticks.max() <= 0.95
    report.locator("#plot-torques button").click()  # reset zoom
    ticks = np.array(report.evaluate(_TICKS, "torques"))[:, 0]
    assert ticks.min() == pytest.approx(0.0) and ticks.max() == pytest.approx(DURATION)


def test_compare_page_has_both_runs_curves(browser: Any, run: Any, tmp_path: Path) -> None:
    from biped_pin.viz.compare import write_compare

    result, bm = run
    soft = simulate(bm, _swing(bm), PDGravity(kp=100.0, kv=20.0), duration=1.0, dt=2e-3)
    out = write_compare([("stiff", result, bm), ("soft", soft, bm)], tmp_path / "compare.html")
    pg = browser.new_page(viewport={"width": 1200, "height": 900})
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(out.as_uri())
    pg.wait_for_function(_PLOTS_READY, timeout=30_000)
    for name in ("stiff", "soft"):
        assert pg.locator(f'#plot-torques polyline.curve[data-run="{name}"]').count() == 6
        assert pg.locator("#plot-torques .legend").inner_text().count(f"{name}:") == 6
    colours = pg.evaluate("""() => [...document.querySelectorAll('#plot-torques polyline.curve')]
        .map(e => [e.dataset.run, e.getAttribute('stroke')])""")
    assert len({c for r, c in colours if r == "stiff"}) == 1
    assert {c for r, c in colours if r == "stiff"} != {c for r, c in colours if r == "soft"}
    assert errors == []
    pg.close()
