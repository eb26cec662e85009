"""The sizing summary as text: the tables' cells (:func:`summary_cells`), the tables aligned
(:func:`text_table`) and the whole text the CLI prints (:func:`summary_text`); behind
:meth:`biped_pin.outputs.summary.Summary.to_text` and
:meth:`~biped_pin.outputs.summary.Summary.table_cells`."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from biped_pin.errors import ConfigError
from biped_pin.outputs._metric_table import METRICS, SPEC
from biped_pin.outputs.metrics import CONVENTIONS, TRANSITION_METRICS

if TYPE_CHECKING:
    from biped_pin.outputs.summary import Summary

__all__ = ["summary_cells", "summary_text", "text_table"]


def summary_text(s: Summary) -> str:
    """The headline table (steady cycles), the transitions, the conventions."""
    parts = []
    if s.cycles:
        how = (
            "values over that window (one window: sd 0)"
            if s.trial
            else "per cycle, mean +- sd over the cycles (max: the largest cycle)"
        )
        parts.append(f"{s.window_text()}: {how}")
        parts.append(text_table(summary_cells(s, "cycles")))
        parts.append("transitions from rest into the gait and back (not in the table above):")
        parts.append(text_table(summary_cells(s, "transitions")))
    else:
        parts.append("no gait cycles recorded: statistics over the whole run")
        parts.append(text_table(summary_cells(s, "run")))
    if s.motor:
        from biped_pin.outputs.actuator_summary import motor_cells, motor_text

        per = "over the trial window" if s.trial else "per cycle"
        parts.append(
            "actuators (limb tau = tau - J N^2 qdd; motor tau = tau / (N eta), tau eta / N "
            f"when driven back; motor speed N v), {per}:"
        )
        parts.append(text_table(motor_cells(s.motor, "limb")))
        parts.append(text_table(motor_cells(s.motor, "motor")))
        parts.append(motor_text(s.motor))
    parts.append(f"signs: {CONVENTIONS}")
    mass = f", subject {s.mass:g} kg" if s.mass is not None else ""
    parts.append(f"duration {s.duration:.3f} s, status {s.status}{mass}")
    parts += [f"note: {n}" for n in s.notes]
    return "\n".join(parts)


def summary_cells(s: Summary, which: str) -> list[list[str]]:
    """A table of ``s`` as text cells, header row first: ``"cycles"`` (the headline), per
    steady cycle mean +- sd; ``"transitions"``; ``"run"`` (the whole run); ``"motor"`` (the
    actuators, :func:`biped_pin.outputs.actuator_summary.motor_cells`)."""
    cells: dict[str, Callable[[Summary], list[list[str]]]] = {
        "cycles": _cycle_cells,
        "transitions": _transition_cells,
        "run": _run_cells,
        "motor": _motor_cells,
    }
    if which not in cells:
        raise ConfigError(f"table {which!r}: choose one of {list(cells)}")
    return cells[which](s)


def text_table(cells: list[list[str]]) -> str:
    """``cells`` as lines of right-aligned columns, two spaces apart."""
    widths = [max(len(r[i]) for r in cells) for i in range(len(cells[0]))]
    return "\n".join("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in cells)


def _cycle_cells(s: Summary) -> list[list[str]]:
    head = ["joint"]
    for m, label, unit, per_kg, _ in METRICS:
        head.append(f"{label} [{unit}]")
        if m == "peak_torque":
            head.append("max [N m]")
        if per_kg is not None and s.mass is not None and m in ("peak_torque", "peak_power"):
            head.append(f"{label} [{per_kg}]")
    rows = [head]
    for c in s.cycles:
        row = [c.joint]
        for m, _, _, per_kg, fmt in METRICS:
            spread = getattr(c, m)
            row.append(f"{fmt.format(spread.mean)} +- {fmt.format(spread.sd)}")
            if m == "peak_torque":
                row.append(fmt.format(spread.max))
            if per_kg is not None and s.mass is not None and m in ("peak_torque", "peak_power"):
                row.append(f"{spread.mean / s.mass:.3f}")
        rows.append(row)
    return rows


def _motor_cells(s: Summary) -> list[list[str]]:
    from biped_pin.outputs.actuator_summary import motor_cells

    return motor_cells(s.motor)


def _transition_cells(s: Summary) -> list[list[str]]:
    head = ["joint"] + [f"{SPEC[m][1]} [{SPEC[m][2]}]" for m in TRANSITION_METRICS]
    head.append("whole run peak tau [N m]")
    run = {j.joint: j for j in s.joints}
    rows = [head]
    for t in s.transitions:
        row = [t.joint] + [SPEC[m][4].format(getattr(t, m)) for m in TRANSITION_METRICS]
        rows.append([*row, f"{run[t.joint].peak_torque:.2f}"])
    return rows


def _run_cells(s: Summary) -> list[list[str]]:
    head = ["joint"] + [f"{label} [{unit}]" for _, label, unit, _, _ in METRICS] + ["sat"]
    rows = [head]
    for j in s.joints:
        vals = [fmt.format(getattr(j, m)) for m, *_, fmt in METRICS]
        rows.append([j.joint, *vals, str(j.saturated_samples)])
    return rows
