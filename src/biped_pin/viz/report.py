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
file is written atomically: a failed report leaves no partial file behind.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from biped_pin.errors import ConfigError
from biped_pin.model.loader import BipedModel
from biped_pin.outputs._parallel import Task, start_tasks
from biped_pin.outputs.actuator_summary import motor_text
from biped_pin.outputs.figures import FigureSpec
from biped_pin.outputs.statistics import recorded_subject
from biped_pin.outputs.summary import CONVENTIONS, Summary
from biped_pin.sim.result import SimulationResult
from biped_pin.viz.animation import (
    AnimationInfo,
    AnimationOptions,
    build_scene_html,
    check_model,
    check_writable,
    legend_text,
    write_text,
)
from biped_pin.viz.plotter import PlotRun, controls_html, plot_host, plot_script, plots_data, stride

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

REPORT_STYLE = """body{font-family:system-ui,sans-serif;margin:1.5em auto;max-width:1150px;
color:#222}
h1{font-size:1.5em}h2{font-size:1.15em;margin-top:1.6em;border-bottom:1px solid #ddd}
table{border-collapse:collapse;font-size:.9em}td,th{padding:3px 9px;border-bottom:1px solid #eee}
td.n{text-align:right;font-variant-numeric:tabular-nums}th{text-align:left;background:#f5f5f5}
img{max-width:100%}iframe{width:100%;height:560px;border:1px solid #ccc}
.meta td:first-child{color:#666}p.note{color:#555;font-size:.9em}
p.ptitle{font-size:.9em;margin:.2em 0}"""
"""The report's style sheet (also the comparison page's)."""


def _img(png: bytes) -> str:
    data = base64.b64encode(png).decode("ascii")
    return f'<img alt="" src="data:image/png;base64,{data}">'


