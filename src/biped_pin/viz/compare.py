"""Several runs side by side in one offline HTML page (``biped-pin report RUN_A RUN_B ... -o
compare.html``): their time plots overlaid (one colour per run, the curves of a run told apart
by dash), the settings that tell them apart, and their summary tables side by side.

Runs of different durations are overlaid on one time axis, each curve over its own run; runs
of different robots are compared by joint role (a curve of a role one robot lacks is simply
absent); runs that share no joint role are refused. The page has no animation: its play /
pause and time slider move the plots' cursor.
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from pathlib import Path

from biped_pin.errors import ConfigError
from biped_pin.model.loader import BipedModel
from biped_pin.outputs.summary import CONVENTIONS
from biped_pin.sim.result import SimulationResult
from biped_pin.viz.animation import check_model, check_writable, write_text
from biped_pin.viz.plotter import (
    RUN_COLOURS,
    PlotRun,
    controls_html,
    plot_host,
    plot_script,
    plots_data,
)
from biped_pin.viz.report import REPORT_STYLE, run_settings, summary_tables

__all__ = ["MAX_RUNS", "compare_html", "distinguishing_settings", "write_compare"]

MAX_RUNS = len(RUN_COLOURS)
"""Runs one comparison overlays at most (one distinct colour each)."""
_SAME_FOR_ALL = ("signs and units",)
_NOT_SETTINGS = ("fingerprint", "status", "wall time", "signs and units")

_KEY = "Colour: the run; dash: the joint; thin and light: the desired angle."
_CSS = """.runs{display:flex;gap:1.2em;flex-wrap:wrap;align-items:flex-start}
.runs>div{flex:1 1 320px;overflow-x:auto}.diff td{font-weight:600}
.swatch{display:inline-block;width:.9em;height:.9em;margin-right:.35em;vertical-align:-1px}"""


def _check(runs: Sequence[tuple[str, SimulationResult, BipedModel]]) -> None:
    if len(runs) < 2:
        raise ConfigError(f"a comparison needs 2 or more runs, got {len(runs)}; "
                          "for one run write its report")  # fmt: skip
    if len(runs) > MAX_RUNS:
        raise ConfigError(f"{len(runs)} runs: a comparison overlays at most {MAX_RUNS}; "
                          "compare fewer runs at a time")  # fmt: skip
    for _, result, model in runs:
        check_model(result, model)
        if len(result.t) < 2:
            raise ConfigError(f"run {result.info.model_name!r} holds {len(result.t)} sample(s): "
                              "nothing to plot")  # fmt: skip
    common = set.intersection(*(set(r.info.roles) for _, r, _ in runs))
    if not common:
        names = ", ".join(f"{n} ({r.info.model_name}: {', '.join(sorted(r.info.roles))})"
                          for n, r, _ in runs)  # fmt: skip
        raise ConfigError(f"the runs share no joint role, so no curve can be compared: {names}")


def distinguishing_settings(
    runs: Sequence[tuple[str, SimulationResult, BipedModel]],
) -> tuple[list[str], list[list[str]]]:
    """The settings rows of the runs (:func:`~biped_pin.viz.report.run_settings`): names and
    one list of values per row; a row whose values differ tells the runs apart."""
    per_run = [dict(run_settings(r, m)) for _, r, m in runs]
    every = dict.fromkeys(k for s in per_run for k in s)  # rows only some runs have (a gait file)
    names = [k for k in every if k not in _SAME_FOR_ALL]
    return names, [[s.get(k, "") for s in per_run] for k in names]


def _settings_table(names: list[str], rows: list[list[str]], runs: list[PlotRun]) -> str:
    head = "".join(
        f'<th><span class="swatch" style="background:{r.colour}"></span>{html.escape(r.name)}</th>'
        for r in runs
    )
    body = []
    for name, values in zip(names, rows, strict=True):
        differs = len(set(values)) > 1
        cells = "".join(f"<td>{html.escape(v)}</td>" for v in values)
        body.append(f'<tr class="{"diff" if differs else ""}"><th>{name}</th>{cells}</tr>')
    return f'<table class="meta settings"><tr><th></th>{head}</tr>{"".join(body)}</table>'


def _legend_line(names: list[str], rows: list[list[str]], runs: list[PlotRun]) -> str:
    """One line per run: its colour, name and the settings that differ between the runs."""
    pairs = zip(names, rows, strict=True)
    differing = [(n, v) for n, v in pairs if len(set(v)) > 1 and n not in _NOT_SETTINGS]
    items = []
    for k, r in enumerate(runs):
        what = "; ".join(f"{n}: {v[k]}" for n, v in differing) or "same settings"
        items.append(
            f'<li><span class="swatch" style="background:{r.colour}"></span>'
            f"<b>{html.escape(r.name)}</b>: {html.escape(what)}</li>"
        )
    return f'<ul class="runlegend">{"".join(items)}</ul>'


def compare_html(runs: Sequence[tuple[str, SimulationResult, BipedModel]]) -> str:
    """The comparison page of ``runs`` ((name, result, model) each) as one HTML string."""
    from biped_pin.outputs.figures import FIGURES, figure_specs

    _check(runs)
    plot_runs = [PlotRun(name, result, RUN_COLOURS[k]) for k, (name, result, _) in enumerate(runs)]
    names, rows = distinguishing_settings(runs)
    applicable = [{s.stem for s in figure_specs(r, m)} for _, r, m in runs]
    parts = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'>",
        f"<title>biped_pin: {len(runs)} runs compared</title>",
        f"<style>{REPORT_STYLE}{_CSS}</style></head><body>",
        f"<h1>biped_pin: {len(runs)} runs compared</h1>",
        _legend_line(names, rows, plot_runs),
        "<h2>Settings</h2>",
        '<p class="note">Rows in bold differ between the runs.</p>',
        _settings_table(names, rows, plot_runs),
        "<h2>Actuator sizing summaries</h2>",
        '<div class="runs">',
        *(
            f"<div><h3>{html.escape(n)}</h3>{''.join(summary_tables(r.summary()))}</div>"
            for n, r, _ in runs
        ),
        "</div>",
        f'<p class="note">Signs and units: {html.escape(CONVENTIONS)}.</p>',
        controls_html(
            "No animation in a comparison: play and the slider move the plots' cursor. Wheel "
            "or drag on a plot zooms the time axis, double-click resets, hover shows the values."
        ),
    ]
    plots = []
    for spec in FIGURES:
        if spec.plot is None or not any(spec.stem in a for a in applicable):
            continue
        per_run = [
            spec.plot(r) if spec.stem in a else None
            for (_, r, _), a in zip(runs, applicable, strict=True)
        ]
        title = spec.title  # a run's own title names its controller: not the comparison's
        parts += [
            f"<h2>{html.escape(spec.title)}</h2>",
            f'<p class="note">{html.escape(spec.caption)} {_KEY}</p>',
            plot_host(spec.stem),
        ]
        plots.append((spec.stem, title, per_run))
    parts += [plot_script(plots_data(plot_runs, plots)), "</body></html>"]
    return "\n".join(parts)


def write_compare(
    runs: Sequence[tuple[str, SimulationResult, BipedModel]], out_path: str | Path
) -> Path:
    """Write the comparison page of ``runs`` ((name, result, model) each) atomically."""
    path = check_writable(out_path)
    return write_text(path, compare_html(runs))
