"""Fig. 8, the movement sequence: both legs in the sagittal plane over one gait cycle.

Drawn from forward kinematics (:func:`biped_pin.dynamics.rigid_body.forward_kinematics`) with
matplotlib (no display needed) in the model's sagittal plane: the horizontal axis is the
model's forward axis [m], the vertical one its up axis [m], both taken from the model
(:func:`~biped_pin.viz.scene.sagittal_axes`: the base y and z axes for the shipped biped, the
base x and z axes for talos and romeo). :func:`plot_sequence` is the stroboscopic view, each
pose shifted forward by ``spacing`` [m] (0 overlays them); :func:`plot_frame_strip` puts each
pose in its own panel.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from biped_pin._files import atomic_write_bytes, ensure_output_dir
from biped_pin.errors import ConfigError
from biped_pin.model.loader import BipedModel
from biped_pin.outputs import blanks
from biped_pin.outputs.figures import fixed_margins
from biped_pin.sim.result import SimulationResult
from biped_pin.viz._deps import require
from biped_pin.viz.animation import check_model, sample
from biped_pin.viz.scene import LEG_COLOURS, sagittal_axes

__all__ = [
    "cycle_window",
    "leg_points",
    "make_sequence_blank",
    "make_strip_blank",
    "plot_frame_strip",
    "plot_sequence",
    "save_sequence",
]

_CHAIN = ("hip", "knee", "ankle", "toe")


def cycle_window(result: SimulationResult, cycle: Any = None) -> tuple[float, float]:
    """Start and end [s] of the cycle to draw.

    ``cycle``: a ``(start, end)`` pair [s]; or an object with ``cycle_start`` and ``period``
    [s] (a :class:`~biped_pin.gait.normative.GaitReference`: its first cycle); or ``None``: the
    middle
    steady cycle the run recorded (``result.info.gait``) if it lies inside the run, else the
    whole run.
    """
    t0, t1 = float(result.t[0]), float(result.t[-1])
    g = result.info.gait
    if cycle is None and g is not None and g.cycles > 0:
        a, b = g.cycle(g.cycles // 2)
        if t0 - 1e-9 <= a and b <= t1 + 1e-9:
            cycle = (a, b)
    if isinstance(cycle, dict):
        cycle = (cycle["cycle_start"], cycle["cycle_start"] + cycle["period"]) if cycle else None
    elif cycle is not None and hasattr(cycle, "cycle_start") and hasattr(cycle, "period"):
        cycle = (cycle.cycle_start, cycle.cycle_start + cycle.period)
    if cycle is None:
        return t0, t1
    a, b = (float(c) for c in cycle)
    if not (t0 - 1e-9 <= a < b <= t1 + 1e-9):
        raise ConfigError(
            f"cycle [{a:.3f}, {b:.3f}] s is not inside the run [{t0:.3f}, {t1:.3f}] s"
        )
    return a, b


def leg_points(
    model: BipedModel, q: np.ndarray, axes: np.ndarray | None = None
) -> dict[str, np.ndarray]:
    """Per side, the (forward, up) coordinates [m] of hip, knee, ankle, toe (those present)
    at pose q [rad]; ``axes``: :func:`~biped_pin.viz.scene.sagittal_axes` of the model."""
    from biped_pin.dynamics.rigid_body import forward_kinematics

    rows = (sagittal_axes(model) if axes is None else axes)[1:]
    out = {}
    for side, pts in forward_kinematics(model, q).items():
        out[side] = np.array([rows @ pts[k] for k in _CHAIN if k in pts])
    return out


def _axis_name(u: np.ndarray) -> str:
    """'+y', '-x', ... for a base axis, else the vector's components."""
    k = int(np.argmax(np.abs(u)))
    if abs(abs(u[k]) - 1.0) < 1e-6:
        return ("+" if u[k] > 0 else "-") + "xyz"[k]
    return "(" + ", ".join(f"{c:.2f}" for c in u) + ")"


def _poses(
    result: SimulationResult, model: BipedModel, cycle: Any, n: int, key: str
) -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
    check_model(result, model)
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 200:
        raise ConfigError(f"number of poses {n!r} must be an integer in 1..200")
    a, b = cycle_window(result, cycle)
    times = np.linspace(a, b, n)
    return times, sample(result, times - float(result.t[0]), key), (a, b)


def _draw_pose(ax: Any, pts: dict[str, np.ndarray], dy: float, alpha: float) -> None:
    for side in ("left", "right"):
        if side not in pts:
            continue
        p = pts[side]
        colour = LEG_COLOURS[side]
        ax.plot(
            p[:, 0] + dy,
            p[:, 1],
            "-",
            color=colour,
            lw=2.2,
            alpha=alpha,
            solid_capstyle="round",
            zorder=3 if side == "right" else 2,
        )
        ax.plot(
            p[:-1, 0] + dy,
            p[:-1, 1],
            "o",
            color=colour,
            ms=3.5,
            alpha=alpha,
            zorder=4 if side == "right" else 2,
        )


def _sequence_axes() -> Any:
    """The empty figure of :func:`plot_sequence` (its width is set from the poses)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4.5, 4.0))
    fig.add_subplot(1, 1, 1)
    return fig


def _strip_axes(n_frames: int) -> Any:
    """The empty figure of :func:`plot_frame_strip`: ``n_frames`` panels sharing both axes
    (its height is set from the poses)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(1.5 * n_frames + 0.4, 3.0))
    fig.subplots(1, n_frames, sharex=True, sharey=True, squeeze=False)
    return fig


def make_strip_blank(n_frames: int = 8) -> None:
    """Build ahead the empty figure of :func:`plot_frame_strip` with ``n_frames`` panels
    (:mod:`biped_pin.outputs.blanks`: a renderer process does it while it waits for the
    run)."""
    blanks.make(("fig8_strip", n_frames), partial(_strip_axes, n_frames), ticks=(4, 7))


