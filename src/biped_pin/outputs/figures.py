"""Result figures (matplotlib, headless Agg): the paper's Fig. 7 per leg, joint moments,
Lyapunov, Fig. 8; the one list of a run's figures (:data:`FIGURES`) and their rendering.

Conventions, stated on every figure (:data:`biped_pin.outputs.summary.CONVENTIONS`): angles are
anatomical angles [deg] (hip flexion +, knee flexion +, ankle dorsiflexion +), converted from
model joint angles with the result's joint map, so that the curves read like the gait
literature whatever the robot's joint conventions; joint moments are anatomical too, extensor
(ankle: plantarflexor) moment + as gait labs report them [N m], with N m/kg on the right axis
when the run records the subject's mass. The transitions from rest into the gait and back are
shaded grey: the summary's headline is over the steady cycles between them.

:func:`render_figures` draws each figure once and saves it as PNG and SVG from that one
drawing (the layout is computed for the PNG and kept for the SVG); the figures are rendered
in forked worker processes where that pays (:mod:`biped_pin.outputs._parallel`).
:func:`save_figures`
writes them, and the run report embeds the same PNGs.
"""

from __future__ import annotations

import io
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from biped_pin._files import atomic_write_bytes, ensure_output_dir
from biped_pin.model.joint_map import SIDES
from biped_pin.outputs._parallel import Task, run_tasks, share
from biped_pin.outputs.summary import subject_mass
from biped_pin.sim.result import SimulationResult

__all__ = [
    "FIGURES",
    "LYAPUNOV_NOTE",
    "FigureSpec",
    "RenderedFigure",
    "figure_specs",
    "fixed_margins",
    "model_of",
    "plot_lyapunov",
    "plot_torques",
    "plot_tracking",
    "render_figures",
    "render_tasks",
    "save_figures",
    "write_rendered",
]

_COLOURS = {"hip": "tab:blue", "knee": "tab:green", "ankle": "tab:red"}
_KINDS = ("hip", "knee", "ankle")
_ANGLES = "anatomical: flexion +, ankle dorsiflexion +"
_MOMENTS = "anatomical: extensor +, ankle plantarflexor +"
_DPI = 120


def _figure(width: float, height: float) -> Any:
    """A matplotlib Figure outside pyplot: no backend switch, no GUI, safe in any thread.

    Notebooks display it as a cell result or with ``IPython.display.display(fig)``. Its
    margins are fixed (:func:`fixed_margins`): a layout engine measures every text twice
    per drawing and cost a third of the rendering time.
    """
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height))


def fixed_margins(
    fig: Any,
    left: float,
    right: float,
    bottom: float,
    top: float,
    hspace: float = 0.0,
    wspace: float = 0.0,
) -> None:
    """Place the subplots of ``fig`` with margins and gaps given in inches [in]."""
    w, h = fig.get_size_inches()
    rows, cols = fig.axes[0].get_subplotspec().get_gridspec().get_geometry()
    plot_h = (h - bottom - top - (rows - 1) * hspace) / rows
    plot_w = (w - left - right - (cols - 1) * wspace) / cols
    fig.subplots_adjust(
        left=left / w,
        right=1 - right / w,
        bottom=bottom / h,
        top=1 - top / h,
        hspace=hspace / plot_h,
        wspace=wspace / plot_w,
    )


def _roles(result: SimulationResult, side: str) -> list[str]:
    return [f"{side}_{k}" for k in _KINDS if f"{side}_{k}" in result.info.roles]


def _shade_transitions(ax: Any, result: SimulationResult) -> None:
    """Grey bands over the transitions from rest into the gait and back (if known)."""
    g = result.info.gait
    if g is None or len(result.t) == 0:
        return
    t0, t1 = float(result.t[0]), float(result.t[-1])
    for a, b in ((t0, min(g.cycle_start, t1)), (max(g.cycle_end, t0), t1)):
        if b > a:
            ax.axvspan(a, b, color="0.5", alpha=0.12, lw=0)


