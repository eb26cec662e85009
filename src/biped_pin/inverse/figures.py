"""Figures of an inverse-dynamics result over the gait cycle, against the normative band.

One figure, moments [N m/kg] (top row) and powers [W/kg] (bottom row) of hip, knee and ankle,
both legs (right solid, left dashed) over percent of each foot's gait cycle (from its own
heel strikes), on the Schwartz 2008 mean +- 1 SD band; stance of each foot shaded on the
x-axis by the mean stance % of its complete cycles. A second figure shows the pelvis
residual over time (force [N] and moment [N m]).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from biped_pin._files import atomic_write_bytes
from biped_pin.inverse.normative import load_moment_power_band
from biped_pin.inverse.solve import InverseResult
from biped_pin.model.joint_map import JOINT_KINDS

__all__ = ["plot_moments_powers", "plot_residual", "save_inverse_figures"]

_STYLE = {"right": ("-", "tab:blue"), "left": ("--", "tab:orange")}
_LABEL = {"hip": "hip extensor +", "knee": "knee extensor +", "ankle": "ankle plantarflexor +"}


def _figure(width: float, height: float) -> Any:
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def _segments(pct: np.ndarray) -> list[slice]:
    """Index runs within one cycle (percent increasing, no NaN)."""
    good = np.isfinite(pct)
    breaks = np.flatnonzero(~good[1:] | ~good[:-1] | (np.diff(np.where(good, pct, 0.0)) < 0))
    starts = np.concatenate([[0], breaks + 1])
    stops = np.concatenate([breaks + 1, [pct.size]])
    return [slice(a, b) for a, b in zip(starts, stops, strict=True) if b - a > 1 and good[a]]


def plot_moments_powers(result: InverseResult) -> Any:
    """Moments and powers per kg over the gait cycle on the Schwartz 2008 band."""
    band = load_moment_power_band()
    fig = _figure(12, 6.5)
    axes = fig.subplots(2, 3, sharex=True)
    moments, powers = result.per_kg("moments"), result.per_kg("powers")
    for col, kind in enumerate(JOINT_KINDS):
        for row, (values, normative, unit) in enumerate(
            ((moments, band.moment, "N m/kg"), (powers, band.power, "W/kg"))
        ):
            ax = axes[row][col]
            mean, sd = normative[kind]
            ax.fill_between(
                band.cycle_pct, mean - sd, mean + sd, color="0.85", label="Schwartz 2008 ±1 SD"
            )
            ax.plot(band.cycle_pct, mean, color="0.5", lw=1.0)
            for side, (ls, colour) in _STYLE.items():
                role = f"{side}_{kind}"
                if role not in values or side not in result.events:
                    continue
                pct = result.cycle_percent(side)
                for i, seg in enumerate(_segments(pct)):
                    ax.plot(
                        pct[seg],
                        values[role][seg],
                        ls,
                        color=colour,
                        lw=1.5,
                        label=side if i == 0 else None,
                    )
                stance = result.events[side].stance_percent
                if stance:
                    ax.axvline(float(np.mean(stance)), color=colour, lw=0.8, ls=":")
            ax.axhline(0.0, color="k", lw=0.5)
            ax.set_title(f"{kind} {'moment' if row == 0 else 'power'}")
            ax.set_ylabel(f"{_LABEL[kind] if row == 0 else 'generation +'} [{unit}]")
            if row == 1:
                ax.set_xlabel("gait cycle [%] (dotted: toe off)")
            ax.set_xlim(0, 100)
    axes[0][0].legend(loc="upper right", fontsize=8)
    fig.suptitle(f"{result.name}: inverse dynamics, body mass {result.body_mass:g} kg")
    return fig


def plot_residual(result: InverseResult) -> Any:
    """The pelvis residual over time: force along y and z [N], moment about x [N m]."""
    fig = _figure(9, 4)
    ax_f, ax_m = fig.subplots(1, 2)
    weight = result.body_mass * 9.81
    ax_f.plot(result.time, result.residual[:, 0], label="forward (y)")
    ax_f.plot(result.time, result.residual[:, 1], label="up (z)")
    ax_f.set_title(f"pelvis residual force (body weight {weight:.0f} N)")
    ax_f.set_ylabel("[N]")
    ax_m.plot(result.time, result.residual[:, 2], color="tab:red")
    ax_m.set_title("pelvis residual moment about x")
    ax_m.set_ylabel("[N m]")
    for ax in (ax_f, ax_m):
        ax.set_xlabel("time [s]")
        ax.axhline(0.0, color="k", lw=0.5)
    ax_f.legend(fontsize=8)
    return fig


def save_inverse_figures(result: InverseResult, out: str | Path) -> list[Path]:
    """Write ``moments_powers`` and ``residual`` as PNG and SVG into folder ``out``."""
    import io

    out = Path(out)
    paths = []
    for name, fig in (
        ("moments_powers", plot_moments_powers(result)),
        ("residual", plot_residual(result)),
    ):
        for ext in ("png", "svg"):
            buf = io.BytesIO()
            fig.savefig(buf, format=ext, dpi=120)
            paths.append(atomic_write_bytes(out / f"{name}.{ext}", buf.getvalue()))
    return paths