def make_sequence_blank() -> None:
    """Build ahead the empty figure of :func:`plot_sequence` (as :func:`make_strip_blank`)."""
    blanks.make("fig8_sequence", _sequence_axes, ticks=(10, 7))


def _legend(ax: Any) -> None:
    for side in ("right", "left"):
        ax.plot([], [], "-", color=LEG_COLOURS[side], lw=2.2, label=f"{side} leg")
    ax.legend(loc="upper right", fontsize=8, frameon=False)


def plot_sequence(
    result: SimulationResult,
    model: BipedModel,
    *,
    cycle: Any = None,
    n_poses: int = 11,
    spacing: float | None = None,
    desired: bool = False,
    title: str | None = None,
) -> Any:
    """Fig. 8: ``n_poses`` poses over one cycle (see :func:`cycle_window`), both legs.

    ``spacing`` [m]: forward shift between successive poses (default: 0.3 leg lengths; 0
    overlays them, later poses darker). ``desired``: draw q_des instead of q.
    Returns a matplotlib Figure.
    """
    require("matplotlib.figure", package="matplotlib")
    times, qs, (a, b) = _poses(result, model, cycle, n_poses, "q_des" if desired else "q")
    axes = sagittal_axes(model)
    rest = np.concatenate(list(leg_points(model, model.q_rest, axes).values()))
    leg = float(np.ptp(rest[:, 1])) or 1.0
    dy = 0.3 * leg if spacing is None else float(spacing)
    poses = [leg_points(model, q, axes) for q in qs]
    ys = np.concatenate([p[:, 0] + k * dy for k, pp in enumerate(poses) for p in pp.values()])
    zs = np.concatenate([p[:, 1] for pp in poses for p in pp.values()])
    aspect = float(np.ptp(ys)) / max(float(np.ptp(zs)), 1e-6)
    fig = blanks.take("fig8_sequence", _sequence_axes)
    fig.set_size_inches(min(18.0, max(4.5, 1.4 + 3.0 * aspect)), 4.0)
    ax = fig.axes[0]
    for k, pts in enumerate(poses):
        alpha = 1.0 if dy > 0 else 0.25 + 0.75 * k / max(n_poses - 1, 1)
        _draw_pose(ax, pts, k * dy, alpha)
        if dy > 0:
            ax.annotate(f"{times[k] - a:.2f}", (k * dy, 0.04 * leg), ha="center", fontsize=7)
    ax.set_aspect("equal")
    ax.set_xlabel(
        f"forward {_axis_name(axes[1])} [m]" + (f" (+{dy:.2f} m per pose)" if dy > 0 else "")
    )
    ax.set_ylabel(f"up {_axis_name(axes[2])} [m]")
    what = "desired" if desired else "simulated"
    # y given: no automatic title placement (it measures the axes' extent on each drawing)
    ax.set_title(title or f"Movement sequence ({what}), t = {a:.2f} .. {b:.2f} s", y=1.0)
    _legend(ax)
    fixed_margins(fig, left=0.75, right=0.15, bottom=0.5, top=0.3)
    return fig


def plot_frame_strip(
    result: SimulationResult,
    model: BipedModel,
    *,
    cycle: Any = None,
    n_frames: int = 8,
    desired: bool = False,
) -> Any:
    """Fig. 8 as a strip: one panel per pose over one cycle, with time and cycle percent."""
    require("matplotlib.figure", package="matplotlib")
    times, qs, (a, b) = _poses(result, model, cycle, n_frames, "q_des" if desired else "q")
    axes_ = sagittal_axes(model)
    poses = [leg_points(model, q, axes_) for q in qs]
    pts = np.concatenate([p for pp in poses for p in pp.values()])
    ratio = float(np.ptp(pts[:, 1])) / max(float(np.ptp(pts[:, 0])), 1e-6)
    height = 1.1 + 1.5 * min(max(ratio, 0.3), 3.0)
    fig = blanks.take(("fig8_strip", n_frames), partial(_strip_axes, n_frames))
    fig.set_size_inches(1.5 * n_frames + 0.4, height)
    axes = fig.axes
    for k, (ax, pose) in enumerate(zip(axes, poses, strict=True)):
        _draw_pose(ax, pose, 0.0, 1.0)
        pct = 100.0 * (times[k] - a) / (b - a) if b > a else 0.0
        ax.set_title(f"t = {times[k]:.2f} s\n{pct:.0f} %", fontsize=8, y=1.0)  # placed once
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
    axes[0].set_ylabel(f"up {_axis_name(axes_[2])} [m]")
    fig.supxlabel(f"forward {_axis_name(axes_[1])} [m]", fontsize=8)
    fixed_margins(fig, left=0.7, right=0.1, bottom=0.5, top=0.45, wspace=0.12)
    return fig


def save_sequence(
    fig: Any,
    out_dir: str | Path,
    stem: str = "fig8_sequence",
    *,
    formats: Sequence[str] = ("png", "svg"),
) -> list[Path]:
    """Save ``fig`` as ``out_dir/stem.png`` and ``.svg`` (atomically); return the paths."""
    folder = ensure_output_dir(out_dir)
    paths = []
    for fmt in formats:
        if fmt not in ("png", "svg", "pdf"):
            raise ConfigError(f"figure format {fmt!r} unknown; use png, svg or pdf")
        buf = io.BytesIO()
        meta = {"Date": None} if fmt == "svg" else {}
        fig.savefig(buf, format=fmt, dpi=150, metadata=meta)
        paths.append(atomic_write_bytes(folder / f"{stem}.{fmt}", buf.getvalue()))
    return paths