def plot_tracking(result: SimulationResult, side: str = "right") -> Any:
    """Fig. 7 for one leg: desired vs actual anatomical angle [deg] (top) and the error
    desired - actual [deg] (bottom); transitions shaded."""
    actual, desired = result.anatomical("q"), result.anatomical("q_des")
    fig = _figure(9.5, 6)
    ax_pos, ax_err = fig.subplots(2, 1, sharex=True)
    for role in _roles(result, side):
        kind = role.split("_", 1)[1]
        c = _COLOURS[kind]
        ax_pos.plot(
            result.t, np.degrees(desired[role]), "--", color=c, lw=1.2, label=f"{kind} desired"
        )
        ax_pos.plot(
            result.t,
            np.degrees(actual[role]),
            "-",
            color=c,
            lw=1.6,
            alpha=0.8,
            label=f"{kind} actual",
        )
        # anatomical error = sign * (q_des - q): same sign as the plotted angle difference
        ax_err.plot(result.t, np.degrees(desired[role] - actual[role]), color=c, label=kind)
    ax_pos.set_ylabel(f"angle [deg]\n({_ANGLES})", fontsize=9)
    ax_pos.set_title(
        f"{side.capitalize()} leg: position ({result.info.controller}, "
        f"{result.info.integrator}, dt = {result.info.dt:g} s); grey: transitions"
    )
    ax_pos.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    ax_err.set_ylabel("error desired - actual [deg]", fontsize=9)
    ax_err.set_xlabel("time [s]")
    ax_err.axhline(0.0, color="0.5", lw=0.8)
    ax_err.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    for ax in (ax_pos, ax_err):
        ax.grid(True, alpha=0.3)
        _shade_transitions(ax, result)
    fixed_margins(fig, left=0.95, right=1.45, bottom=0.5, top=0.35, hspace=0.15)
    return fig


def plot_torques(result: SimulationResult, *, mass: float | None = None) -> Any:
    """Joint moments of both legs [N m], anatomical (extensor +, ankle plantarflexor +), one
    panel per side; [N m/kg] on the right axis with the subject's ``mass`` [kg] (default:
    the one the run records); transitions shaded; effort limits not drawn."""
    mass = subject_mass(result.info) if mass is None else mass
    moments = result.anatomical_moments()
    fig = _figure(8, 5.5)
    axes = fig.subplots(2, 1, sharex=True)
    for ax, side in zip(axes, SIDES, strict=True):
        for role in _roles(result, side):
            kind = role.split("_", 1)[1]
            ax.plot(result.t, moments[role], color=_COLOURS[kind], label=kind)
        ax.set_ylabel(f"{side} moment [N m]", fontsize=9)
        if mass:
            per_kg = ax.secondary_yaxis("right", functions=(lambda x: x / mass, lambda x: x * mass))
            per_kg.set_ylabel("[N m/kg]", fontsize=9)
        ax.axhline(0.0, color="0.5", lw=0.8)
        ax.grid(True, alpha=0.3)
        ax.legend(ncol=3, fontsize=8, loc="upper right")
        _shade_transitions(ax, result)
    axes[-1].set_xlabel("time [s]")
    who = f", subject {mass:g} kg" if mass else ""
    axes[0].set_title(f"Joint moments ({_MOMENTS}){who}; grey: transitions", fontsize=10)
    fixed_margins(fig, left=0.75, right=0.75 if mass else 0.2, bottom=0.5, top=0.3, hspace=0.15)
    return fig


LYAPUNOV_NOTE = (
    "V = 1/2 v'Mv + 1/2 e'Kp e (eq. 29) is the controller's energy-like certificate: it "
    "proves a set point is reached (dV/dt = -v'Kv v <= 0); while the gait moves it rises and "
    "falls, so it checks the controller, not the actuator demand."
)
"""The one sentence that explains the Lyapunov figure (its caption in the report)."""


