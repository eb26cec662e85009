"""One self-contained HTML report of a run: run information (subject, controller, actuator
assumptions, sign conventions), the actuator-sizing summary (steady cycles first, the
transitions apart), the meshcat animation and every figure of
:data:`biped_pin.outputs.figures.FIGURES`.

Everything is inlined, so the file opens from disk with no server and no network: the
animation as an ``<iframe srcdoc>`` holding the standalone scene, the time plots as data drawn
in the browser (:mod:`biped_pin.viz.plotter`: zoom, hover values with units, a time cursor
that follows the animation, click to seek), play / pause and a time slider above them; a
figure that is not a time plot (Fig. 8) as the PNG :func:`biped_pin.outputs.figures.render_figures`
drew (passed in by ``biped-pin simulate``, which also saves it: nothing is drawn twice). The
file is written atomically: a failed report leaves no partial file behind. The run
information and summary tables are :mod:`biped_pin.viz.run_info`'s (their names are
re-exported here).
"""

from __future__ import annotations

import base64
import html
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from biped_pin.errors import ConfigError
from biped_pin.model.loader import BipedModel
from biped_pin.outputs.figures import FigureSpec
from biped_pin.outputs.summary import CONVENTIONS, Summary
from biped_pin.sim.result import SimulationResult
from biped_pin.viz.animation import (
    AnimationInfo,
    check_model,
    check_writable,
    legend_text,
    write_text,
)
from biped_pin.viz.plotter import PlotRun, controls_html, plot_host, plot_script, plots_data, stride
from biped_pin.viz.report_parts import render_report_parts, start_report_parts
from biped_pin.viz.run_info import REPORT_STYLE, meta_table, run_settings, summary_tables

__all__ = [
    "REPORT_STYLE",
    "Finish",
    "meta_table",
    "render_report_parts",
    "report_html",
    "report_page",
    "run_settings",
    "start_report_parts",
    "summary_tables",
    "write_report",
]


def _img(png: bytes) -> str:
    data = base64.b64encode(png).decode("ascii")
    return f'<img alt="" src="data:image/png;base64,{data}">'


def _plot_note(result: SimulationResult) -> str:
    k = stride(len(result.t))
    n = len(result.t)
    dt = result.duration / max(1, n - 1)
    every = (
        f"1 of every {k} recorded samples ({k * dt * 1e3:.3g} ms apart)"
        if k > 1
        else ("every recorded sample")
    )
    return (
        f"Plots: {every}; wheel or drag on a plot zooms the time axis, double-click resets, "
        "hover shows the values, a click moves the animation there."
    )


Finish = Callable[[Sequence[Any], tuple[str, AnimationInfo] | None], str]
"""Completes a :func:`report_page`: (rendered figures, scene) -> the report's HTML."""


