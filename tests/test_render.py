"""One drawing per figure for both files (outputs.render) against matplotlib's own savefig
PNG and SVG, a browser's rendering of the SVG against the PNG, and the renderer host forked
before the simulation (outputs._parallel.start_workers) against serial rendering."""

from __future__ import annotations

import base64
import io
import multiprocessing
import os
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from biped_pin.config import load_config
from biped_pin.control.laws import PDGravity
from biped_pin.errors import ConfigError
from biped_pin.gait.normative import gait_reference
from biped_pin.outputs import _parallel, figures
from biped_pin.outputs.render import png_and_svg
from biped_pin.run import start_output_workers, write_outputs
from biped_pin.sim.closed_loop import simulate

DPI = 120
SCALE = DPI / 72  # SVG user units: pixels of the PNG against matplotlib's points


@pytest.fixture(scope="module")
def gait_run(biped: Any) -> Any:
    ref = gait_reference(biped, period=0.6, cycles=2, transition_time=0.3)
    return simulate(biped, ref, PDGravity(1600.0, 80.0), dt=2e-3, kernel="pinocchio")


def _reference(spec: figures.FigureSpec, run: Any, model: Any) -> tuple[bytes, str]:
    """matplotlib's own PNG and (72 dpi) SVG of the figure, one savefig each."""
    import matplotlib

    fig = spec.draw(run, model, None)
    png = io.BytesIO()
    fig.savefig(png, format="png", dpi=DPI, pil_kwargs={"compress_level": 1})
    svg = io.BytesIO()
    with matplotlib.rc_context({"svg.fonttype": "none", "svg.hashsalt": spec.stem}):
        fig.savefig(svg, format="svg", dpi=DPI, metadata={"Date": None})
    return png.getvalue(), svg.getvalue().decode()


def _numbers(pattern: str, text: str) -> np.ndarray:
    return np.array([[float(v) for v in m.split(",")] for m in re.findall(pattern, text)])


def test_one_walk_gives_savefigs_png_and_its_svg_in_pixels(gait_run, biped) -> None:
    specs = figures.figure_specs(gait_run, biped)
    assert len(specs) >= 6  # time figures, the actuator's, Fig. 8
    for spec in specs:
        ref_png, ref_svg = _reference(spec, gait_run, biped)
        png, raw = png_and_svg(spec.draw(gait_run, biped, None), dpi=DPI, salt=spec.stem)
        svg = raw.decode()
        # the same Agg drawing, pixel for pixel, at the same resolution (Pillow decodes both)
        ours_image, ref_image = _decoded(png), _decoded(ref_png)
        assert ours_image[0].shape == ref_image[0].shape, spec.stem
        assert np.array_equal(ours_image[0], ref_image[0]), spec.stem
        assert ours_image[1] == ref_image[1] and ref_image[1]["Software"], spec.stem
        # the same elements in the same order, the same texts
        assert re.findall(r"<(\w+)", svg) == re.findall(r"<(\w+)", ref_svg), spec.stem
        text = r"<text[^>]*>([^<]*)<"
        assert re.findall(text, svg) == re.findall(text, ref_svg), spec.stem
        # the same size on paper; user units are the PNG's pixels
        size = r'width="([\d.]+)pt" height="([\d.]+)pt"'
        assert re.search(size, svg).groups() == re.search(size, ref_svg).groups()  # type: ignore[union-attr]
        w, h = (float(v) for v in re.search(r'viewBox="0 0 ([\d.]+) ([\d.]+)"', svg).groups())  # type: ignore[union-attr]
        pixels = _png_pixels(png)
        assert (int(w), int(h)) == (pixels.shape[1], pixels.shape[0])  # Agg: whole pixels
        # tick marks where matplotlib puts them, scaled to pixels (data -> display: exact)
        marks = r'<use xlink:href="#\w+" x="([-\d.e]+)" y="([-\d.e]+)"'
        ours = np.array(re.findall(marks, svg), dtype=float)
        theirs = np.array(re.findall(marks, ref_svg), dtype=float)
        assert ours.shape == theirs.shape and len(ours) > 10
        np.testing.assert_allclose(ours, theirs * SCALE, atol=1e-5, err_msg=spec.stem)
        # sizes given in points are scaled to pixels: fonts and dash patterns
        font = r"font-size: ([\d.]+)px"
        np.testing.assert_allclose(_numbers(font, svg), _numbers(font, ref_svg) * SCALE, rtol=1e-6)
        dash = r"stroke-dasharray: ([\d.,]+)"
        d_ours, d_ref = _numbers(dash, svg), _numbers(dash, ref_svg)
        assert d_ours.shape == d_ref.shape
        np.testing.assert_allclose(d_ours, d_ref * SCALE, rtol=1e-4)
    dashed = next(s for s in specs if s.stem.startswith("fig7"))
    assert "stroke-dasharray" in png_and_svg(dashed.draw(gait_run, biped, None), dpi=DPI,
                                             salt="x")[1].decode()  # fmt: skip


