"""The metric table of the sizing summary: each metric's name, label, units and format."""

from __future__ import annotations

__all__ = ["METRICS", "SPEC", "STATS"]

# name, short label, unit, unit per kg of subject mass (None: not scaled), format
METRICS: tuple[tuple[str, str, str, str | None, str], ...] = (
    ("rms_error_deg", "RMS err", "deg", None, "{:.3f}"),
    ("peak_error_deg", "peak err", "deg", None, "{:.3f}"),
    ("peak_torque", "peak tau", "N m", "N m/kg", "{:.2f}"),
    ("rms_torque", "RMS tau", "N m", "N m/kg", "{:.2f}"),
    ("peak_velocity", "peak vel", "rad/s", None, "{:.2f}"),
    ("peak_power", "peak P", "W", "W/kg", "{:.2f}"),
    ("net_work", "net W", "J", "J/kg", "{:.2f}"),
    ("positive_work", "pos W", "J", "J/kg", "{:.2f}"),
)
SPEC = {m[0]: m for m in METRICS}
"""The :data:`METRICS` row of each metric, by name."""
STATS = ("mean", "sd", "max")
"""The statistics over the cycles of the tables and of a sweep's row."""
