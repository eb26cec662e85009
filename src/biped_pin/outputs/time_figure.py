"""A run's time figures drawn with matplotlib (headless, no pyplot): one axis per panel of a
:class:`~biped_pin.outputs.figure_data.TimePlot` over a shared time axis (the paper's Fig. 7
per leg, the joint moments, Lyapunov), and the fixed margins every figure of a run uses.
"""

from __future__ import annotations

from functools import partial
from typing import Any

from biped_pin.outputs import blanks
from biped_pin.outputs.figure_data import TimePlot, lyapunov_plot, torque_plot, tracking_plot
from biped_pin.sim.result import SimulationResult

__all__ = [
    "draw_time_plot",
    "fixed_margins",
    "make_blank",
    "plot_lyapunov",
    "plot_torques",
    "plot_tracking",
]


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


def _empty(size: tuple[float, float], panels: int) -> Any:
    """A figure of ``size`` [in] with ``panels`` axes over a shared time axis."""
    fig = _figure(*size)
    fig.subplots(panels, 1, sharex=True, squeeze=False)
    return fig


def make_blank(size: tuple[float, float], panels: int) -> None:
    """Build ahead the empty figure :func:`draw_time_plot` starts from for a plot of
    ``size`` [in] with ``panels`` panels (:mod:`biped_pin.outputs.blanks`)."""
    blanks.make(("time", size, panels), partial(_empty, size, panels), ticks=(8, 11))


_LABEL_PT = 9.0  # y labels [pt]
_EM_WIDTH = 0.62  # widest average character of a label, in em (DejaVu Sans: 0.55-0.6)


def _panel_height(plot: TimePlot) -> float:
    """The height [in] of each panel of ``plot`` (its size less its margins and gaps)."""
    _, _, bottom, top, hspace = plot.margins
    n = len(plot.panels)
    return (plot.size[1] - bottom - top - (n - 1) * hspace) / n


def _note_lines(note: str, height: float, size: float) -> list[str]:
    """A panel's sign note, in parentheses, as lines that fit along a y axis ``height`` [in]
    tall at ``size`` [pt]: broken after its commas only, so that each clause ("extensor +")
    stays whole (one line of the moments' note spilled past its panel into the next)."""
    if not note:
        return []
    width = max(1, int(height * 72.0 / (_EM_WIDTH * size)))  # characters a line
    lines: list[str] = []
    for clause in f"({note})".split(", "):
        if lines and len(lines[-1]) + 2 + len(clause) <= width:
            lines[-1] += f", {clause}"
        else:
            if lines:
                lines[-1] += ","
            lines.append(clause)
    return lines


def draw_time_plot(plot: TimePlot) -> Any:
    """A matplotlib Figure of a :class:`~biped_pin.outputs.figure_data.TimePlot`: one axis per panel
    (shared time axis), ``label [unit]`` (and the panel's sign note) on each y axis, the
    transitions shaded grey, [unit/kg] on the right axis of a panel with ``per_kg``; the sign
    note is broken into lines that fit beside its panel."""
    key = ("time", plot.size, len(plot.panels))
    fig = blanks.take(key, partial(_empty, plot.size, len(plot.panels)))
    axes = fig.axes
    for ax, panel in zip(axes, plot.panels, strict=True):
        for s in panel.series:
            ax.plot(plot.t, s.y, "--" if s.dashed else "-", color=s.colour, lw=s.width,
                    alpha=s.alpha, label=s.label)  # fmt: skip
        label = f"{panel.label} [{panel.unit}]"
        lines = [label, *_note_lines(panel.note, _panel_height(plot), _LABEL_PT)]
        ax.set_ylabel("\n".join(lines), fontsize=_LABEL_PT)
        if panel.per_kg:
            m = panel.per_kg
            per_kg = ax.secondary_yaxis(
                "right", functions=(lambda x, m=m: x / m, lambda x, m=m: x * m)
            )
            per_kg.set_ylabel(f"[{panel.unit}/kg]", fontsize=9)
        if panel.zero_line:
            ax.axhline(0.0, color="0.5", lw=0.8)
        if panel.legend == "outside":
            ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
        else:
            ax.legend(fontsize=8, loc=panel.legend, ncol=3 if panel.per_kg is not None else 1)
        ax.grid(True, alpha=0.3)
        for a, b in plot.shaded:
            ax.axvspan(a, b, color="0.5", alpha=0.12, lw=0)
    axes[-1].set_xlabel("time [s]")
    # y given: no automatic title placement (it measured every axis' extent on each drawing)
    axes[0].set_title(plot.title, fontsize=plot.title_size, y=1.0)
    left, right, bottom, top, hspace = plot.margins
    fixed_margins(fig, left=left, right=right, bottom=bottom, top=top, hspace=hspace)
    return fig


def plot_tracking(result: SimulationResult, side: str = "right") -> Any:
    """Fig. 7 for one leg: desired vs actual anatomical angle [deg] (top) and the error
    desired - actual [deg] (bottom); transitions shaded."""
    return draw_time_plot(tracking_plot(result, side))


def plot_torques(result: SimulationResult, *, mass: float | None = None) -> Any:
    """Joint moments of both legs [N m], anatomical (extensor +, ankle plantarflexor +), one
    panel per side; [N m/kg] on the right axis with the subject's ``mass`` [kg] (default:
    the one the run records); transitions shaded; effort limits not drawn."""
    return draw_time_plot(torque_plot(result, mass=mass))


def plot_lyapunov(result: SimulationResult) -> Any:
    """V = 1/2 v'Mv + 1/2 e'Kp e [J] (eq. 29) and dV/dt [W] against time."""
    return draw_time_plot(lyapunov_plot(result))