def test_a_transparent_figure_keeps_its_alpha() -> None:
    """A figure with see-through pixels is written as RGBA, the pixels savefig writes."""
    from matplotlib.figure import Figure

    def draw() -> Any:
        fig = Figure(figsize=(2.0, 1.5), facecolor="none")
        ax = fig.subplots()
        ax.plot([0.0, 1.0], [0.0, 1.0], alpha=0.5)
        fig.subplots_adjust(left=0.2, right=0.95, bottom=0.2, top=0.9)
        return fig

    ref = io.BytesIO()
    draw().savefig(ref, format="png", dpi=DPI)
    png, _ = png_and_svg(draw(), dpi=DPI, salt="alpha")
    ours, theirs = _decoded(png), _decoded(ref.getvalue())
    assert png[25] == 6  # colour type RGBA in the header
    assert (theirs[0][..., 3] < 255).any()  # the test has see-through pixels
    assert np.array_equal(ours[0], theirs[0]) and ours[1] == theirs[1]


def _decoded(png: bytes) -> tuple[np.ndarray, dict[str, Any]]:
    """RGBA pixels, and the resolution [1/in] and text chunks, of a PNG as Pillow reads it."""
    from PIL import Image

    image = Image.open(io.BytesIO(png))
    dpi = tuple(round(float(v), 3) for v in image.info["dpi"])
    return np.asarray(image.convert("RGBA")), {"dpi": dpi, "Software": image.info["Software"]}


def _png_pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("L"), dtype=float)


# -- the renderer host forked before the simulation -----------------------------------------


def _pid_of(k: int) -> tuple[int, int]:
    return k, os.getpid()


def _bad(value: int) -> int:
    raise ConfigError(f"bad value {value}; use 8")


def test_the_host_runs_each_task_once_outside_this_process(can_fork_here) -> None:
    if not can_fork_here(2):
        return  # ran alone in a fresh process
    loaded: list[int] = []
    assert _parallel.start_workers([lambda: loaded.append(1)])
    done = _parallel.run_tasks([(_pid_of, (k,)) for k in range(20)])
    assert [k for k, _ in done] == list(range(20))  # in order, each once
    pids = {pid for _, pid in done}
    assert os.getpid() not in pids and 1 <= len(pids) <= 2  # the host and its helper
    assert loaded == []  # the preload ran in the host, not here
    assert multiprocessing.active_children() == []  # one batch: the host has ended
    # the next batch forks a pool as before
    assert _parallel.run_tasks([(abs, (-1,)), (max, (2, 3))]) == [1, 3]


def test_the_host_raises_a_tasks_own_error_here_and_takes_no_unpicklable_task(
    can_fork_here,
) -> None:
    if not can_fork_here(2):
        return  # ran alone in a fresh process
    _parallel.start_workers()
    with pytest.raises(ConfigError, match="bad value 7; use 8"):
        _parallel.run_tasks([(abs, (-1,)), (_bad, (7,))])
    _parallel.start_workers()
    local = 5
    assert _parallel.run_tasks([(lambda: local, ()), (abs, (-2,))]) == [5, 2]  # not pickled
    assert multiprocessing.active_children() == []
    _parallel.start_workers()
    _parallel.stop_workers()  # a run that draws nothing (it diverged): the host ends
    assert multiprocessing.active_children() == []


