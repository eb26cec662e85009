"""Result figures (matplotlib, headless Agg): the paper's Fig. 7 per leg, joint moments,
Lyapunov, Fig. 8; the one list of a run's figures (:data:`FIGURES`) and their rendering.

Conventions, stated on every figure (:data:`biped_pin.outputs.summary.CONVENTIONS`): angles are
anatomical angles [deg] (hip flexion +, knee flexion +, ankle dorsiflexion +), converted from
model joint angles with the result's joint map, so that the curves read like the gait
literature whatever the robot's joint conventions; joint moments are anatomical too, extensor
(ankle: plantarflexor) moment + as gait labs report them [N m], with N m/kg on the right axis
when the run records the subject's mass. The transitions from rest into the gait and back are
shaded grey: the summary's headline is over the steady cycles between them.

:func:`render_figures` draws each figure once and writes its PNG and SVG from that one
drawing (:mod:`biped_pin.outputs.render`: one walk of the artists for both files); the
figures are rendered in forked worker processes where that pays
(:mod:`biped_pin.outputs._parallel`). :func:`save_figures` writes them, and the run report
embeds the same PNGs. The time figures are drawn by :mod:`biped_pin.outputs.time_figure`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from biped_pin._files import atomic_write_bytes, ensure_output_dir
from biped_pin.outputs._parallel import Task, share, start_tasks
from biped_pin.outputs.figure_data import (
    ANGLES,
    BLANKS,
    MOMENTS,
    TimePlot,
    lyapunov_plot,
    roles_on,
    torque_plot,
    tracking_plot,
)
from biped_pin.outputs.time_figure import (
    draw_time_plot,
    fixed_margins,
    make_blank,
    plot_lyapunov,
    plot_torques,
    plot_tracking,
)
from biped_pin.sim.result import SimulationResult

__all__ = [
    "FIGURES",
    "LYAPUNOV_NOTE",
    "FigureSpec",
    "RenderedFigure",
    "draw_time_plot",
    "figure_specs",
    "fixed_margins",
    "idle_work",
    "model_of",
    "plot_lyapunov",
    "plot_torques",
    "plot_tracking",
    "preload",
    "render_figures",
    "render_tasks",
    "save_figures",
    "start_figures",
    "write_rendered",
]

_DPI = 120


LYAPUNOV_NOTE = (
    "V = 1/2 v'Mv + 1/2 e'Kp e (eq. 29) is the controller's energy-like certificate: it "
    "proves a set point is reached (dV/dt = -v'Kv v <= 0); while the gait moves it rises and "
    "falls, so it checks the controller, not the actuator demand."
)
"""The one sentence that explains the Lyapunov figure (its caption in the report)."""


# -- the figure list -----------------------------------------------------------------------

Draw = Callable[[SimulationResult, Any, Any], Any]


@dataclass(frozen=True)
class FigureSpec:
    """One figure of a run: file ``stem``, report ``title`` and ``caption``, and how to draw
    it, ``draw(result, model, cycle) -> Figure`` (``model``: only if ``needs_model``).
    ``plot(result) -> TimePlot``: the figure as data (:mod:`biped_pin.outputs.figure_data`), which
    ``draw`` renders with matplotlib and the report plots in the browser (interactive);
    a figure without it is shown in the report as its PNG. ``applies(result)``: whether the
    result has what the figure shows (None: every result). ``cost`` [ms]: its drawing time
    for the default run (both files, measured on a 2-core Xeon VM), by which the renderers
    take the figures longest first; ``blank()``: builds its empty figure ahead
    (:mod:`biped_pin.outputs.blanks`), which a renderer does while it waits
    (:func:`idle_work`)."""

    stem: str
    title: str
    caption: str
    draw: Draw
    needs_model: bool = False
    side: str | None = None  # drawn only when the result has roles on this side
    applies: Callable[[SimulationResult], bool] | None = None
    plot: Callable[[SimulationResult], TimePlot] | None = None
    cost: float = 100.0
    blank: Callable[[], None] | None = None


def _time_figure(
    stem: str, title: str, caption: str, plot: Callable[[SimulationResult], TimePlot], **kw: Any
) -> FigureSpec:
    """A figure that is a :class:`TimePlot`: drawn from the same data in both places."""
    return FigureSpec(stem, title, caption, lambda r, _m, _c: draw_time_plot(plot(r)), plot=plot,
                      **kw)  # fmt: skip


def _sequence(result: SimulationResult, model: Any, cycle: Any) -> Any:
    from biped_pin.viz.sequence import plot_sequence

    return plot_sequence(result, model, cycle=cycle)


def _strip(result: SimulationResult, model: Any, cycle: Any) -> Any:
    from biped_pin.viz.sequence import plot_frame_strip

    return plot_frame_strip(result, model, cycle=cycle)


def _fig8_blank(name: str) -> None:
    from biped_pin.viz import sequence

    getattr(sequence, name)()


def _operating_points(result: SimulationResult, _model: Any, _cycle: Any) -> Any:
    from biped_pin.outputs.actuator_figure import plot_operating_points

    return plot_operating_points(result)


def _ground_forces(result: SimulationResult, _model: Any, _cycle: Any) -> Any:
    from biped_pin.outputs.ground_figure import plot_ground_forces

    return plot_ground_forces(result)


def _has_contact(result: SimulationResult) -> bool:
    from biped_pin.outputs.ground_figure import has_ground_contact

    return has_ground_contact(result)


def _has_actuator(result: SimulationResult) -> bool:
    from biped_pin.outputs.actuator_figure import has_actuator

    return has_actuator(result)


def _tracking(side: str) -> FigureSpec:
    return _time_figure(
        f"fig7_{side}",
        f"Fig. 7: tracking, {side} leg",
        f"Desired (dashed) and actual anatomical angles ({ANGLES}) and the error.",
        lambda r: tracking_plot(r, side),
        side=side,
        cost=125.0,
        blank=partial(make_blank, *BLANKS["tracking"]),
    )


FIGURES: tuple[FigureSpec, ...] = (
    _tracking("right"),
    _tracking("left"),
    _time_figure(
        "torques",
        "Joint moments",
        f"Joint moments, {MOMENTS}, as gait labs report them [N m].",
        lambda r: torque_plot(r),
        cost=145.0,
        blank=partial(make_blank, *BLANKS["torque"]),
    ),
    _time_figure(
        "lyapunov",
        "Lyapunov function (eq. 29) and its derivative",
        LYAPUNOV_NOTE,
        lyapunov_plot,
        applies=lambda r: bool(getattr(r.info, "lyapunov_applies", True)),
        cost=87.0,
        blank=partial(make_blank, *BLANKS["lyapunov"]),
    ),
    FigureSpec(
        "actuator_envelope",
        "Actuator operating points",
        "Motor torque against motor speed at every sample, per joint with an actuator; the "
        "torque and speed limits dashed, samples outside them black (steady cycles in colour, "
        "transitions grey).",
        _operating_points,
        applies=_has_actuator,
        cost=318.0,
    ),
    FigureSpec(
        "ground_forces",
        "Ground reaction forces",
        "Vertical and fore-aft ground reaction of each foot over the steady gait cycles, "
        "with body weight (and the feet's share under body-weight support); heel strikes and "
        "toe offs from the vertical force.",
        _ground_forces,
        applies=_has_contact,
        cost=161.0,
    ),
    FigureSpec(
        "fig8_sequence",
        "Fig. 8: movement sequence",
        "Both legs in the sagittal plane over one steady gait cycle (forward and up from the "
        "model).",
        _sequence,
        needs_model=True,
        cost=88.0,
        blank=lambda: _fig8_blank("make_sequence_blank"),
    ),
    FigureSpec(
        "fig8_strip",
        "Fig. 8: frame strip",
        "One panel per pose over the same cycle, with time and percent of the cycle.",
        _strip,
        needs_model=True,
        cost=164.0,
        blank=lambda: _fig8_blank("make_strip_blank"),
    ),
)
"""Every figure a run writes and its report shows, in report order."""


@dataclass(frozen=True)
class RenderedFigure:
    """A figure drawn once: its spec, PNG and SVG bytes."""

    spec: FigureSpec
    png: bytes
    svg: bytes


def figure_specs(result: SimulationResult, model: Any = None) -> list[FigureSpec]:
    """The :data:`FIGURES` that apply to ``result`` (and ``model``: Fig. 8 needs one)."""
    return [
        f
        for f in FIGURES
        if (f.side is None or roles_on(result, f.side))
        and (model is not None or not f.needs_model)
        and (f.applies is None or f.applies(result))
    ]


def _draw_bytes(
    spec: FigureSpec, result: SimulationResult, model: Any, cycle: Any
) -> tuple[bytes, bytes]:
    """PNG and SVG of one drawing (:func:`biped_pin.outputs.render.png_and_svg`: one walk of
    the figure's artists for both files)."""
    from biped_pin.outputs.render import png_and_svg

    fig = spec.draw(result, model, cycle)
    _unlabelled_axes_placed(fig)
    return png_and_svg(fig, dpi=_DPI, salt=spec.stem)


def _unlabelled_axes_placed(fig: Any) -> None:
    """Give every axis without a label a fixed label position: matplotlib then skips placing
    that empty label, which measured the tick labels of the axis and of every axis sharing it
    once more on each drawing (the frame strip's 16 axes, 15 unlabelled: 15 % of its
    rendering). An empty label is not drawn: the files are the same bytes."""
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            if not axis.label.get_text():
                axis.set_label_coords(0.5, 0.5)


def preload() -> None:
    """Import matplotlib's Figure and its PNG and SVG backends and the modules that draw
    :data:`FIGURES`, and draw one small figure (fonts, renderers), so that the figures'
    workers start warm (a process does it once before forking them:
    :mod:`biped_pin.outputs._parallel`)."""
    import contextlib
    import importlib

    from biped_pin.outputs.render import warm_up

    for module in ("biped_pin.outputs.actuator_figure", "biped_pin.outputs.ground_figure",
                   "biped_pin.viz.sequence"):  # fmt: skip
        with contextlib.suppress(ImportError):  # the viz extra: Fig. 8 fails in its task
            importlib.import_module(module)
    warm_up(_DPI)


def idle_work() -> list[Callable[[], None]]:
    """What a renderer process does while it waits for a run (after :func:`preload`): build
    the empty figure of each entry of :data:`FIGURES` that has one (``FigureSpec.blank``),
    the costliest figure first."""
    specs = sorted(FIGURES, key=lambda f: -f.cost)
    return [f.blank for f in specs if f.blank is not None]


def model_of(result: SimulationResult) -> Any:
    """The model of ``result`` in this process: the one shared with
    :func:`biped_pin.outputs._parallel.share` under its fingerprint, else reloaded (fingerprint
    checked, :func:`biped_pin.viz.results.model_for_result`)."""
    from biped_pin.outputs._parallel import shared

    def load() -> Any:
        from biped_pin.viz.results import model_for_result

        return model_for_result(result)

    return shared(result.info.model_fingerprint, load)


def _figure_task(stem: str, result: SimulationResult, cycle: Any) -> tuple[bytes, bytes]:
    spec = next(f for f in FIGURES if f.stem == stem)
    return _draw_bytes(spec, result, model_of(result) if spec.needs_model else None, cycle)


def render_tasks(
    result: SimulationResult, model: Any = None, cycle: Any = None
) -> list[tuple[FigureSpec, Task]]:
    """Each applicable figure with its task (:data:`biped_pin.outputs._parallel.Task`) returning its
    (PNG, SVG) bytes, to run with :func:`biped_pin.outputs._parallel.run_tasks` (with other tasks).
    ``model`` is shared (:func:`biped_pin.outputs._parallel.share`) for the tasks."""
    if model is not None:
        share(model.fingerprint, model)
    return [
        (spec, (_figure_task, (spec.stem, result, cycle))) for spec in figure_specs(result, model)
    ]


def start_figures(
    result: SimulationResult,
    model: Any = None,
    *,
    cycle: Any = None,
    parallel: bool = True,
) -> Callable[[], list[RenderedFigure]]:
    """Start drawing every applicable figure once (in forked workers where that pays) and
    return at once; the returned function waits for the PNG and SVG bytes (so the caller
    writes its other files meanwhile). Arguments as :func:`render_figures`."""
    tasks = render_tasks(result, model, cycle)
    pending = start_tasks(
        [task for _, task in tasks],
        parallel=parallel,
        preload=(preload,),
        costs=[spec.cost for spec, _ in tasks],
    )

    def collect() -> list[RenderedFigure]:
        pairs = zip(tasks, pending.results(), strict=True)
        return [RenderedFigure(spec, png, svg) for (spec, _), (png, svg) in pairs]

    return collect


def render_figures(
    result: SimulationResult,
    model: Any = None,
    *,
    cycle: Any = None,
    parallel: bool = True,
) -> list[RenderedFigure]:
    """Draw every applicable figure once (in parallel where it pays): PNG and SVG bytes.

    ``model``: the run's (needed by Fig. 8); ``cycle``: the cycle Fig. 8 shows (see
    :func:`biped_pin.viz.sequence.cycle_window`).
    """
    return start_figures(result, model, cycle=cycle, parallel=parallel)()


def write_rendered(rendered: Sequence[RenderedFigure], out_dir: str | Path) -> list[Path]:
    """Write ``<stem>.png`` and ``<stem>.svg`` of each rendered figure; return the paths."""
    out = ensure_output_dir(out_dir)
    paths: list[Path] = []
    for r in rendered:
        paths.append(atomic_write_bytes(out / f"{r.spec.stem}.png", r.png))
        paths.append(atomic_write_bytes(out / f"{r.spec.stem}.svg", r.svg))
    return paths


def save_figures(
    result: SimulationResult,
    out_dir: str | Path,
    *,
    model: Any = None,
    cycle: Any = None,
    rendered: Sequence[RenderedFigure] | None = None,
) -> list[Path]:
    """Write every figure of :data:`FIGURES` that applies (Fig. 8 only with ``model``) as
    PNG and SVG; return the paths. ``rendered``: figures already drawn by
    :func:`render_figures` (written as they are)."""
    if rendered is None:
        rendered = render_figures(result, model, cycle=cycle)
    return write_rendered(rendered, out_dir)
