"""The time plots of a run as data: one description per figure, drawn by matplotlib for the
PNG/SVG files (:mod:`biped_pin.outputs.figures`) and by the report's browser plotter
(:mod:`biped_pin.viz.plotter`), so that the curves, labels, colours and units are written once.

A :class:`TimePlot` is a title, the time axis [s], the transitions to shade and one or more
:class:`Panel` s sharing that axis; a panel is a y label, its unit and its :class:`Series`.
Conventions (:data:`biped_pin.outputs.summary.CONVENTIONS`): angles anatomical, flexion + (ankle
dorsiflexion +) [deg]; moments anatomical, extensor + (ankle plantarflexor +) [N m].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from biped_pin.model.joint_map import JOINT_KINDS, SIDES
from biped_pin.outputs.statistics import subject_mass
from biped_pin.sim.result import SimulationResult

__all__ = [
    "ANGLES",
    "BLANKS",
    "COLOURS",
    "KINDS",
    "MOMENTS",
    "Panel",
    "Series",
    "TimePlot",
    "lyapunov_plot",
    "roles_on",
    "torque_plot",
    "tracking_plot",
    "transitions",
]

KINDS = JOINT_KINDS
COLOURS = {"hip": "#1f77b4", "knee": "#2ca02c", "ankle": "#d62728"}
"""Joint colours (matplotlib's tab:blue, tab:green, tab:red), in every plot of a run."""
_PURPLE, _GREY, _ORANGE = "#9467bd", "#7f7f7f", "#ff7f0e"
ANGLES = "anatomical: flexion +, ankle dorsiflexion +"
MOMENTS = "anatomical: extensor +, ankle plantarflexor +"
_TRACKING_SIZE, _TORQUE_SIZE, _LYAPUNOV_SIZE = (9.5, 6.0), (8.0, 5.5), (8.0, 5.0)  # [in]
BLANKS = {
    "tracking": (_TRACKING_SIZE, 2),
    "torque": (_TORQUE_SIZE, len(SIDES)),
    "lyapunov": (_LYAPUNOV_SIZE, 2),
}
"""(size [in], panels) of each time plot: the empty figures a renderer may build ahead
(:func:`biped_pin.outputs.time_figure.make_blank`)."""


@dataclass(frozen=True, eq=False)
class Series:
    """One curve: ``label``, values ``y`` in the panel's unit (one per time sample)."""

    label: str
    y: np.ndarray
    colour: str
    dashed: bool = False
    width: float = 1.5
    alpha: float = 1.0


@dataclass(frozen=True, eq=False)
class Panel:
    """One axis of a time plot: ``label`` (without unit), ``unit`` (e.g. ``deg``, ``N m``),
    ``note`` (the sign convention), the series; ``zero_line`` draws y = 0; ``per_kg``: the
    subject mass [kg] of a right axis in ``unit``/kg; ``legend``: matplotlib placement."""

    label: str
    unit: str
    series: tuple[Series, ...]
    note: str = ""
    zero_line: bool = False
    per_kg: float | None = None
    legend: str = "outside"


@dataclass(frozen=True, eq=False)
class TimePlot:
    """Panels over one time axis ``t`` [s]; ``shaded``: (start, end) [s] of the transitions;
    ``size`` [in] and ``margins`` [in] (left, right, bottom, top, hspace) for matplotlib."""

    title: str
    t: np.ndarray
    panels: tuple[Panel, ...]
    shaded: tuple[tuple[float, float], ...] = ()
    size: tuple[float, float] = (8.0, 5.0)
    margins: tuple[float, float, float, float, float] = (0.8, 0.2, 0.5, 0.3, 0.15)
    title_size: float | None = None


def roles_on(result: SimulationResult, side: str) -> list[str]:
    """The roles of ``side`` the result records, hip to ankle."""
    return [f"{side}_{k}" for k in KINDS if f"{side}_{k}" in result.info.roles]


def transitions(result: SimulationResult) -> tuple[tuple[float, float], ...]:
    """(start, end) [s] of the transitions from rest into the gait and back (if known)."""
    g = result.info.gait
    if g is None or len(result.t) == 0:
        return ()
    t0, t1 = float(result.t[0]), float(result.t[-1])
    spans = ((t0, min(g.cycle_start, t1)), (max(g.cycle_end, t0), t1))
    return tuple((a, b) for a, b in spans if b > a)


def tracking_plot(result: SimulationResult, side: str = "right") -> TimePlot:
    """Fig. 7 for one leg: desired (dashed) and actual anatomical angle [deg], and the error
    desired - actual [deg] (anatomical error = sign * (q_des - q))."""
    actual, desired = result.anatomical("q"), result.anatomical("q_des")
    angles: list[Series] = []
    errors: list[Series] = []
    for role in roles_on(result, side):
        kind = role.split("_", 1)[1]
        c = COLOURS[kind]
        angles.append(Series(f"{kind} desired", np.degrees(desired[role]), c, True, 1.2))
        angles.append(Series(f"{kind} actual", np.degrees(actual[role]), c, False, 1.6, 0.8))
        errors.append(Series(kind, np.degrees(desired[role] - actual[role]), c))
    i = result.info
    return TimePlot(
        f"{side.capitalize()} leg: position ({i.controller}, {i.integrator}, dt = {i.dt:g} s); "
        "grey: transitions",
        result.t,
        (
            Panel("angle", "deg", tuple(angles), note=ANGLES),
            Panel("error desired - actual", "deg", tuple(errors), zero_line=True),
        ),
        transitions(result),
        size=_TRACKING_SIZE,
        margins=(0.95, 1.45, 0.5, 0.35, 0.15),
    )


def torque_plot(result: SimulationResult, *, mass: float | None = None) -> TimePlot:
    """Joint moments of both legs [N m], anatomical (extensor +, ankle plantarflexor +), one
    panel per side; [N m/kg] on the right axis with the subject's ``mass`` [kg] (default: the
    one the run records)."""
    mass = subject_mass(result.info) if mass is None else mass
    moments = result.anatomical_moments()
    panels = tuple(
        Panel(
            f"{side} moment",
            "N m",
            tuple(
                Series(r.split("_", 1)[1], np.asarray(moments[r]), COLOURS[r.split("_", 1)[1]])
                for r in roles_on(result, side)
            ),
            note=MOMENTS,
            zero_line=True,
            per_kg=mass or None,
            legend="upper right",
        )
        for side in SIDES
    )
    who = f", subject {mass:g} kg" if mass else ""
    return TimePlot(
        f"Joint moments ({MOMENTS}){who}; grey: transitions",
        result.t,
        panels,
        transitions(result),
        size=_TORQUE_SIZE,
        margins=(1.05, 0.75 if mass else 0.2, 0.5, 0.3, 0.15),  # 3 lines of y label
        title_size=10,
    )


def lyapunov_plot(result: SimulationResult) -> TimePlot:
    """V = 1/2 v'Mv + 1/2 e'Kp e [J] (eq. 29), the kinetic part, dV/dt [W] and, with a known
    Kv, the set point value -v'Kv v [W]."""
    rate = [Series("dV/dt", np.asarray(result.Vdot), _PURPLE)]
    if result.info.kv is not None:
        kv = np.asarray(result.info.kv)
        bound = -np.einsum("ni,ij,nj->n", result.v, kv, result.v)
        rate.append(Series("-v'Kv v (set point value)", bound, _ORANGE, True, 1.0))
    energy = (
        Series("V", np.asarray(result.V), _PURPLE),
        Series("kinetic 1/2 v'Mv", np.asarray(result.kinetic), _GREY, width=1.0),
    )
    return TimePlot(
        "Lyapunov function (eq. 29)",
        result.t,
        (
            Panel("V", "J", energy, legend="upper right"),
            Panel("dV/dt", "W", tuple(rate), legend="lower right"),
        ),
        size=_LYAPUNOV_SIZE,
        margins=(0.95, 0.2, 0.5, 0.3, 0.15),  # room for five-digit tick labels [W]
    )
