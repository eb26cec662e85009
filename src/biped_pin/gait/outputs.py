"""Files of a gait reference for the ``biped-pin gait`` command: a CSV and its plot."""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from biped_pin._files import atomic_write_bytes, atomic_write_text, ensure_output_dir
from biped_pin.errors import TrajectoryError
from biped_pin.gait._cycle import JOINTS
from biped_pin.gait._times import positive_time
from biped_pin.gait.normative import GaitReference, gait_reference
from biped_pin.gait.tables import load_gait_table

__all__ = ["GaitOutputs", "write_gait_outputs"]


@dataclass(frozen=True)
class GaitOutputs:
    """Files written by :func:`write_gait_outputs`, and the reference they show."""

    csv: Path
    png: Path
    svg: Path
    reference: GaitReference


def write_gait_outputs(
    out_dir: str | Path,
    *,
    model: Any,
    dt: float = 0.005,
    stem: str = "gait_reference",
    **options: Any,
) -> GaitOutputs:
    """Write ``<stem>.csv`` (``time_s``, ``q_<joint>_rad``, ``<role>_deg``, every ``dt`` [s])
    and the plot ``<stem>.png``/``.svg``; ``options`` go to :func:`gait_reference`
    (``source``, ``period``, ``waypoints``, ``cycles``, ...). Each file is written atomically."""
    ref = gait_reference(model, **options)
    dt = positive_time("dt", dt)
    rows = ref.duration / dt
    if rows > 1e7:
        raise TrajectoryError(
            f"dt={dt!r} s gives {rows:.3g} rows over {ref.duration:g} s; give dt >= "
            f"{ref.duration / 1e7:.3g} s"
        )
    out = ensure_output_dir(out_dir)
    t = np.linspace(ref.t0, ref.t_end, round(rows) + 1)
    data = np.column_stack([t, ref(t, 0)[0], np.rad2deg(ref.anatomical(t)[0])])
    head = ["time_s", *(f"q_{n}_rad" for n in ref.joint_names), *(f"{r}_deg" for r in ref.roles)]

    text = io.StringIO()
    text.write(",".join(head) + "\n")
    np.savetxt(text, data, delimiter=",", fmt="%.10g")
    paths = GaitOutputs(out / f"{stem}.csv", out / f"{stem}.png", out / f"{stem}.svg", ref)
    atomic_write_text(paths.csv, text.getvalue())
    fig = _figure(ref)
    for path, options in (
        (paths.png, {"format": "png", "dpi": 110}),
        (paths.svg, {"format": "svg"}),
    ):
        buf = io.BytesIO()
        fig.savefig(buf, **options)
        atomic_write_bytes(path, buf.getvalue())
    return paths


def _figure(ref: GaitReference) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 9), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 2, squeeze=False)
    tab, band = ref.table, load_gait_table("schwartz2008")
    pct = np.linspace(0.0, 100.0, 501)
    right = np.rad2deg(ref.cycle(pct / 100.0 * ref.period, 0)[0])
    left = np.rad2deg(ref.cycle((pct / 100.0 - ref.phase_shift) * ref.period, 0)[0])
    wp = np.rad2deg(ref.cycle(ref.waypoint_pct / 100.0 * ref.period, 0)[0])
    t = np.linspace(ref.t0, ref.t_end, 2000)
    anat = np.rad2deg(ref.anatomical(t)[0])
    for j, name in enumerate(JOINTS):
        ax, axt = axes[j]
        mean, sd = band.angles[:, j], getattr(band, f"{name}_sd")
        ax.fill_between(
            band.cycle_pct,
            mean - sd,
            mean + sd,
            color="0.85",
            label="Schwartz 2008 mean ± SD (children)",
        )
        ax.plot(tab.cycle_pct, tab.angles[:, j], "k.", label=f"data: {tab.source}")
        ax.plot(pct, right[:, j], "C0-", label="spline, right leg")
        ax.plot(pct, left[:, j], "C3--", label=f"left leg ({ref.phase_shift:.0%} later)")
        ax.plot(ref.waypoint_pct, wp[:, j], "C0o", mfc="none", label="waypoints")
        ax.set(ylabel=f"{name} [deg]", xlim=(0, 100))
        for side, style in (("right", "C0-"), ("left", "C3--")):
            if f"{side}_{name}" in ref.roles:
                axt.plot(t, anat[:, ref.roles.index(f"{side}_{name}")], style, label=side)
        for x in (ref.cycle_start, ref.cycle_end):
            axt.axvline(x, color="0.6", lw=0.8)
        axt.set(ylabel=f"{name} [deg]")
    axes[0][0].legend(fontsize=7)
    axes[0][1].legend(fontsize=7)
    axes[2][0].set_xlabel("gait cycle [%] (0 = right heel strike)")
    axes[2][1].set_xlabel("time [s]")
    axes[0][0].set_title(f"one cycle: {tab.source} table vs fitted quintic spline")
    axes[0][1].set_title(f"reference: rest, {ref.cycles} cycles of {ref.period} s, rest")
    cite = f"data: {tab.citation} ({tab.licence}); band: {band.citation} ({band.licence})"
    fig.supxlabel(cite, fontsize=6)
    return fig
