"""One run of the app: the simulation, its animation and its figures, stage by stage.

The simulation is :func:`biped_pin.run.run_config`'s (same model, reference, controller and
options), with the simulation time of the form when one is given. ``on_stage(fraction,
text)`` reports each stage as it starts (fraction 0, 0.2, ... 0.8 of the run), for the
progress bar.
"""

from __future__ import annotations

import sys
import threading
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from biped_pin.config import RunConfig
from biped_pin.model.loader import BipedModel
from biped_pin.sim.result import SimulationResult

__all__ = ["STAGES", "AppRun", "run_app", "simulate_form"]

STAGES: tuple[str, ...] = (
    "loading the model",
    "building the gait reference",
    "simulating",
    "recording the animation",
    "drawing the plots",
)
"""The stages of a run, in order; the progress bar advances by one fifth per stage."""

OnStage = Callable[[float, str], None]

_ONE_RUN = threading.Lock()  # one run at a time per process: the warnings are its own


@dataclass(frozen=True, eq=False)
class AppRun:
    """What one press of Run produced: the result, the model, the standalone animation page
    (``scene_html``, its ``animation`` info) and the figures of ``biped-pin simulate``
    (:class:`~biped_pin.outputs.figures.RenderedFigure`: spec with title and caption, PNG, SVG);
    ``warnings``: the messages of the warnings the run raised (e.g. RK4 accuracy)."""

    config: RunConfig
    duration: float | None
    model: BipedModel
    result: SimulationResult
    scene_html: str
    animation: Any
    figures: tuple[Any, ...]
    warnings: tuple[str, ...] = ()


def simulate_form(
    config: RunConfig,
    duration: float | None = None,
    *,
    model: BipedModel | None = None,
    reference: Any = None,
) -> SimulationResult:
    """:func:`~biped_pin.run.run_config` for ``duration`` [s] of simulated time (None: the
    reference's own duration, exactly ``run_config``)."""
    from biped_pin.run import prepare
    from biped_pin.sim.closed_loop import simulate

    run = prepare(config, model, reference)
    options = dict(run.options)
    if duration is not None:
        options["duration"] = duration
    return simulate(run.model, run.reference, run.controller, **options)


def run_app(
    config: RunConfig,
    duration: float | None = None,
    *,
    fps: float = 30.0,
    on_stage: OnStage | None = None,
) -> AppRun:
    """Run ``config`` for ``duration`` [s] and build what the app shows: the meshcat
    animation at ``fps`` [1/s] and every figure of :data:`biped_pin.outputs.figures.FIGURES`
    (drawn in this process: no worker is forked from the app's threads)."""
    from biped_pin.outputs.figures import render_figures
    from biped_pin.run import build_model, build_reference
    from biped_pin.viz.animation import AnimationOptions, build_scene_html

    def stage(i: int) -> None:
        if on_stage is not None:
            on_stage(i / len(STAGES), STAGES[i])

    with _ONE_RUN, warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        stage(0)
        model = build_model(config)
        stage(1)
        reference = build_reference(config, model)
        stage(2)
        result = simulate_form(config, duration, model=model, reference=reference)
        stage(3)
        scene, info = build_scene_html(result, model, AnimationOptions(fps=fps))
        stage(4)
        figures = tuple(render_figures(result, model, parallel=False))
    shown = [w for w in caught if issubclass(w.category, UserWarning)]  # not deprecations
    notes = tuple(dict.fromkeys(f"{w.category.__name__}: {w.message}" for w in shown))
    for note in notes:
        print(f"biped-pin app: {note}", file=sys.stderr)
    return AppRun(config, duration, model, result, scene, info, figures, notes)