def test_outputs_from_the_host_are_the_serial_bytes(
    gait_run, biped, tmp_path: Path, can_fork_here
) -> None:
    if not can_fork_here(2):
        return  # ran alone in a fresh process
    cfg = load_config(None)
    serial, early = tmp_path / "serial", tmp_path / "early"
    write_outputs(gait_run, serial, config=cfg, report=True, model=biped, parallel=False)
    forked = start_output_workers(biped, figures=True, report=True)
    assert forked
    write_outputs(gait_run, early, config=cfg, report=True, model=biped)
    names = sorted(p.name for p in serial.iterdir())
    assert names == sorted(p.name for p in early.iterdir())
    assert {"report.html", "torques.png", "torques.svg", "fig8_strip.svg"} <= set(names)
    for name in names:
        ours, theirs = (early / name).read_bytes(), (serial / name).read_bytes()
        if name == "report.html":  # meshcat names each geometry by a fresh uuid1
            scene = rb'srcdoc="[^"]*"'
            assert [len(m) for m in re.findall(scene, ours)] == [
                len(m) for m in re.findall(scene, theirs)
            ]
            ours, theirs = re.sub(scene, b"", ours), re.sub(scene, b"", theirs)
        assert ours == theirs, name
    assert multiprocessing.active_children() == []


def test_a_figure_drawn_on_its_blank_is_the_fresh_drawing_byte_for_byte(
    gait_run, biped, monkeypatch
) -> None:
    from biped_pin.outputs import blanks

    monkeypatch.setattr(blanks, "_POOL", {})
    specs = [s for s in figures.figure_specs(gait_run, biped) if s.blank is not None]
    assert {s.stem for s in specs} >= {"fig7_right", "torques", "lyapunov", "fig8_strip"}
    for spec in specs:
        fresh = png_and_svg(spec.draw(gait_run, biped, None), dpi=DPI, salt=spec.stem)
        spec.blank()
        assert sum(len(v) for v in blanks._POOL.values()) == 1
        ours = png_and_svg(spec.draw(gait_run, biped, None), dpi=DPI, salt=spec.stem)
        assert sum(len(v) for v in blanks._POOL.values()) == 0, spec.stem  # it was used
        assert ours == fresh, spec.stem  # matplotlib's own lazily made ticks: same bytes
    fig = figures.FIGURES[0].draw(gait_run, biped, None)  # no blank left: a new figure
    assert len(fig.axes[0].xaxis.majorTicks) == 1  # ticks not made until it is drawn


def test_unlabelled_axes_placed_ahead_change_no_byte(gait_run, biped) -> None:
    for spec in figures.figure_specs(gait_run, biped):
        auto = png_and_svg(spec.draw(gait_run, biped, None), dpi=DPI, salt=spec.stem)
        fig = spec.draw(gait_run, biped, None)
        figures._unlabelled_axes_placed(fig)
        assert png_and_svg(fig, dpi=DPI, salt=spec.stem) == auto, spec.stem


def _record(log: list[int], k: int) -> int:
    log.append(k)
    return 10 * k


def test_tasks_are_taken_longest_first_and_returned_in_order(monkeypatch) -> None:
    log: list[int] = []
    tasks = [(_record, (log, k)) for k in range(5)]
    monkeypatch.setattr(_parallel, "forking", lambda n_tasks=2: False)  # run here
    costs = [1.0, 5.0, 3.0, 5.0, 0.5]
    pending = _parallel.start_tasks(tasks, costs=costs)
    assert pending.results() == [0, 10, 20, 30, 40]
    assert log == [1, 3, 2, 0, 4]  # decreasing cost, ties in the given order
    log.clear()
    assert _parallel.start_tasks(tasks).results() == [0, 10, 20, 30, 40]
    assert log == [0, 1, 2, 3, 4]


