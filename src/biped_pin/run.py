"""One run from a :class:`~biped_pin.config.RunConfig`: model, gait, controller, simulation,
and the files ``biped-pin simulate`` writes."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from biped_pin._files import atomic_write_text, ensure_output_dir
from biped_pin.config import RunConfig
from biped_pin.control.laws import make_controller
from biped_pin.model.loader import BipedModel, load_model
from biped_pin.outputs.summary import Summary
from biped_pin.sim.result import SimulationResult

__all__ = [
    "PreparedRun",
    "build_model",
    "build_reference",
    "prepare",
    "run_config",
    "start_output_workers",
    "with_gait_file_record",
    "write_outputs",
]


@dataclass(frozen=True, eq=False)
class PreparedRun:
    """Everything :func:`biped_pin.simulate` needs for a configuration."""

    config: RunConfig
    model: BipedModel
    reference: Any
    controller: Any
    options: dict[str, Any]


def build_model(config: RunConfig) -> BipedModel:
    """Load the model a configuration names (shipped biped by default)."""
    m = config.model
    extra: dict[str, Any] = {}
    subject, actuator = config.subject.build(), config.actuator.build()
    if subject is not None:
        extra["subject"] = subject
    if actuator is not None:
        extra["actuator"] = actuator
    if m.robot is not None:
        from biped_pin.model.robots import load_robot

        return load_robot(m.robot, armature=m.armature, **extra)
    return load_model(m.urdf, joint_map=m.joint_map, armature=m.armature, **extra)


def build_reference(config: RunConfig, model: BipedModel) -> Any:
    """The gait reference a configuration's ``[gait]`` table describes, for ``model`` (its
    ``file``, when given, instead of the shipped ``source``)."""
    from biped_pin.gait.normative import gait_reference

    g = config.gait
    waypoints = list(g.waypoints) if isinstance(g.waypoints, tuple) else g.waypoints
    if g.file is not None:
        from biped_pin.gait.files import read_gait_file
        from biped_pin.gait.trial import file_reference

        data = read_gait_file(g.file, mode=g.file_mode, heel_strikes=g.heel_strikes)
        return file_reference(
            model,
            data,
            period=data.measured_period() if g.period == "file" else float(g.period),
            waypoints=waypoints,
            cycles=g.cycles,
            phase_shift=g.phase_shift,
            transition_time=g.transition_time,
        )
    return gait_reference(
        model,
        source=g.source,
        period=float(g.period),
        waypoints=waypoints,
        cycles=g.cycles,
        phase_shift=g.phase_shift,
        transition_time=g.transition_time,
    )


def prepare(
    config: RunConfig, model: BipedModel | None = None, reference: Any = None
) -> PreparedRun:
    """Load the model and build the gait reference (unless given), and the controller."""
    g, s, e = config.gait, config.simulation, config.environment
    if reference is None:  # refuse a run too long for memory before building its gait
        from biped_pin.gait.normative import check_cycles
        from biped_pin.sim._environment_path import CONTACT_DT
        from biped_pin.sim.closed_loop import check_run_size

        check_cycles(g.cycles)
        if g.file is None:  # a file's duration is known once it is read
            dt = s.dt if s.dt is not None else CONTACT_DT if e.has_contact else 1e-3
            check_run_size(g.duration, dt, s.record_every)
    bm = model if model is not None else build_model(config)
    ref = reference if reference is not None else build_reference(config, bm)
    if reference is None and config.gait.file is not None:
        from biped_pin.sim._environment_path import CONTACT_DT
        from biped_pin.sim.closed_loop import check_run_size

        dt = s.dt if s.dt is not None else CONTACT_DT if e.has_contact else 1e-3
        check_run_size(ref.duration, dt, config.simulation.record_every)
    c = config.controller
    controller = make_controller(c.kind, *c.gains(bm), c.feedforward or "none", c.stance_lag)
    # the belt's default speed: stride / period of the gait run (a file's own period)
    env = e.build(bm, period=float(getattr(ref, "period", g.period)), source=g.source)
    if e.reference == "belt" and env is not None:  # the stance foot rides the belt
        from biped_pin.gait.treadmill import adapt_to_belt

        ref = adapt_to_belt(bm, ref, env.belt_speed, **e.belt_options()).reference
    options = dict(
        duration=ref.duration,
        environment=env,
        dt=s.dt,
        integrator=s.integrator,
        control=s.control,
        control_period=s.control_period,
        saturate=s.saturate,
        record_every=s.record_every,
        rtol=s.rtol,
        atol=s.atol,
        kernel=s.kernel,
    )
    return PreparedRun(config, bm, ref, controller, options)


def run_config(
    config: RunConfig,
    *,
    model: BipedModel | None = None,
    reference: Any = None,
    progress: bool = False,
) -> SimulationResult:
    """Simulate a configuration and return the result (``model`` and ``reference``: already
    built from this configuration, e.g. cached by a sweep worker)."""
    from biped_pin.sim.closed_loop import simulate

    run = prepare(config, model, reference)
    result = simulate(run.model, run.reference, run.controller, progress=progress, **run.options)
    return with_gait_file_record(result, run.reference)


def with_gait_file_record(result: SimulationResult, reference: Any) -> SimulationResult:
    """``result`` with ``info.extra["gait_file"]`` (file, hash, timing, fit RMS per role
    [deg]: :func:`biped_pin.gait.trial.gait_file_record`) when the reference came from a
    user's gait file; else ``result`` itself."""
    if getattr(reference, "source_file", None) is None:
        return result
    from dataclasses import replace

    from biped_pin.gait.trial import gait_file_record

    extra = {**result.info.extra, "gait_file": gait_file_record(reference)}
    return replace(result, info=replace(result.info, extra=extra))