def report_page(
    result: SimulationResult,
    model: BipedModel,
    *,
    animation: bool = True,
    summary: Summary | None = None,
) -> Finish:
    """The report with everything but the drawings built now (run information, summary
    tables, the time plots' data); the returned function adds the figures' PNGs (Fig. 8) and
    the animation ``scene`` (:func:`render_report_parts`) and returns the HTML. ``biped-pin
    simulate`` builds it while the workers draw. ``summary``: ``result.summary()`` if the
    caller already has it."""
    from biped_pin.outputs.figures import figure_specs

    check_model(result, model)
    specs = figure_specs(result, model)
    summary = result.summary() if summary is None else summary
    head = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'>",
        f"<title>biped_pin run: {html.escape(model.name)}</title><style>{REPORT_STYLE}</style>",
        "</head><body>",
        f"<h1>biped_pin run report: {html.escape(model.name)}</h1>",
        meta_table(result, model, summary),
        "<h2>Actuator sizing summary</h2>",
        *summary_tables(summary),
        f'<p class="note">Signs and units: {html.escape(CONVENTIONS)}.</p>',
    ]
    body: list[str | FigureSpec] = [controls_html(_plot_note(result))]  # a spec: its PNG
    plots = []
    for spec in specs:
        body += [
            f"<h2>{html.escape(spec.title)}</h2>",
            f'<p class="note">{html.escape(spec.caption)}</p>',
        ]
        if spec.plot is not None:
            tp = spec.plot(result)
            body += [f'<p class="ptitle">{html.escape(tp.title)}</p>', plot_host(spec.stem)]
            plots.append((spec.stem, tp.title, [tp]))
        else:
            body.append(spec)
    tail = [plot_script(plots_data([PlotRun(model.name, result)], plots)), "</body></html>"]

    def finish(rendered: Sequence[Any], scene: tuple[str, AnimationInfo] | None) -> str:
        images = {f.spec.stem: f for f in rendered}
        parts = list(head)
        if animation and scene is not None:
            page, info = scene
            parts += [
                "<h2>Animation</h2>",
                f"<p>{html.escape(info.describe())}; {legend_text(ghost=True)}. It loops; the "
                "buttons below (and every plot) drive it.</p>",
                f'<iframe id="animation" srcdoc="{html.escape(page, quote=True)}"></iframe>',
            ]
        parts += [p if isinstance(p, str) else _img(images[p.stem].png) for p in body]
        return "\n".join(parts + tail)

    return finish


def report_html(
    result: SimulationResult,
    model: BipedModel,
    *,
    animation: bool = True,
    fps: float = 30,
    cycle: Any = None,
    rendered: Sequence[Any] | None = None,
    scene: tuple[str, AnimationInfo] | None = None,
) -> str:
    """The report as one HTML string (see the module docstring). ``rendered``, ``scene``:
    figures and animation already built (:func:`render_report_parts`)."""
    from biped_pin.outputs.figures import figure_specs

    check_model(result, model)
    specs = figure_specs(result, model)
    images = {f.spec.stem: f for f in rendered or ()}
    if any(s.plot is None and s.stem not in images for s in specs) or (animation and scene is None):
        rendered, scene = render_report_parts(
            result, model, animation=animation, fps=fps, cycle=cycle
        )
    return report_page(result, model, animation=animation)(rendered or (), scene)


def write_report(
    result: SimulationResult,
    out_path: str | Path,
    *,
    figures_dir: str | Path | None = None,
    animation: bool = True,
    fps: float = 30,
    model: BipedModel | None = None,
    cycle: Any = None,
    rendered: Sequence[Any] | None = None,
    scene: tuple[str, AnimationInfo] | None = None,
) -> Path:
    """Write the self-contained HTML report of ``result`` to ``out_path`` (atomically).

    ``model``: the model of the run (default: reloaded from ``result.info``, fingerprint
    checked). ``figures_dir``: also write every figure there (PNG and SVG, the same drawing).
    ``cycle``: the gait cycle Fig. 8 shows (see :func:`~biped_pin.viz.sequence.cycle_window`;
    default: the middle steady cycle of the run's gait timing ``result.info.gait``, a
    trial's measured window, else the whole run). ``fps`` [1/s]: animation rate. ``rendered``,
    ``scene``: figures and animation already built (:func:`render_report_parts`).
    """
    from biped_pin.outputs.figures import write_rendered
    from biped_pin.viz.results import model_for_result

    path = check_writable(out_path)
    if isinstance(fps, bool) or not isinstance(fps, int | float):
        raise ConfigError(f"fps = {fps!r} must be a number [1/s]")
    bm = model if model is not None else model_for_result(result)
    if rendered is None or (animation and scene is None):
        every = figures_dir is not None
        rendered, scene = render_report_parts(
            result, bm, animation=animation, fps=fps, cycle=cycle, all_figures=every
        )
    text = report_html(result, bm, animation=animation, fps=fps, rendered=rendered, scene=scene)
    if figures_dir is not None:
        write_rendered(rendered, figures_dir)
    return write_text(path, text)
