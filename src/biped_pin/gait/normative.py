"""Gait references from normative sagittal joint-angle tables (method: ``docs/gait.md``).

The shipped 51-point tables (``biped_pin/data/gait``, attribution in its ``SOURCE.md``) hold
hip flexion +, knee flexion +, ankle dorsiflexion + [deg] over 0..100 % of the cycle (right
heel strike to the next). A periodic minimum-jerk (C4) quintic spline through waypoints of a
table is the right leg; the left leg is the same curve delayed by ``phase_shift`` cycles.
Angles go to model coordinates through the roles: ``q[index] = offset + sign * angle`` [rad].
The table's 0 % and 100 % rows differ a little (up to 1.8 deg, :attr:`GaitTable.closure_gap`):
both are replaced by their mean before fitting; fit quality uses the unmodified rows.

The reference is rest -> transition -> ``cycles`` cycles -> transition -> rest, one
:class:`~biped_pin.gait.trajectory.PiecewiseQuintic`. ``transition="ramp"`` (default) fades the
cycle in and out around the rest pose, ``q = rest + s(u) (cycle(t) - rest)`` with the quintic
smoothstep ``s``, stored as quintic Hermite pieces (exact p, v, a at knots <= 1 % of a cycle
apart); ``transition="quintic"`` is one quintic from rest to the cycle's state at heel strike,
which overshoots a lot (heel-strike accelerations reach 2000 deg/s^2).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from biped_pin.errors import JointMapError, TrajectoryError
from biped_pin.gait.spline import QuinticSpline
from biped_pin.gait.tables import STEP_PCT, GaitTable, gait_sources, load_gait_table, read_only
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


FloatArray = NDArray[np.float64]
Waypoints = float | str | Sequence[float]
_JOINTS = ("hip", "knee", "ankle")
_ROLES = tuple(f"{side}_{j}" for side in ("right", "left") for j in _JOINTS)


def _closed(table: GaitTable) -> FloatArray:
    y = table.angles.copy()
    y[0] = y[-1] = 0.5 * (y[0] + y[-1])
    return y


def _waypoint_rows(table: GaitTable, waypoints: Waypoints) -> NDArray[np.intp]:
    """Table rows (0..50, 50 last) of the waypoints; raises on a bad choice."""
    n = table.cycle_pct.size - 1
    if isinstance(waypoints, str):
        if waypoints != "events":
            raise TrajectoryError(
                f"waypoints={waypoints!r}; give a step [%], 'events' or a list of cycle percentages"
            )
        idx = {0}
        for y in _closed(table)[:-1].T:  # circular local extrema of each curve
            prev, nxt = np.roll(y, 1), np.roll(y, -1)
            idx |= set(np.flatnonzero(((y > prev) & (y >= nxt)) | ((y < prev) & (y <= nxt))))
        fill = []  # and a few more, so that no gap exceeds 12 % (6 rows)
        for a, b in itertools.pairwise([*sorted(int(i) for i in idx), n]):
            parts = math.ceil((b - a) / 6)
            fill += [a + round(k * (b - a) / parts) for k in range(parts)]
        rows = np.array([*sorted(set(fill)), n])
    elif isinstance(waypoints, int | float) and not isinstance(waypoints, bool):
        step = float(waypoints)
        if not (math.isfinite(step) and step > 0 and 100 % step == 0 and step % 2 == 0):
            raise TrajectoryError(
                f"waypoint step {waypoints!r} %: must divide 100 and be a "
                "multiple of the 2 % table spacing (2, 4, 10, 20)"
            )
        rows = np.arange(0, n + 1, int(step / STEP_PCT))
    else:
        try:
            pct = np.array(waypoints, dtype=float).ravel()
        except (TypeError, ValueError) as exc:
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


def _cycle_spline(table: GaitTable, rows: NDArray[np.intp], period: float) -> QuinticSpline:
    """Periodic spline of the right leg, anatomical [rad], on [0, period] [s]."""
    t = table.cycle_pct[rows] / 100.0 * period
    return QuinticSpline(t, np.deg2rad(_closed(table)[rows]), periodic=True)


def _number(value: Any) -> float:
    """``float(value)``, NaN for anything that is not a real number."""
    if isinstance(value, bool):
        return math.nan
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        return math.nan


def _positive(name: str, value: Any) -> float:
    x = _number(value)
    if not (math.isfinite(x) and x > 0.0):
        raise TrajectoryError(f"{name}={value!r}: give a finite value > 0 [s]")
    return x


_TIME_RANGE = (1e-3, 1e4)  # [s] periods and transitions the quintic pieces represent well
MAX_CYCLES = 10_000
"""Most gait cycles of one reference (it is unrolled: memory grows with the cycles)."""


def _duration(name: str, value: Any) -> float:
    x = _positive(name, value)
    lo, hi = _TIME_RANGE
    if not lo <= x <= hi:
        raise TrajectoryError(f"{name}={value!r}: give a value in [{lo:g}, {hi:g}] s")
    return x


@dataclass(frozen=True, eq=False)
class RoleTrajectory:
    """A desired motion of the gait roles: ``ref(t) -> (q, v, a)`` and anatomical angles.

    ``roles`` (with ``role_index``, ``role_sign``, ``role_offset`` [rad]) are the driven
    joints; other joints stay at ``rest_q`` [rad].
    """

    trajectory: PiecewiseQuintic
    joint_names: tuple[str, ...]
    roles: tuple[str, ...]
    role_index: NDArray[np.intp]
    role_sign: FloatArray
    role_offset: FloatArray
    rest_q: FloatArray

    @property
    def t0(self) -> float:
        """Start, at rest [s]."""
        return self.trajectory.t0

    @property
    def t_end(self) -> float:
        """End, at rest again [s]."""
        return self.trajectory.t_end

    @property
    def duration(self) -> float:
        """Whole reference, transitions included [s]."""
        return self.trajectory.duration

    def __call__(self, t: ArrayLike, derivatives: int = 2) -> tuple[FloatArray, ...]:
        """q [rad], v [rad/s], a [rad/s^2], ... at t [s]; shapes ``np.shape(t) + (nq,)``."""
        return self.trajectory(t, derivatives)

    def anatomical(self, t: ArrayLike, derivatives: int = 0) -> tuple[FloatArray, ...]:
        """Anatomical angles of ``roles`` [rad] (then [rad/s], ...) at t [s], as
        :meth:`biped_pin.BipedModel.q_to_anatomical` and ``SimulationResult.anatomical``."""
        out = self.trajectory(t, derivatives)
        off = [self.role_offset] + [np.zeros_like(self.role_offset)] * derivatives
        return tuple(
            (x[..., self.role_index] - o) / self.role_sign + 0.0
            for x, o in zip(out, off, strict=True)
        )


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


def role_table(model: Any) -> tuple[tuple[str, ...], list[tuple[str, int, float, float]]]:
    """Joint names and (role, index, sign, offset) of the gait roles of ``model`` (or a role
    mapping) present, in role order; :class:`JointMapError` for a bad index, sign or offset."""
    roles = getattr(model, "roles", model)
    if not isinstance(roles, Mapping) or not roles:
        raise JointMapError(f"expected a model with .roles or a role mapping, got {model!r}")
    names = tuple(getattr(model, "joint_names", ()))
    nq = len(names) or 1 + max(int(r.index) for r in roles.values())
    out: list[tuple[str, int, float, float]] = []
    for name in (r for r in _ROLES if r in roles):
        r = roles[name]
        idx, sign, off = int(r.index), float(r.sign), float(r.offset)
        if not (
            0 <= idx < nq
            and idx not in [o[1] for o in out]
            and math.isfinite(sign)
            and sign != 0.0
            and math.isfinite(off)
        ):
            raise JointMapError(
                f"role {name!r}: index {idx}, sign {sign}, offset {off}: need "
                f"a unique index in 0..{nq - 1}, sign != 0, finite offset"
            )
        out.append((name, idx, sign, off))
    return names or tuple(str(roles[r].joint) for r in roles), out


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
    period = _duration("period", period)
    ttr = period if transition_time is None else _duration("transition_time", transition_time)
    check_cycles(cycles)
    if not (math.isfinite(_number(phase_shift)) and 0.0 <= phase_shift < 1.0):
        raise TrajectoryError(f"phase_shift={phase_shift!r}: give a fraction in [0, 1)")
    if not math.isfinite(_number(t0)) or transition not in ("ramp", "quintic"):
        raise TrajectoryError(
            f"t0={t0!r}, transition={transition!r}: need a finite start "
            "time [s] and 'ramp' or 'quintic'"
        )
    table = source if isinstance(source, GaitTable) else load_gait_table(source)
    rows = _waypoint_rows(table, waypoints)
    cyc = _cycle_spline(table, rows, period)
    left_cyc = None if left_table is None else _cycle_spline(left_table, rows, period)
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
        j = _JOINTS.index(name.split("_")[1])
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
    joints: tuple[str, ...] = _JOINTS


def fit_quality(
    source: str | GaitReference = "opensim", *, waypoints: Waypoints = 4.0, n_dense: int = 2001
) -> FitQuality:
    """Fit quality of a reference's cycle, or of table ``source`` fitted at ``waypoints``."""
    from scipy.interpolate import CubicSpline

    if isinstance(source, GaitReference):
        table, cyc, wp = source.table, source.cycle, source.waypoint_pct
    else:
        table = load_gait_table(source)
        rows = _waypoint_rows(table, waypoints)
        cyc, wp = _cycle_spline(table, rows, 1.0), table.cycle_pct[rows]
    scale = cyc.duration / 100.0
    err = np.rad2deg(cyc(table.cycle_pct * scale, 0)[0]) - table.angles
    dense = np.linspace(0.0, 100.0, int(n_dense))
    interp = CubicSpline(table.cycle_pct, _closed(table), bc_type="periodic")(dense)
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