def test_the_host_returns_cost_ordered_tasks_in_the_callers_order(can_fork_here) -> None:
    if not can_fork_here(2):
        return  # ran alone in a fresh process
    assert _parallel.start_workers()
    tasks = [(_pid_of, (k,)) for k in range(9)]
    done = _parallel.start_tasks(tasks, costs=[(k * 7) % 9 for k in range(9)]).results()
    assert [k for k, _ in done] == list(range(9))
    assert os.getpid() not in {pid for _, pid in done}


def _mark(folder: Path, k: int, pause: float = 0.0) -> None:
    import time

    time.sleep(pause)
    (folder / f"idle{k}").write_text(str(os.getpid()))


def _wait_for(path: Path) -> None:
    import time

    for _ in range(3000):  # a host started under load may take seconds to get there
        if path.exists():
            return
        time.sleep(0.01)
    raise AssertionError(f"{path} was never written")


def test_the_host_works_ahead_until_the_tasks_come(tmp_path: Path, can_fork_here) -> None:
    if not can_fork_here(2):
        return  # ran alone in a fresh process
    from functools import partial

    idle = [partial(_mark, tmp_path, k, 0.05) for k in range(200)]  # 10 s of work ahead
    assert _parallel.start_workers([], idle)
    _wait_for(tmp_path / "idle0")
    assert _parallel.run_tasks([(abs, (-3,)), (abs, (-4,))]) == [3, 4]
    marks = sorted(tmp_path.glob("idle*"))
    assert 1 <= len(marks) < 200  # it stopped when the tasks came
    assert os.getpid() not in {int(m.read_text()) for m in marks}  # done in the host
    assert multiprocessing.active_children() == []


# -- last: the browser's threads, alive until the module ends, stop the forking above


def _in_browser(browser: Any, svg: bytes) -> np.ndarray:
    """The SVG as Chromium draws it at the PNG's resolution (grey levels)."""
    size = re.search(rb'width="([\d.]+)pt" height="([\d.]+)pt"', svg)
    assert size is not None
    w, h = (float(v) * 96 / 72 for v in size.groups())  # CSS pixels
    page = browser.new_page(device_scale_factor=DPI / 96,
                            viewport={"width": round(w), "height": round(h)})  # fmt: skip
    data = base64.b64encode(svg).decode()
    page.set_content(f'<body style="margin:0"><img style="display:block" width="{w}" '
                     f'height="{h}" src="data:image/svg+xml;base64,{data}"></body>')  # fmt: skip
    shot = page.screenshot()
    page.close()
    return _png_pixels(shot)


def test_a_browser_draws_the_svg_like_the_png(browser, gait_run, biped) -> None:
    """Chromium's rendering of the SVG matches the PNG at least as well as matplotlib's own
    SVG does, within 10 % (sub-pixel placement, antialiasing and font rasterisation differ;
    text flipped upside down, for one, made it 30 % worse)."""
    for stem in ("torques", "actuator_envelope", "fig8_strip"):
        spec = next(s for s in figures.FIGURES if s.stem == stem)
        _, ref_svg = _reference(spec, gait_run, biped)
        png, svg = png_and_svg(spec.draw(gait_run, biped, None), dpi=DPI, salt=stem)
        pixels = _png_pixels(png)
        ours, theirs = _in_browser(browser, svg), _in_browser(browser, ref_svg.encode())
        rows, cols = min(len(ours), len(pixels)), min(ours.shape[1], pixels.shape[1])
        ours_err = np.abs(ours[:rows, :cols] - pixels[:rows, :cols]).mean()
        theirs_err = np.abs(theirs[:rows, :cols] - pixels[:rows, :cols]).mean()
        assert ours_err <= theirs_err * 1.1 and ours_err < 8.0, (stem, ours_err, theirs_err)