def plot_lyapunov(result: SimulationResult) -> Any:
    """V = 1/2 v'Mv + 1/2 e'Kp e [J] (eq. 29) and dV/dt [W] against time."""
    fig = _figure(8, 5)
    ax_v, ax_d = fig.subplots(2, 1, sharex=True)
    ax_v.plot(result.t, result.V, color="tab:purple", label="V")
    ax_v.plot(result.t, result.kinetic, color="tab:gray", lw=1, label="kinetic 1/2 v'Mv")
    ax_v.set_ylabel("V [J]")
    ax_v.set_title("Lyapunov function (eq. 29)")
    ax_v.legend(fontsize=8, loc="upper right")
    ax_d.plot(result.t, result.Vdot, color="tab:purple", label="dV/dt")
    if result.info.kv is not None:
        kv = np.asarray(result.info.kv)
        bound = -np.einsum("ni,ij,nj->n", result.v, kv, result.v)
        ax_d.plot(
            result.t, bound, "--", color="tab:orange", lw=1, label="-v'Kv v (set point value)"
        )
    ax_d.set_ylabel("dV/dt [W]")
    ax_d.set_xlabel("time [s]")
    ax_d.legend(fontsize=8, loc="lower right")
    for ax in (ax_v, ax_d):
        ax.grid(True, alpha=0.3)
    fixed_margins(fig, left=0.8, right=0.2, bottom=0.5, top=0.3, hspace=0.15)
    return fig


# -- the figure list -----------------------------------------------------------------------

Draw = Callable[[SimulationResult, Any, Any], Any]


@dataclass(frozen=True)
class FigureSpec:
    """One figure of a run: file ``stem``, report ``title`` and ``caption``, and how to draw
    it, ``draw(result, model, cycle) -> Figure`` (``model``: only if ``needs_model``)."""

    stem: str
    title: str
    caption: str
    draw: Draw
    needs_model: bool = False
    side: str | None = None  # drawn only when the result has roles on this side


def _sequence(result: SimulationResult, model: Any, cycle: Any) -> Any:
    from biped_pin.viz.sequence import plot_sequence

    return plot_sequence(result, model, cycle=cycle)


def _strip(result: SimulationResult, model: Any, cycle: Any) -> Any:
    from biped_pin.viz.sequence import plot_frame_strip

    return plot_frame_strip(result, model, cycle=cycle)


def _tracking(side: str) -> FigureSpec:
    return FigureSpec(
        f"fig7_{side}",
        f"Fig. 7: tracking, {side} leg",
        f"Desired (dashed) and actual anatomical angles ({_ANGLES}) and the error.",
        lambda r, _m, _c: plot_tracking(r, side),
        side=side,
    )


FIGURES: tuple[FigureSpec, ...] = (
    _tracking("right"),
    _tracking("left"),
    FigureSpec(
        "torques",
        "Joint moments",
        f"Joint moments, {_MOMENTS}, as gait labs report them [N m].",
        lambda r, _m, _c: plot_torques(r),
    ),
    FigureSpec(
        "lyapunov",
        "Lyapunov function (eq. 29) and its derivative",
        LYAPUNOV_NOTE,
        lambda r, _m, _c: plot_lyapunov(r),
    ),
    FigureSpec(
        "fig8_sequence",
        "Fig. 8: movement sequence",
        "Both legs in the sagittal plane over one steady gait cycle (forward and up from the "
        "model).",
        _sequence,
        needs_model=True,
    ),
    FigureSpec(
        "fig8_strip",
        "Fig. 8: frame strip",
        "One panel per pose over the same cycle, with time and percent of the cycle.",
        _strip,
        needs_model=True,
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
        if (f.side is None or _roles(result, f.side)) and (model is not None or not f.needs_model)
    ]


def _draw_bytes(
    spec: FigureSpec, result: SimulationResult, model: Any, cycle: Any
) -> tuple[bytes, bytes]:
    """PNG and SVG of one drawing: the layout engine runs for the PNG, then is switched off
    so the SVG reuses the same axes positions instead of computing them again."""
    import matplotlib

    fig = spec.draw(result, model, cycle)
    png = io.BytesIO()
    fig.savefig(png, format="png", dpi=_DPI, pil_kwargs={"compress_level": 1})
    fig.set_layout_engine("none")
    svg = io.BytesIO()
    with matplotlib.rc_context({"svg.fonttype": "none", "svg.hashsalt": spec.stem}):
        fig.savefig(svg, format="svg", dpi=_DPI, metadata={"Date": None})
    return png.getvalue(), svg.getvalue()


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
    tasks = render_tasks(result, model, cycle)
    done = run_tasks([task for _, task in tasks], parallel=parallel)
    pairs = zip(tasks, done, strict=True)
    return [RenderedFigure(spec, png, svg) for (spec, _), (png, svg) in pairs]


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
