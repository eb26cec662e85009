"""The actuators' operating points on the motor's torque-speed plane, the envelope drawn.

One panel per joint with a recorded actuator (right leg on top, left below; hip, knee,
ankle): every recorded sample as a point (motor speed N v [rad/s], motor torque [N m],
:meth:`biped_pin.model.actuator.Actuator.motor_side`), the steady gait cycles in the joint's colour,
the transitions from rest and back in grey, the samples outside the envelope in black; the
envelope |tau_m| <= torque_limit, |N v| <= speed_limit dashed (the axis' edges where a limit
is not given). The quadrants say who drives: tau_m N v > 0 (I, III) the motor drives the limb,
< 0 (II, IV) the limb drives the motor back (braking). Listed in
:data:`biped_pin.outputs.figures.FIGURES`, drawn for results with an actuator.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from biped_pin.model.actuator import Actuator
from biped_pin.model.joint_map import JOINT_KINDS, SIDES

if TYPE_CHECKING:
    from biped_pin.sim.result import SimulationResult

__all__ = ["has_actuator", "plot_operating_points"]

_COLOURS = {"hip": "tab:blue", "knee": "tab:green", "ankle": "tab:red"}


def has_actuator(result: SimulationResult) -> bool:
    """True when the result records an actuator on one of its roles."""
    table = getattr(result.info, "actuator", None) or {}
    return any(role in result.info.roles for role in table)


def plot_operating_points(result: SimulationResult) -> Any:
    """Motor torque [N m] against motor speed [rad/s] per joint with an actuator, the
    envelope of its limits dashed, samples outside it black (module docstring)."""
    from matplotlib.figure import Figure

    from biped_pin.outputs.time_figure import fixed_margins

    table = getattr(result.info, "actuator", None) or {}
    kinds = [k for k in JOINT_KINDS if any(f"{s}_{k}" in table for s in SIDES)]
    fig = Figure(figsize=(3.4 * max(len(kinds), 1), 6.2))
    axes = np.atleast_2d(fig.subplots(2, max(len(kinds), 1), squeeze=False))
    t = result.t
    g = result.info.gait
    steady = (t >= g.cycle_start) & (t <= g.cycle_end) if g is not None else np.ones(len(t), bool)
    for r, side in enumerate(SIDES):
        for c, kind in enumerate(kinds):
            ax = axes[r, c]
            role = f"{side}_{kind}"
            if role not in table or role not in result.info.roles:
                ax.set_axis_off()
                continue
            act = Actuator.from_dict(table[role])
            j = int(result.info.roles[role]["index"])
            m = act.motor_side(result.tau[:, j], result.v[:, j], result.a[:, j])
            out = np.zeros(len(t), bool)
            for frac in (m.torque_fraction, m.speed_fraction):
                if frac is not None:
                    out |= frac > 1.0
            x, y = m.motor_speed, m.motor_torque
            style: dict[str, Any] = dict(ls="none", marker=".", ms=1.5, rasterized=True)
            ax.plot(x[~steady & ~out], y[~steady & ~out], color="0.65", **style)
            ax.plot(x[steady & ~out], y[steady & ~out], color=_COLOURS[kind], **style)
            ax.plot(x[out], y[out], color="k", **style)
            _envelope(ax, act, x, y)
            ax.axhline(0.0, color="0.5", lw=0.6)
            ax.axvline(0.0, color="0.5", lw=0.6)
            ax.grid(True, alpha=0.3)
            n_out = int(out.sum())
            ax.set_title(
                f"{role}: N = {act.gear_ratio:g}"
                + (f", {n_out} samples outside (run)" if n_out else ""),
                fontsize=9,
            )
            if c == 0:
                ax.set_ylabel("motor torque [N m]", fontsize=9)
            if r == 1:
                ax.set_xlabel("motor speed N v [rad/s]", fontsize=9)
    fig.suptitle(
        "Actuator operating points (colour: steady cycles, grey: transitions, black: outside "
        "the envelope, dashed: limits)",
        fontsize=9,
    )
    fixed_margins(fig, left=0.75, right=0.2, bottom=0.5, top=0.55, hspace=0.45, wspace=0.55)
    return fig


def _envelope(ax: Any, act: Actuator, x: np.ndarray, y: np.ndarray) -> None:
    """The rectangle of the limits, dashed; axes wide enough to show it and every point."""
    tl, sl = act.torque_limit, act.speed_limit
    xm = max(float(np.max(np.abs(x), initial=0.0)), sl or 0.0) * 1.08 or 1.0
    ym = max(float(np.max(np.abs(y), initial=0.0)), tl or 0.0) * 1.08 or 1.0
    ax.set_xlim(-xm, xm)
    ax.set_ylim(-ym, ym)
    if tl is None and sl is None:
        return
    bx = sl if sl is not None else xm
    by = tl if tl is not None else ym
    ax.plot([-bx, bx, bx, -bx, -bx], [-by, -by, by, by, -by], "--", color="k", lw=1.0)
