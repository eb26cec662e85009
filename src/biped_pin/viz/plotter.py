"""The report's interactive plots: the runs'
:class:`~biped_pin.outputs.figure_data.TimePlot` s as data in the page, drawn in the browser
by a small hand-written SVG plotter (``report.js``, inlined).

Why hand-written: the report must stay one offline file; plotly.js (about 3.5 MB minified) or
Bokeh's scripts would double it and are not dependencies of the package, and uPlot is not
packaged for Python. The plotter needs only what the report does: stacked panels over one
time axis, zoom (wheel, drag, reset), hover values with units, a time cursor linked to the
meshcat animation, click to seek, legend entries that hide a curve; about 320 lines of script.

The data are float32 (7 significant digits) in base64; a run with more than :data:`MAX_POINTS`
samples is plotted at every k-th sample (stated in the page), the tables keep every sample.
"""

from __future__ import annotations

import base64
import html
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from importlib.resources import files
from typing import Any

import numpy as np

from biped_pin.outputs.figure_data import TimePlot
from biped_pin.sim.result import SimulationResult

__all__ = [
    "MAX_POINTS",
    "RUN_COLOURS",
    "PlotRun",
    "controls_html",
    "plot_host",
    "plot_script",
    "plots_data",
    "stride",
]

MAX_POINTS = 4000
"""Samples per curve at most (a longer run is plotted at every k-th sample): 4000 points keep
every gait feature of a 1 kHz recording of 4 s, and the page under ~0.1 MB per curve."""
RUN_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2")
"""One colour per run in a comparison (matplotlib's tab10 order)."""
_DASHES = ("", "6,3", "2,2", "8,3,2,3", "1,3", "10,4")


@dataclass(frozen=True)
class PlotRun:
    """A run in the page: ``name`` (legend), ``result``, ``colour`` (comparisons only)."""

    name: str
    result: SimulationResult
    colour: str | None = None


def stride(n: int) -> int:
    """Every how many samples a curve of ``n`` samples is plotted (<= MAX_POINTS points)."""
    return max(1, math.ceil(n / MAX_POINTS))


def _b64(x: Any, k: int) -> str:
    a = np.ascontiguousarray(np.asarray(x, dtype="<f4")[::k])
    return base64.b64encode(a.tobytes()).decode("ascii")


def _dash(dashed: bool) -> str:
    return "6,3" if dashed else ""


def plots_data(
    runs: Sequence[PlotRun], plots: Sequence[tuple[str, str, Sequence[TimePlot | None]]]
) -> dict[str, Any]:
    """The page's data: each plot ``(id, title, one TimePlot per run or None)``. With one
    run the curves keep their colours and dashes; with several, each run has one colour, the
    joints (or quantities) of a panel differ by dash, a reference curve (dashed in a single
    run: the desired angle) is thin and light, and each curve is labelled ``run: curve``."""
    many = len(runs) > 1
    ks = [stride(len(r.result.t)) for r in runs]
    out_runs = [
        {
            "name": r.name,
            "t0": float(r.result.t[0]),
            "duration": float(r.result.duration),
            "t": _b64(r.result.t, k),
        }
        for r, k in zip(runs, ks, strict=True)
    ]
    out_plots = []
    for pid, title, per_run in plots:
        first = next(p for p in per_run if p is not None)
        panels = []
        for j, panel in enumerate(first.panels):
            series = []
            for r, (run, tp) in enumerate(zip(runs, per_run, strict=True)):
                own = run.colour if many and run.colour else None
                if tp is None or j >= len(tp.panels):
                    continue
                kinds: list[str] = []
                for s in tp.panels[j].series:
                    kind = s.label.split(" ", 1)[0]  # "hip", "knee", "V", ...
                    kinds += [] if kind in kinds else [kind]
                    n = kinds.index(kind)
                    series.append(
                        {
                            "label": f"{run.name}: {s.label}" if many else s.label,
                            "colour": own or s.colour,
                            "dash": _DASHES[n % len(_DASHES)] if many else _dash(s.dashed),
                            "width": 1.0 if many and s.dashed else s.width,
                            "alpha": 0.45 if many and s.dashed else s.alpha,
                            "run": r,
                            "y": _b64(s.y, ks[r]),
                        }
                    )
            panels.append(
                {
                    "label": panel.label,
                    "unit": panel.unit,
                    "note": panel.note,
                    "zero": panel.zero_line,
                    "per_kg": panel.per_kg if not many else None,
                    "series": series,
                }
            )
        shaded = [list(ab) for ab in first.shaded] if not many else []
        out_plots.append({"id": pid, "title": title, "shaded": shaded, "panels": panels})
    return {"runs": out_runs, "plots": out_plots}


def plot_host(pid: str) -> str:
    """The element the plotter fills with plot ``pid``."""
    return f'<div class="host" id="host-{html.escape(pid, quote=True)}"></div>'


def controls_html(note: str) -> str:
    """Play / pause, the time slider and readout (they drive the animation, or the plots'
    cursor where there is none), and ``note`` (e.g. the plotted sample rate)."""
    return (
        '<div id="controls"><button id="play" type="button">play</button> '
        '<input id="time" type="range" min="0" max="1" step="0.001" value="0" '
        'aria-label="time [s]"> <span id="readout"></span>'
        f'<div class="note">{html.escape(note)}</div></div>'
    )


_CSS = """.plot{position:relative;margin:.4em 0 1.2em}.plotsvg{width:100%;height:auto;
font:12px system-ui,sans-serif;user-select:none}.plotbar{font-size:.8em;color:#666}
.plotbar button{font-size:.95em}.overlay{cursor:crosshair}.tip{position:absolute;display:none;
pointer-events:none;background:rgba(255,255,255,.94);border:1px solid #aaa;padding:4px 7px;
font:12px system-ui,sans-serif;white-space:nowrap;z-index:5}.legend{font-size:.82em}
.legend .item{display:inline-block;margin-right:1em;cursor:pointer}.legend .off{opacity:.35}
#controls{position:sticky;top:0;z-index:20;background:#fafafa;border:1px solid #ddd;
padding:5px 9px;margin:.6em 0}#controls input{width:60%;vertical-align:middle}
#controls .note{font-size:.78em;color:#666}
#readout{font-variant-numeric:tabular-nums}.ylabel,.xlabel{font-size:12px;fill:#333}
.xtick,.ytick{font-size:11px;fill:#444}.guide,.cursor,.brush{pointer-events:none}"""


def plot_script(data: dict[str, Any]) -> str:
    """The plotter's style and script with ``data`` (:func:`plots_data`), to put at the end
    of the page's body (after the plot hosts and the controls)."""
    js = files("biped_pin.viz").joinpath("report.js").read_text(encoding="utf-8")
    payload = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    return (
        f"<style>{_CSS}</style><script>window.BIPED_DATA = {payload};</script>\n"
        f"<script>\n{js}</script>"
    )
