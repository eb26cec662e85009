"""The right leg's cycle of a gait table: the table closed, waypoint rows, the periodic spline.

The table's 0 % and 100 % rows differ a little (up to 1.8 deg,
:attr:`~biped_pin.gait.tables.GaitTable.closure_gap`): both are replaced by their mean before
fitting (:func:`closed_angles`). Used by :func:`biped_pin.gait.normative.gait_reference` and
:func:`biped_pin.gait.normative.fit_quality`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from biped_pin.errors import TrajectoryError
from biped_pin.gait.spline import QuinticSpline
from biped_pin.gait.tables import STEP_PCT, GaitTable
from biped_pin.model.joint_map import JOINT_KINDS

__all__ = ["JOINTS", "FloatArray", "Waypoints", "closed_angles", "cycle_spline", "waypoint_rows"]

FloatArray = NDArray[np.float64]
Waypoints = float | str | Sequence[float]
"""A step [% of the cycle], ``"events"`` or a list of cycle percentages."""
JOINTS = JOINT_KINDS
"""The joints of a gait table's columns, proximal to distal."""


def closed_angles(table: GaitTable) -> FloatArray:
    """The table's angles [deg] with the 0 % and 100 % rows replaced by their mean."""
    y = table.angles.copy()
    y[0] = y[-1] = 0.5 * (y[0] + y[-1])
    return y


def waypoint_rows(table: GaitTable, waypoints: Waypoints) -> NDArray[np.intp]:
    """Table rows (0..50, 50 last) of the waypoints; raises on a bad choice."""
    n = table.cycle_pct.size - 1
    if isinstance(waypoints, str):
        if waypoints != "events":
            raise TrajectoryError(
                f"waypoints={waypoints!r}; give a step [%], 'events' or a list of cycle percentages"
            )
        idx = {0}
        for y in closed_angles(table)[:-1].T:  # circular local extrema of each curve
            prev, nxt = np.roll(y, 1), np.roll(y, -1)
            idx |= set(np.flatnonzero(((y > prev) & (y >= nxt)) | ((y < prev) & (y <= nxt))))
        fill = []  # and a few more, so that no gap exceeds 12 % (6 rows)
        for a, b in itertools.pairwise([*sorted(int(i) for i in idx), n]):
            parts = math.ceil((b - a) / 6)
            fill += [a + round(k * (b - a) / parts) for k in range(parts)]
        rows = np.array([*sorted(set(fill)), n])
    elif isinstance(waypoints, int | float) and not isinstance(waypoints, bool):
        try:
            step = float(waypoints)
        except OverflowError:  # an integer beyond a float: refused below as not finite
            step = math.inf
        if not (math.isfinite(step) and step > 0 and 100 % step == 0 and step % 2 == 0):
            raise TrajectoryError(
                f"waypoint step {waypoints!r} %: must divide 100 and be a "
                "multiple of the 2 % table spacing (2, 4, 10, 20)"
            )
        rows = np.arange(0, n + 1, int(step / STEP_PCT))
    else:
        try:
            pct = np.array(waypoints, dtype=float).ravel()
        except (TypeError, ValueError, OverflowError) as exc:
            raise TrajectoryError(
                f"waypoints {waypoints!r}: give a step [%], 'events' or a flat list of "
                "cycle percentages (numbers)"
            ) from exc
        if not (
            pct.size
            and np.all(np.isfinite(pct))
            and not np.any(pct % STEP_PCT)
            and pct.min() >= 0
            and pct.max() < 100
            and np.all(np.diff(pct) > 0)
        ):
            raise TrajectoryError(
                f"waypoints {pct.tolist()} %: give increasing table "
                "percentages (multiples of 2) in [0, 100)"
            )
        rows = np.unique(np.concatenate([[0], (pct / STEP_PCT).astype(int), [n]]))
    if rows.size - 1 < 3:
        raise TrajectoryError(
            f"waypoints {waypoints!r} give {rows.size - 1} per cycle; need at least 3"
        )
    return rows


def cycle_spline(table: GaitTable, rows: NDArray[np.intp], period: float) -> QuinticSpline:
    """Periodic spline of the right leg, anatomical [rad], on [0, period] [s]."""
    t = table.cycle_pct[rows] / 100.0 * period
    return QuinticSpline(t, np.deg2rad(closed_angles(table)[rows]), periodic=True)
