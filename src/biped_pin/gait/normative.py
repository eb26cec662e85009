"""Gait references from normative sagittal joint-angle tables (method: ``docs/gait.md``).

The shipped 51-point tables (``biped_pin/data/gait``, attribution in its ``SOURCE.md``) hold
hip flexion +, knee flexion +, ankle dorsiflexion + [deg] over 0..100 % of the cycle (right
heel strike to the next). A periodic minimum-jerk (C4) quintic spline through waypoints of a
table is the right leg; the left leg is the same curve delayed by ``phase_shift`` cycles.
Angles go to model coordinates through the roles: ``q[index] = offset + sign * angle`` [rad].
The table's 0 % and 100 % rows differ a little (up to 1.8 deg, :attr:`GaitTable.closure_gap`):
both are replaced by their mean before fitting (:mod:`biped_pin.gait._cycle`); fit quality uses
the unmodified rows. The gait roles and :class:`RoleTrajectory` are
:mod:`biped_pin.gait.roles` (re-exported here).

The reference is rest -> transition -> ``cycles`` cycles -> transition -> rest, one
:class:`~biped_pin.gait.trajectory.PiecewiseQuintic`. ``transition="ramp"`` (default) fades the
cycle in and out around the rest pose, ``q = rest + s(u) (cycle(t) - rest)`` with the quintic
smoothstep ``s``, stored as quintic Hermite pieces (exact p, v, a at knots <= 1 % of a cycle
apart); ``transition="quintic"`` is one quintic from rest to the cycle's state at heel strike,
which overshoots a lot (heel-strike accelerations reach 2000 deg/s^2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from biped_pin.errors import TrajectoryError
from biped_pin.gait._cycle import (
    JOINTS,
    FloatArray,
    Waypoints,
    closed_angles,
    cycle_spline,
    waypoint_rows,
)
from biped_pin.gait._times import duration, number
from biped_pin.gait.roles import RoleTrajectory, role_table
from biped_pin.gait.spline import QuinticSpline
from biped_pin.gait.tables import GaitTable, gait_sources, load_gait_table, read_only
from biped_pin.gait.trajectory import PiecewiseQuintic, QuinticSegment, concatenate

__all__ = [
    "FitQuality",
    "GaitReference",
    "GaitTable",
    "RoleTrajectory",
    "check_cycles",
    "fit_quality",
    "gait_reference",
    "gait_sources",
    "load_gait_table",
    "role_table",
]

MAX_CYCLES = 10_000
"""Most gait cycles of one reference (it is unrolled: memory grows with the cycles)."""


@dataclass(frozen=True, eq=False)
class GaitReference(RoleTrajectory):
    """Rest, transition, ``cycles`` cycles, transition, rest: ``ref(t) -> (q, v, a)``.

    ``cycle``: the right leg's anatomical spline [rad] on [0, period] [s] (``left_cycle``:
    the left's when the data give it, on the same clock; None: the right one delayed by
    ``phase_shift`` cycles). Right heel strikes at ``cycle_start + k * period`` [s].
    """

    cycle: QuinticSpline
    table: GaitTable
    waypoint_pct: FloatArray
    period: float
    phase_shift: float
    cycles: int
    transition_time: float
    left_cycle: QuinticSpline | None = None
    source_file: Any = None
    """The :class:`biped_pin.gait.files.GaitFile` the cycle came from (None: a shipped table)."""

    @property
    def cycle_start(self) -> float:
        """First right heel strike [s]."""
        return self.t0 + self.transition_time

    @property
    def cycle_end(self) -> float:
        """End of the last cycle [s]."""
        return self.cycle_start + self.cycles * self.period


def _ramp(
    cycle: PiecewiseQuintic, rest: FloatArray, ta: float, tb: float, rising: bool
) -> PiecewiseQuintic:
    """rest + s (cycle - rest) on [ta, tb], s: quintic smoothstep 0 -> 1 (or 1 -> 0)."""
    n = math.ceil(100.0 * (tb - ta) / cycle.duration)
    t = np.linspace(ta, tb, n + 1)
    T = tb - ta
    u = (t - ta) / T
    s = np.stack(
        [
            10 * u**3 - 15 * u**4 + 6 * u**5,
            30 * u**2 * (1 - u) ** 2 / T,
            60 * u * (1 - u) * (1 - 2 * u) / T**2,
        ]
    )[:, :, None]
    if not rising:
        s = np.array([1.0, 0.0, 0.0])[:, None, None] - s
    c = cycle(t)
    d = c[0] - rest
    p, v = rest + s[0] * d, s[1] * d + s[0] * c[1]
    a = s[2] * d + 2 * s[1] * c[1] + s[0] * c[2]
    return QuinticSpline(t, p, v, a, mode="matlab").to_piecewise()


def check_cycles(cycles: Any) -> int:
    """``cycles`` if an integer in [1, MAX_CYCLES], else :class:`TrajectoryError` (checked
    before anything is built: a 10 000-cycle gait is refused at once)."""
    if type(cycles) is not int or not 1 <= cycles <= MAX_CYCLES:
        raise TrajectoryError(
            f"cycles={cycles!r}: give an integer in [1, {MAX_CYCLES}] (split longer runs)"
        )
    return cycles


def gait_reference(
    model: Any,
    *,
    source: str | GaitTable = "opensim",
    left_table: GaitTable | None = None,
    period: float = 1.1,
    waypoints: Waypoints = 4.0,
    cycles: int = 3,
    phase_shift: float = 0.5,
    rest_pose: ArrayLike | None = None,
    transition_time: float | None = None,
    transition: Literal["ramp", "quintic"] = "ramp",
    t0: float = 0.0,
) -> GaitReference:
    """Gait reference for ``model`` (with ``.joint_names`` and ``.roles``) or a role mapping.

    ``source``: a shipped table's name or a :class:`GaitTable` (a user's cycle,
    :mod:`biped_pin.gait.files`); ``left_table``: the left leg's own cycle on the same clock
    (then ``phase_shift`` is not used), fitted at the same waypoints.
    ``period`` [s] of a cycle. ``waypoints``: a step [% of the cycle] (dividing 100, a multiple
    of 2), ``"events"`` (heel strike and every curve's extrema, plus fill-ins so that gaps are
    <= 12 %) or a list of percentages (0 % is added). ``rest_pose``: q (nq,) [rad] at both
    ends; default the anatomical zero pose (q = offset; other joints 0). ``transition_time``
    [s] of each transition (default one period), ``transition`` its kind (module docstring),
    ``t0`` [s] the start time.
    """
    period = duration("period", period)
    ttr = period if transition_time is None else duration("transition_time", transition_time)
    check_cycles(cycles)
    if not (math.isfinite(number(phase_shift)) and 0.0 <= phase_shift < 1.0):
        raise TrajectoryError(f"phase_shift={phase_shift!r}: give a fraction in [0, 1)")
    if not math.isfinite(number(t0)) or transition not in ("ramp", "quintic"):
        raise TrajectoryError(
            f"t0={t0!r}, transition={transition!r}: need a finite start "
            "time [s] and 'ramp' or 'quintic'"
        )
    table = source if isinstance(source, GaitTable) else load_gait_table(source)
    rows = waypoint_rows(table, waypoints)
    cyc = cycle_spline(table, rows, period)
    left_cyc = None if left_table is None else cycle_spline(left_table, rows, period)
    names, roles = role_table(model)
    nq = len(names)
    rest = np.zeros(nq)
    for _, idx, _, off in roles:
        rest[idx] = off
    if rest_pose is not None:
        rest = np.array(rest_pose, dtype=float).reshape(-1)
        if rest.shape != (nq,) or not np.all(np.isfinite(rest)):
            raise TrajectoryError(f"rest_pose {rest.tolist()}: give {nq} finite angles [rad]")
    # Model cycle with the knots of both legs: the same quintic pieces, hence exact.
    shift = 0.0 if left_cyc is not None else phase_shift * period
    knots = np.sort(np.concatenate([cyc.times[:-1], np.mod(cyc.times[:-1] + shift, period)]))
    # of knots closer than 1e-6 periods keep the first (the cycle starts at 0 and lasts a
    # period): a quintic piece of 1e-8 periods (phase_shift = 1e-8) has coefficients so large
    # that its joins lose C2 to rounding; dropping it moves the leg by ~1e-14 rad (test_gait)
    knots = knots[knots < period * (1.0 - 1e-6)]  # one a hair below the period is the next 0
    knots = np.append(knots[np.diff(knots, prepend=-np.inf) > 1e-6 * period], period)
    state = np.zeros((3, knots.size, nq))
    state[0] = rest
    for name, idx, sign, off in roles:
        left = name.startswith("left")
        if left and left_cyc is not None:
            leg = left_cyc(knots)
        else:
            leg = cyc(knots - (shift if left else 0.0))
        j = JOINTS.index(name.split("_")[1])
        for d in range(3):
            state[d, :, idx] = (off if d == 0 else 0.0) + sign * leg[d][:, j]
    c0 = float(t0) + ttr
    c1 = c0 + cycles * period
    model_cycle = QuinticSpline(
        knots + c0, state[0], state[1], state[2], periodic=True, mode="matlab"
    ).to_piecewise()
    z = np.zeros(nq)
    e = state[:, 0]
    start: Any = _ramp(model_cycle, rest, c0 - ttr, c0, True)
    stop: Any = _ramp(model_cycle, rest, c1, c1 + ttr, False)
    if transition == "quintic":
        start = QuinticSegment(c0 - ttr, c0, rest, z, z, e[0], e[1], e[2])
        stop = QuinticSegment(c1, c1 + ttr, e[0], e[1], e[2], rest, z, z)
    traj = concatenate([start, model_cycle.repeated(cycles), stop], atol=1e-8)
    index = np.array([r[1] for r in roles], dtype=np.intp)
    index.flags.writeable = False
    ro = read_only
    return GaitReference(
        trajectory=traj, joint_names=names, roles=tuple(r[0] for r in roles), role_index=index,
        role_sign=ro([r[2] for r in roles]), role_offset=ro([r[3] for r in roles]),
        rest_q=ro(rest), cycle=cyc, table=table, waypoint_pct=ro(table.cycle_pct[rows]),
        period=period, phase_shift=float(phase_shift), cycles=cycles, transition_time=ttr,
        left_cycle=left_cyc,
    )  # fmt: skip


@dataclass(frozen=True)
class FitQuality:
    """Fitted cycle minus table, per joint (``joints``: hip, knee, ankle) [deg].

    ``rms_deg``/``max_deg``/``max_at_pct`` [%]: at the 51 unmodified table rows (the 0 % and
    100 % rows include half the closure gap). ``rms_dense_deg``/``max_dense_deg``: at
    ``n_dense`` points against the periodic cubic spline through the closed table.
    """

    source: str
    waypoint_pct: tuple[float, ...]
    rms_deg: tuple[float, ...]
    max_deg: tuple[float, ...]
    max_at_pct: tuple[float, ...]
    rms_dense_deg: tuple[float, ...]
    max_dense_deg: tuple[float, ...]
    closure_gap_deg: tuple[float, ...]
    joints: tuple[str, ...] = JOINTS


def fit_quality(
    source: str | GaitReference = "opensim", *, waypoints: Waypoints = 4.0, n_dense: int = 2001
) -> FitQuality:
    """Fit quality of a reference's cycle, or of table ``source`` fitted at ``waypoints``."""
    from scipy.interpolate import CubicSpline

    if isinstance(source, GaitReference):
        table, cyc, wp = source.table, source.cycle, source.waypoint_pct
    else:
        table = load_gait_table(source)
        rows = waypoint_rows(table, waypoints)
        cyc, wp = cycle_spline(table, rows, 1.0), table.cycle_pct[rows]
    scale = cyc.duration / 100.0
    err = np.rad2deg(cyc(table.cycle_pct * scale, 0)[0]) - table.angles
    dense = np.linspace(0.0, 100.0, int(n_dense))
    interp = CubicSpline(table.cycle_pct, closed_angles(table), bc_type="periodic")(dense)
    errd = np.rad2deg(cyc(dense * scale, 0)[0]) - interp

    def tup(x: FloatArray) -> tuple[float, ...]:
        return tuple(float(v) for v in x)

    return FitQuality(
        table.source,
        tup(wp),
        tup(np.sqrt(np.mean(err**2, axis=0))),
        tup(np.abs(err).max(0)),
        tup(table.cycle_pct[np.abs(err).argmax(0)]),
        tup(np.sqrt(np.mean(errd**2, axis=0))),
        tup(np.abs(errd).max(0)),
        tup(table.closure_gap),
    )
