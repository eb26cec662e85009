"""Result figures (matplotlib, headless Agg): the paper's Fig. 7 per leg, torques, Lyapunov.

Angles are plotted as anatomical angles [deg] (hip flexion +, knee flexion +, ankle
dorsiflexion +), converted from model joint angles with the result's joint map, so that the
curves read like the gait literature whatever the robot's joint conventions.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np

from biped_pin._files import atomic_write_bytes, ensure_output_dir
from biped_pin.joint_map import SIDES
from biped_pin.result import SimulationResult

__all__ = ["plot_lyapunov", "plot_torques", "plot_tracking", "save_figures"]

_COLOURS = {"hip": "tab:blue", "knee": "tab:green", "ankle": "tab:red"}
_KINDS = ("hip", "knee", "ankle")


def _figure(width: float, height: float) -> Any:
    """A matplotlib Figure outside pyplot: no backend switch, no GUI, safe in any thread.

    Notebooks display it as a cell result or with ``IPython.display.display(fig)``.
    """
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def _roles(result: SimulationResult, side: str) -> list[str]:
    return [f"{side}_{k}" for k in _KINDS if f"{side}_{k}" in result.info.roles]


def plot_tracking(result: SimulationResult, side: str = "right") -> Any:
    """Fig. 7 for one leg: desired vs actual angle [deg] (top) and error [deg] (bottom)."""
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
    ax_pos.set_ylabel("angle [deg]")
    ax_pos.set_title(
        f"{side.capitalize()} leg: position ({result.info.controller}, "
        f"{result.info.integrator}, dt = {result.info.dt:g} s)"
    )
    ax_pos.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    ax_err.set_ylabel("position error [deg]")
    ax_err.set_xlabel("time [s]")
    ax_err.axhline(0.0, color="0.5", lw=0.8)
    ax_err.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    for ax in (ax_pos, ax_err):
        ax.grid(True, alpha=0.3)
    return fig


def plot_torques(result: SimulationResult) -> Any:
    """Joint torques [N m] of both legs, one panel per side, effort limits not drawn."""
    fig = _figure(8, 5.5)
    axes = fig.subplots(2, 1, sharex=True)
    for ax, side in zip(axes, SIDES, strict=True):
        for role in _roles(result, side):
            kind = role.split("_", 1)[1]
            ax.plot(result.t, result.tau[:, result.index(role)], color=_COLOURS[kind], label=kind)
        ax.set_ylabel(f"{side} torque [N m]")
        ax.grid(True, alpha=0.3)
        ax.legend(ncol=3, fontsize=8, loc="upper right")
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title("Joint torques")
    return fig


def plot_lyapunov(result: SimulationResult) -> Any:
    """V = 1/2 v'Mv + 1/2 e'Kp e [J] (eq. 29) and dV/dt [W] against time."""
    fig = _figure(8, 5)
    ax_v, ax_d = fig.subplots(2, 1, sharex=True)
    ax_v.plot(result.t, result.V, color="tab:purple", label="V")
    ax_v.plot(result.t, result.kinetic, color="tab:gray", lw=1, label="kinetic 1/2 v'Mv")
    ax_v.set_ylabel("V [J]")
    ax_v.set_title("Lyapunov function (eq. 29)")
    ax_v.legend(fontsize=8)
    ax_d.plot(result.t, result.Vdot, color="tab:purple", label="dV/dt")
    if result.info.kv is not None:
        kv = np.asarray(result.info.kv)
        bound = -np.einsum("ni,ij,nj->n", result.v, kv, result.v)
        ax_d.plot(
            result.t, bound, "--", color="tab:orange", lw=1, label="-v'Kv v (set point value)"
        )
    ax_d.set_ylabel("dV/dt [W]")
    ax_d.set_xlabel("time [s]")
    ax_d.legend(fontsize=8)
    for ax in (ax_v, ax_d):
        ax.grid(True, alpha=0.3)
    return fig


def _save(fig: Any, stem: Path) -> list[Path]:
    out = []
    for ext in ("png", "svg"):
        buf = io.BytesIO()
        fig.savefig(buf, format=ext, dpi=120)
        out.append(atomic_write_bytes(stem.with_suffix(f".{ext}"), buf.getvalue()))
    return out


def save_figures(result: SimulationResult, out_dir: str | Path) -> list[Path]:
    """Write fig7_right, fig7_left, torques and lyapunov as PNG and SVG; return the paths."""
    out = ensure_output_dir(out_dir)
    paths: list[Path] = []
    for side in SIDES:
        if _roles(result, side):
            paths += _save(plot_tracking(result, side), out / f"fig7_{side}")
    paths += _save(plot_torques(result), out / "torques")
    paths += _save(plot_lyapunov(result), out / "lyapunov")
    return paths
