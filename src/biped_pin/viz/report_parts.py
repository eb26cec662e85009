"""The drawings of a run report, started before the rest of the page: the figures shown as
images (Fig. 8) or, for ``biped-pin simulate``, every figure of
:data:`biped_pin.outputs.figures.FIGURES` for its files too, and the meshcat animation
scene, built together in forked workers where that pays (:mod:`biped_pin.outputs._parallel`,
longest task first). It imports only what the tasks need, so that a caller sends them before
importing the page's own modules (:mod:`biped_pin.viz.report`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from biped_pin.model.loader import BipedModel
from biped_pin.outputs._parallel import Task, start_tasks
from biped_pin.sim.result import SimulationResult
from biped_pin.viz.animation import AnimationInfo, AnimationOptions, build_scene_html

__all__ = ["Parts", "render_report_parts", "start_report_parts"]


def _scene_task(result: SimulationResult, fps: float) -> tuple[str, AnimationInfo]:
    from biped_pin.outputs.figures import model_of

    return build_scene_html(result, model_of(result), AnimationOptions(fps=fps))


Parts = tuple[list[Any], tuple[str, AnimationInfo] | None]
"""(rendered figures, (scene page, its description) or None)."""
_SCENE_COST = 30.0  # [ms] the scene's build (msgpack packs it), as FigureSpec.cost: last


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
    costs = [spec.cost for spec, _ in figs]
    if animation:
        AnimationOptions(fps=fps)  # checks fps here, not in a worker
        tasks.append((_scene_task, (result, fps)))
        costs.append(_SCENE_COST)
    loads = ([figures.preload] if figs else []) + ([anim.preload] if animation else [])
    pending = start_tasks(tasks, parallel=parallel, preload=loads, costs=costs)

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