def _table(cells: list[list[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in cells[0])
    body = []
    for row in cells[1:]:
        tds = "".join(
            f'<td class="{"s" if k == 0 else "n"}">{html.escape(c)}</td>' for k, c in enumerate(row)
        )
        body.append(f"<tr>{tds}</tr>")
    return f'<table class="summary"><tr>{head}</tr>{"".join(body)}</table>'


def summary_tables(summary: Summary) -> list[str]:
    """The summary's HTML: steady cycles (mean +- sd), transitions apart, the actuators."""
    if not summary.cycles:
        return [
            "<p>No gait cycles recorded: statistics over the whole run.</p>",
            _table(summary.table_cells("run")),
        ]
    how = (
        "each value is over that window (one window: sd 0, max = mean)"
        if summary.trial
        else "each value is computed per cycle, then mean &plusmn; sample sd over the cycles "
        "(max: the largest cycle)"
    )
    text = html.escape(summary.window_text())
    per = "over the trial window" if summary.trial else "per cycle"
    return [
        f"<p>{text[0].upper()}{text[1:]}: {how}. This is the table to size actuators with.</p>",
        _table(summary.table_cells("cycles")),
        "<p>Transitions from rest into the gait and back (artificial: the reference fades the "
        "gait in and out), apart from the cycles:</p>",
        _table(summary.table_cells("transitions")),
        *(
            [
                f"<p>Actuators, {per}: limb-side torque tau - J N^2 qdd, motor torque and "
                "motor speed (mean &plusmn; sd):</p>",
                _table(summary.table_cells("motor")),
                f"<p>{html.escape(motor_text(summary.motor))}</p>",
            ]
            if summary.motor
            else []
        ),
        *(f"<p>{html.escape(note)}</p>" for note in summary.notes),
    ]


def _gains(x: Any) -> str:
    if x is None:
        return "none"
    m = np.asarray(x, dtype=float)
    d = np.diag(m)
    off = float(np.abs(m - np.diag(d)).max()) if m.size else 0.0
    if off == 0.0 and np.all(d == d[0]):
        return f"{d[0]:g} I"
    return "diag(" + ", ".join(f"{v:g}" for v in d) + ")" + (" + off-diagonal" if off else "")


def _subject(result: SimulationResult) -> str:
    mass, height = recorded_subject(result.info)
    if mass is None:
        return "not recorded in the run (no N m/kg, W/kg columns)"
    return f"{mass:g} kg" + (f", {height:g} m" if height is not None else "")


def _actuator(result: SimulationResult, model: BipedModel) -> str:
    actuator = getattr(result.info, "actuator", None)
    arm = model.armature
    arm_text = (
        "none"
        if not np.any(arm)
        else ", ".join(f"{n} {a:g}" for n, a in zip(model.joint_names, arm, strict=True))
    )
    if actuator:
        parts = [
            f"{role}: N = {a['gear_ratio']:g}, J = {a['rotor_inertia']:g} kg m^2, "
            f"efficiency {a.get('efficiency', 1.0):g}"
            for role, a in actuator.items()
        ]
        return (
            "; ".join(parts) + f"; armature J N^2 in the mass matrix [kg m^2]: {arm_text}; "
            "motor-side torque and speed in the summary's actuator table"
        )
    return (
        "none modelled: torques are limb-side joint torques; joint armature (reflected rotor "
        f"inertia, in the mass matrix) [kg m^2]: {arm_text}"
    )


def _gait(result: SimulationResult, summary: Summary | None = None) -> str:
    g = result.info.gait
    if g is None:
        return "no gait cycles recorded (a set point or a custom reference)"
    summary = summary if summary is not None else result.summary()
    what = summary.window_text() if summary.cycles else "no complete gait cycle recorded"
    return f"{what}; transitions from rest at {g.t0:.3f} s and to rest by {g.t_end:.3f} s"


def run_settings(
    result: SimulationResult, model: BipedModel, summary: Summary | None = None
) -> list[tuple[str, str]]:
    """The run information as (name, text) rows: model, subject, gait (a user's gait file:
    path, SHA-256, columns, periods, fit RMS per role [deg]:
    :func:`biped_pin.gait.trial.gait_file_rows`), controller and gains, actuator,
    integrator, signs, simulated time, status, wall time (``summary``: the result's, if
    already computed)."""
    from biped_pin.gait.trial import gait_file_rows

    i = result.info
    record = i.extra.get("gait_file")
    gait = gait_file_rows(record) if record else []
    return [
        ("model", f"{i.model_name} ({i.model_source})"),
        ("fingerprint", i.model_fingerprint),
        ("subject", _subject(result)),
        ("gait", _gait(result, summary)),
        *gait,
        (
            "controller",
            f"{i.controller}, Kp = {_gains(i.kp)} [N m/rad], Kv = {_gains(i.kv)} [N m s/rad]",
        ),
        ("actuator", _actuator(result, model)),
        ("integrator", f"{i.integrator}, dt = {i.dt} s, control {i.control}, kernel {i.kernel}"),
        ("signs and units", CONVENTIONS),
        ("simulated time", f"{result.duration:.3f} s ({len(result.t)} samples)"),
        ("status", i.status + (f": {i.message}" if i.message else "")),
        ("wall time", f"{i.wall_time:.2f} s"),
    ]


def meta_table(result: SimulationResult, model: BipedModel, summary: Summary | None = None) -> str:
    """The run information table (:func:`run_settings`)."""
    rows = "".join(
        f"<tr><td>{k}</td><td>{html.escape(str(v))}</td></tr>"
        for k, v in run_settings(result, model, summary)
    )
    return f'<table class="meta">{rows}</table>'


def _scene_task(result: SimulationResult, fps: float) -> tuple[str, AnimationInfo]:
    from biped_pin.outputs.figures import model_of

    return build_scene_html(result, model_of(result), AnimationOptions(fps=fps))


Parts = tuple[list[Any], tuple[str, AnimationInfo] | None]


def start_report_parts(
    result: SimulationResult,
    model: BipedModel,
    *,
    animation: bool = True,
    fps: float = 30,
    cycle: Any = None,
    parallel: bool = True,
    all_figures: bool = False,
) -> Callable[[], Parts]:
    """Start :func:`render_report_parts` (in forked workers where that pays) and return at
    once; the returned function waits for its figures and scene."""
    from biped_pin.outputs import figures
    from biped_pin.outputs.figures import RenderedFigure, render_tasks
    from biped_pin.viz import animation as anim

    figs = [
        (spec, task)
        for spec, task in render_tasks(result, model, cycle)
        if all_figures or spec.plot is None
    ]
    tasks: list[Task] = [task for _, task in figs]
    if animation:
        AnimationOptions(fps=fps)  # checks fps here, not in a worker
        # last: 30 ms, the shortest task since msgpack packs it (a figure takes 75-130 ms)
        tasks.append((_scene_task, (result, fps)))
    loads = ([figures.preload] if figs else []) + ([anim.preload] if animation else [])
    pending = start_tasks(tasks, parallel=parallel, preload=loads)

    def collect() -> Parts:
        done = pending.results()
        scene = done.pop() if animation else None
        pairs = zip(figs, done, strict=True)
        return [RenderedFigure(spec, png, svg) for (spec, _), (png, svg) in pairs], scene

    return collect


def render_report_parts(
    result: SimulationResult,
    model: BipedModel,
    *,
    animation: bool = True,
    fps: float = 30,
    cycle: Any = None,
    parallel: bool = True,
    all_figures: bool = False,
) -> Parts:
    """The figures the report shows as images (those without a ``plot``: Fig. 8; with
    ``all_figures`` every figure, for the files too;
    :func:`biped_pin.outputs.figures.render_figures`)
    and the animation scene (:func:`~biped_pin.viz.animation.build_scene_html`, if
    ``animation``), built together in forked workers where that pays."""
    return start_report_parts(
        result,
        model,
        animation=animation,
        fps=fps,
        cycle=cycle,
        parallel=parallel,
        all_figures=all_figures,
    )()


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


def report_page(result: SimulationResult, model: BipedModel, *, animation: bool = True) -> Finish:
    """The report with everything but the drawings built now (run information, summary
    tables, the time plots' data); the returned function adds the figures' PNGs (Fig. 8) and
    the animation ``scene`` (:func:`render_report_parts`) and returns the HTML. ``biped-pin
    simulate`` builds it while the workers draw."""
    from biped_pin.outputs.figures import figure_specs

    check_model(result, model)
    specs = figure_specs(result, model)
    summary = result.summary()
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
