"""The run information of a report: the settings table (subject, gait, controller and gains,
actuator assumptions, integrator, signs, status) and the actuator-sizing summary as HTML
tables, and the style sheet of the report and of the comparison page
(:mod:`biped_pin.viz.report`, :mod:`biped_pin.viz.compare`).
"""

from __future__ import annotations

import html
from typing import Any

import numpy as np

from biped_pin.model.loader import BipedModel
from biped_pin.outputs.actuator_summary import motor_text
from biped_pin.outputs.statistics import recorded_subject
from biped_pin.outputs.summary import CONVENTIONS, Summary
from biped_pin.sim.result import SimulationResult

__all__ = ["REPORT_STYLE", "meta_table", "run_settings", "summary_tables"]

REPORT_STYLE = """body{font-family:system-ui,sans-serif;margin:1.5em auto;max-width:1150px;
color:#222}
h1{font-size:1.5em}h2{font-size:1.15em;margin-top:1.6em;border-bottom:1px solid #ddd}
table{border-collapse:collapse;font-size:.9em}td,th{padding:3px 9px;border-bottom:1px solid #eee}
td.n{text-align:right;font-variant-numeric:tabular-nums}th{text-align:left;background:#f5f5f5}
img{max-width:100%}iframe{width:100%;height:560px;border:1px solid #ccc}
.meta td:first-child{color:#666}p.note{color:#555;font-size:.9em}
p.ptitle{font-size:.9em;margin:.2em 0}"""
"""The report's style sheet (also the comparison page's)."""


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
