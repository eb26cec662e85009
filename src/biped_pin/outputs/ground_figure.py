"""Ground reaction forces per foot over the gait cycle, with the gait events.

For a run with foot contact (:attr:`biped_pin.sim.result.SimulationResult.environment`): the
vertical force F_z [N] of each foot (top) and the fore-aft force F_y [N] (bottom, world frame:
y forward, the walking direction) against the percentage of the gait cycle (0 % = 100 % at
the right foot's reference heel strike, docs/conventions.md), one curve per steady cycle; the
total vertical force of both feet in black with the body weight W (dashed) and, with
body-weight support, the share left to the feet (1 - s) W (dotted); the right axis in
fractions of body weight. Heel strikes (v) and toe offs (^) detected from F_z
(:meth:`biped_pin.sim.environment_record.EnvironmentRecord.events`, 20 N threshold) are marked.
A run without known cycles is drawn against time. Listed in
:data:`biped_pin.outputs.figures.FIGURES`, drawn for runs with foot contact.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from biped_pin.sim.result import SimulationResult

__all__ = ["has_ground_contact", "plot_ground_forces"]

_FEET = {"right": "tab:blue", "left": "tab:orange"}


def has_ground_contact(result: SimulationResult) -> bool:
    """True for a run whose environment had foot contact (a ground reaction recorded)."""
    settings = getattr(result.info, "environment", None) or {}
    return getattr(result, "environment", None) is not None and bool(settings.get("contact"))


def _windows(result: SimulationResult) -> tuple[list[tuple[float, float]], bool]:
    """The steady cycles [s] inside the record and True, or the whole run and False when
    none is known."""
    t, g = result.t, result.info.gait
    if g is not None:
        cycles = [g.cycle(k) for k in range(g.cycles)]
        inside = [(a, b) for a, b in cycles if a >= t[0] - 1e-9 and b <= t[-1] + 1e-9]
        if inside:
            return inside, True
    return [(float(t[0]), float(t[-1]))], False


def plot_ground_forces(result: SimulationResult) -> Any:
    """F_z and F_y of each foot [N] over the gait cycle, body-weight lines, events (module
    docstring)."""
    from matplotlib.figure import Figure

    from biped_pin.outputs.time_figure import fixed_margins

    rec = result.environment
    assert rec is not None, "plot_ground_forces needs a run with an environment"
    t = result.t
    weight = rec.body_weight
    settings = getattr(result.info, "environment", None) or {}
    support = (settings.get("support") or {}).get("fraction", 0.0)
    windows, cyclic = _windows(result)
    fig = Figure(figsize=(8.5, 6.0))
    ax_z, ax_y = fig.subplots(2, 1, sharex=True)
    events = rec.events(t)
    for k, (a, b) in enumerate(windows):
        inside = (t >= a - 1e-12) & (t <= b + 1e-12)
        x = 100.0 * (t[inside] - a) / (b - a) if cyclic else t[inside]
        for side, colour in _FEET.items():
            fy, fz, _ = rec.foot(side)
            label = f"{side} foot" if k == 0 else None
            ax_z.plot(x, fz[inside], color=colour, lw=1.2, alpha=0.85, label=label)
            ax_y.plot(x, fy[inside], color=colour, lw=1.2, alpha=0.85, label=label)
            ev = events[side]
            for times, marker in ((ev.heel_strikes, "v"), (ev.toe_offs, "^")):
                hit = [s for s in times if a <= s <= b]
                if hit:
                    xs = [100.0 * (s - a) / (b - a) if cyclic else s for s in hit]
                    ax_z.plot(xs, [ev.threshold] * len(xs), marker, color=colour, ms=6)
        total = rec.vertical_total[inside]
        ax_z.plot(x, total, color="k", lw=0.9, label="both feet" if k == 0 else None)
    ax_z.axhline(weight, color="0.4", ls="--", lw=1.0, label=f"body weight {weight:.0f} N")
    if support:
        share = (1.0 - support) * weight
        ax_z.axhline(
            share, color="0.4", ls=":", lw=1.2, label=f"(1 - {support:g}) W = {share:.0f} N"
        )
    per_w = ax_z.secondary_yaxis("right", functions=(lambda f: f / weight, lambda s: s * weight))
    per_w.set_ylabel("[body weight]", fontsize=9)
    ax_z.set_ylabel("vertical F_z [N]", fontsize=9)
    ax_y.set_ylabel("fore-aft F_y [N] (+ forward)", fontsize=9)
    ax_y.axhline(0.0, color="0.5", lw=0.8)
    ax_y.set_xlabel("gait cycle [%] (right heel strike of the reference = 0)" if cyclic
                    else "time [s]")  # fmt: skip
    n = len(windows) if cyclic else 0
    ax_z.set_title(
        f"Ground reaction per foot ({rec.pelvis} pelvis"
        + (f", {n} steady cycle(s)" if n else "")
        + "); v heel strike, ^ toe off (F_z crossing 20 N)",
        fontsize=10,
    )
    for ax in (ax_z, ax_y):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    fixed_margins(fig, left=0.8, right=0.8, bottom=0.55, top=0.35, hspace=0.15)
    return fig