def write_outputs(
    result: SimulationResult,
    out_dir: str | Path,
    *,
    config: RunConfig,
    figures: bool = True,
    report: bool = False,
    model: BipedModel | None = None,
    parallel: bool = True,
    summary: Summary | None = None,
) -> list[Path]:
    """Write results.npz, the other ``[output] formats`` (``results.<format>``:
    :mod:`biped_pin.io.export`), summary.csv, summary.json, config.json, gait_file.json (a
    user's gait file: :func:`biped_pin.gait.trial.gait_file_record`), the figures (every
    entry of :data:`biped_pin.outputs.figures.FIGURES`, PNG and SVG) and, with ``report``,
    report.html.

    Each figure is drawn once (PNG and SVG from one drawing); the report plots the time
    figures from the data in the browser and shows the PNG of the others (Fig. 8); figures
    and the report's animation scene are built in worker processes where that pays
    (:mod:`biped_pin.outputs._parallel`; those of :func:`start_output_workers` if it was
    called) while this process writes the data files and the rest of the report
    (:func:`biped_pin.viz.report.report_page`). ``model``: the run's (default:
    reloaded from the result; Fig. 8 and the report need it). ``summary``: ``result.summary()``
    if the caller already has it (computed here otherwise, once for the files and the report).
    The report is skipped when the visualisation extras are not installed.
    """
    out = ensure_output_dir(out_dir)
    if report:
        try:
            from biped_pin.viz import report_parts
        except ImportError:
            report = False
    collect: Any = None
    if figures or report:  # drawn in workers while this process writes the data files
        from biped_pin.outputs.figures import start_figures
        from biped_pin.viz.results import model_for_result

        bm = model if model is not None else model_for_result(result)
        if report:
            collect = report_parts.start_report_parts(
                result, bm, parallel=parallel, all_figures=figures
            )
        else:
            start = start_figures(result, bm, parallel=parallel)
            collect = lambda: (start(), None)  # noqa: E731
    from biped_pin.io.export import export_run  # imported while the workers draw

    summary = result.summary() if summary is None else summary
    written = [
        *export_run(result, out, config.output.resolved()),
        atomic_write_text(out / "summary.csv", summary.to_csv()),
        atomic_write_text(out / "summary.json", summary.to_json()),
        atomic_write_text(out / "config.json", _config_json(config)),
    ]
    if "gait_file" in result.info.extra:
        import json

        record = json.dumps(result.info.extra["gait_file"], indent=2) + "\n"
        written.append(atomic_write_text(out / "gait_file.json", record))
    if collect is None:
        return written
    from biped_pin.outputs.figures import write_rendered

    if report:
        from biped_pin.viz import report as report_mod
    page = report_mod.report_page(result, bm, summary=summary) if report else None  # meanwhile
    rendered, scene = collect()
    if figures:
        written += write_rendered(rendered, out)
    if page is not None:
        from biped_pin.viz.animation import write_text

        written.append(write_text(out / "report.html", page(rendered, scene)))
    return written


def start_output_workers(model: BipedModel, *, figures: bool = True, report: bool = True) -> bool:
    """Before a run whose outputs :func:`write_outputs` will draw: fork the process that
    imports matplotlib (and meshcat for the report) while this one simulates, and give it
    ``model`` (Fig. 8 and the animation draw it); whether it was forked
    (:func:`biped_pin.outputs._parallel.start_workers`)."""
    if not (figures or report):
        return False
    from biped_pin.outputs._parallel import share, start_workers
    from biped_pin.outputs.figures import idle_work, preload

    loads = [preload]
    if report:
        try:
            from biped_pin.viz import animation
        except ImportError:
            pass
        else:
            loads.append(animation.preload)
    share(model.fingerprint, model)
    return start_workers(loads, idle_work() if figures else ())


def _config_json(config: RunConfig) -> str:
    import json

    return json.dumps({"digest": config.digest(), **config.to_dict()}, indent=2)
