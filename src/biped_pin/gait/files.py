"""A user's gait (a patient's pathological gait, a lab's own trial) from a file of joint angles.

Formats (``docs/gait.md``, section 7): a CSV with the documented header
(:mod:`biped_pin.io.csv_table`; first column ``time`` [s] or ``percent`` [% of the gait
cycle]) or an OpenSim ``.mot``/``.sto``. Columns, per role: ``<role>_angle`` in the project's
anatomical convention (hip flexion +, knee flexion +, ankle dorsiflexion +) or OpenSim's
coordinate (``hip_flexion_r``, ``knee_angle_r`` negative in flexion, ``ankle_angle_r``:
:mod:`biped_pin.io.coordinates`). The file must state its unit (``inDegrees`` /
``# in_degrees``).

Two modes (:data:`biped_pin.choices.GAIT_FILE_MODES`):

- ``"cycle"``: one gait cycle (right heel strike to the next), from a ``percent`` file
  (0 to 100), a time file spanning exactly one cycle, or a whole trial cut at the right heel
  strikes ``heel_strikes`` [s] (argument, or a ``heel_strikes`` header line): each cycle is
  resampled onto the shipped tables' grid (0, 2, ..., 100 %) by the not-a-knot cubic spline
  through the samples, the cycles are averaged (their sd kept) and the result goes through the
  same periodic quintic fit as a shipped table
  (:func:`biped_pin.gait.normative.gait_reference`). The left leg's columns, when given, keep
  their measured phase; otherwise the left leg is the right one delayed by ``phase_shift``.
- ``"trial"``: the samples are followed in time (:func:`trial_reference`).
"""

from __future__ import annotations

import hashlib
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray

from biped_pin.choices import GAIT_FILE_MODES, check_choice
from biped_pin.errors import DataFileError
from biped_pin.gait.tables import STEP_PCT, GaitTable, read_only
from biped_pin.io.coordinates import opensim_coordinate
from biped_pin.io.csv_table import read_csv_table
from biped_pin.io.storage import StorageTable, read_storage
from biped_pin.model.joint_map import JOINT_KINDS, SIDES

__all__ = [
    "CLOSURE_LIMIT_DEG",
    "MAX_GAP_PCT",
    "GaitFile",
    "read_gait_file",
]

FloatArray = NDArray[np.float64]
_GRID = np.arange(51) * STEP_PCT

MAX_GAP_PCT = 5.0
"""Largest gap between samples of a cycle [% of the cycle]: the 2 % grid of the fit is
interpolated from the samples, so a coarser cycle (fewer than 21 samples) is refused."""
CLOSURE_LIMIT_DEG = 5.0
"""Largest |end - start| of a cycle's angle [deg] (a heel strike to the next is close to
periodic: the shipped tables' gaps are at most 1.8 deg); more means the span is not one cycle."""
_RADIAN_LIMIT = math.pi
"""|angle| above which numbers declared radians are degrees (no joint turns half a circle)."""
_DEGREE_RANGE = math.pi
"""A declared-degrees file whose every angle column spans less than this [deg] is radians."""


@dataclass(frozen=True, eq=False)
class GaitFile:
    """A gait file read and checked, in the project's anatomical convention.

    ``samples``: the file's first column ([%] in a ``percent`` file, else [s]); ``angles``:
    anatomical angle [rad] by role at the samples; ``columns``: the file's column of each role.
    Cycle mode: ``right`` / ``left`` the mean cycle on the 0..100 % grid [deg] (a
    :class:`GaitTable`, between-cycle sd when averaged; ``left`` None without left columns),
    ``cycle_bounds`` the (start, end) of each cycle in the file's units. ``period_file`` [s]:
    the mean measured cycle (trial mode: the span), None for a ``percent`` file. The angles
    are joint angles (OpenSim's hip angle is the thigh's relative to the pelvis): the
    biped's base, the pelvis, is fixed, so pelvis columns are ``unused``.
    """

    source: str
    sha256: str
    mode: str
    index_name: str
    in_degrees: bool
    columns: Mapping[str, str]
    samples: FloatArray
    angles: Mapping[str, FloatArray]
    right: GaitTable | None
    left: GaitTable | None
    cycle_bounds: tuple[tuple[float, float], ...]
    period_file: float | None
    unused: tuple[str, ...] = ()
    """The file's columns not read (pelvis motion, other coordinates)."""

    def measured_period(self) -> float:
        """``period_file`` [s]; :class:`DataFileError` for a ``percent`` file (no time)."""
        if self.period_file is None:
            raise DataFileError(
                f"{self.source!r} is in % of the cycle: it has no period of its own; give the "
                "period in s"
            )
        return self.period_file

    @property
    def roles(self) -> tuple[str, ...]:
        """Roles the file gives, in role order."""
        return tuple(self.angles)

    def cycle_samples(self) -> tuple[FloatArray, dict[str, FloatArray]]:
        """Cycle mode: every sample inside a cycle as (% of its cycle, angle [rad] by role)."""
        pct: list[FloatArray] = []
        angles: dict[str, list[FloatArray]] = {r: [] for r in self.angles}
        for a, b in self.cycle_bounds:
            inside = (self.samples >= a - 1e-9 * (b - a)) & (self.samples <= b + 1e-9 * (b - a))
            pct.append(100.0 * (self.samples[inside] - a) / (b - a))
            for r, x in self.angles.items():
                angles[r].append(x[inside])
        return np.concatenate(pct), {r: np.concatenate(v) for r, v in angles.items()}


def _read(path: Path) -> StorageTable:
    if not path.is_file():
        raise DataFileError(f"gait file {str(path)!r} does not exist; check the path")
    suffix = path.suffix.lower()
    if suffix == ".csv":
        return read_csv_table(path, index_names=("time", "percent"))
    if suffix in (".mot", ".sto"):
        return read_storage(path)
    raise DataFileError(
        f"gait file {str(path)!r}: unknown suffix {path.suffix!r}; give a .csv (documented "
        "header, docs/gait.md) or an OpenSim .mot/.sto"
    )


def _columns(table: StorageTable) -> dict[str, tuple[str, float]]:
    """Role -> (column, sign): anatomical = sign * column."""
    found: dict[str, tuple[str, float]] = {}
    for side in SIDES:
        for joint in JOINT_KINDS:
            role = f"{side}_{joint}"
            osim, sign = opensim_coordinate(role)
            names = [n for n in (f"{role}_angle", osim) if table.has(n)]
            if len(names) == 2:
                raise DataFileError(
                    f"{table.source!r} has both {names[0]!r} and {names[1]!r} for the "
                    f"{role.replace('_', ' ')}; keep one"
                )
            if names:
                found[role] = (names[0], 1.0 if names[0].endswith("_angle") else sign)
    for side in SIDES:
        have = [j for j in JOINT_KINDS if f"{side}_{j}" in found]
        if (side == "right" or have) and len(have) < 3:
            missing = [
                f"{side}_{j}_angle (or {opensim_coordinate(f'{side}_{j}')[0]})"
                for j in JOINT_KINDS
                if j not in have
            ]
            why = "the right leg is the reference leg" if side == "right" else "all or none"
            raise DataFileError(
                f"{table.source!r} lacks the {side} leg's column(s) {missing} ({why}); its "
                f"columns are {list(table.columns)}"
            )
    return found


def _check_units(table: StorageTable, cols: Mapping[str, tuple[str, float]]) -> None:
    src = table.source
    if not table.units_stated:
        csv = src.lower().endswith(".csv")
        line = "# in_degrees = yes|no" if csv else "inDegrees=yes|no"
        raise DataFileError(
            f"{src!r} does not say whether its angles are degrees or radians; add the header "
            f"line '{line}'"
        )
    raw = {r: table.column(c) for r, (c, _) in cols.items()}
    if not table.in_degrees:
        peak = {r: float(np.abs(x).max()) for r, x in raw.items()}
        big = {r: v for r, v in peak.items() if v > _RADIAN_LIMIT}
        if big:
            role, value = max(big.items(), key=lambda kv: kv[1])
            raise DataFileError(
                f"{src!r} says radians but {cols[role][0]!r} reaches {value:.4g} (more than pi): "
                "the numbers look like degrees; fix the unit line of the header"
            )
    elif all(float(np.ptp(x)) < _DEGREE_RANGE for x in raw.values()):
        raise DataFileError(
            f"{src!r} says degrees but every angle column spans less than "
            f"{_DEGREE_RANGE:.3g} deg over the file: the numbers look like radians; fix the "
            "unit line of the header"
        )


def _heel_strikes(table: StorageTable, given: Sequence[float] | None) -> list[float] | None:
    if given is not None:
        return [float(x) for x in given]
    text = table.header.get("heel_strikes")
    if text is None:
        return None
    try:
        return [float(x) for x in text.replace(";", ",").split(",") if x.strip()]
    except ValueError as exc:
        raise DataFileError(
            f"{table.source!r}: heel_strikes = {text!r}; write times [s] separated by commas"
        ) from exc


def _cycle_bounds(table: StorageTable, strikes: list[float] | None) -> list[tuple[float, float]]:
    x, src = table.time, table.source
    if table.index_name == "percent":
        if strikes is not None:
            raise DataFileError(f"{src!r} is in % of the cycle: heel_strikes [s] do not apply")
        if abs(x[0]) > 1e-9 or abs(x[-1] - 100.0) > 1e-9:
            raise DataFileError(
                f"{src!r}: percent runs from {x[0]:g} to {x[-1]:g}; a cycle file runs from 0 "
                "(right heel strike) to 100 (the next)"
            )
        return [(0.0, 100.0)]
    if strikes is None:
        return [(float(x[0]), float(x[-1]))]
    hs = np.array(strikes, float)
    tol = 1e-9 * max(1.0, float(abs(x[-1])))
    if hs.size < 2 or not np.all(np.isfinite(hs)) or np.any(np.diff(hs) <= 0):
        raise DataFileError(
            f"{src!r}: heel_strikes {strikes}: give at least 2 increasing times [s] (right "
            "heel strikes; each pair bounds a cycle)"
        )
    if hs[0] < x[0] - tol or hs[-1] > x[-1] + tol:
        raise DataFileError(
            f"{src!r}: heel_strikes {strikes} reach outside the file's {x[0]:g}..{x[-1]:g} s"
        )
    return [(float(a), float(b)) for a, b in itertools.pairwise(hs)]


def _check_gaps(table: StorageTable, bounds: list[tuple[float, float]]) -> None:
    x = table.time
    for k, (a, b) in enumerate(bounds):
        inside = x[(x >= a - 1e-9 * (b - a)) & (x <= b + 1e-9 * (b - a))]
        pct = np.concatenate([[0.0], 100.0 * (inside - a) / (b - a), [100.0]])
        gap = float(np.diff(pct).max())
        if gap > MAX_GAP_PCT:
            raise DataFileError(
                f"{table.source!r}: cycle {k + 1} ({a:g}..{b:g}) has {inside.size} samples, a "
                f"gap of {gap:.3g} % of the cycle; need samples at most {MAX_GAP_PCT:g} % apart "
                "(21 or more per cycle)"
            )


def _table(name: str, cycles: FloatArray, source: str) -> GaitTable:
    """GaitTable from (n_cycles, 51, 3) [deg]; sd over cycles when more than one."""
    mean = cycles.mean(axis=0)
    sd = cycles.std(axis=0, ddof=1) if cycles.shape[0] > 1 else None
    return GaitTable(
        source=name,
        cycle_pct=read_only(_GRID),
        hip=read_only(mean[:, 0]),
        knee=read_only(mean[:, 1]),
        ankle=read_only(mean[:, 2]),
        hip_sd=None if sd is None else read_only(sd[:, 0]),
        knee_sd=None if sd is None else read_only(sd[:, 1]),
        ankle_sd=None if sd is None else read_only(sd[:, 2]),
        ankle_offset_deg=0.0,
        citation=f"user gait file {source}",
        licence="as the file's owner states",
    )


def read_gait_file(
    path: str | Path, *, mode: str = "cycle", heel_strikes: Sequence[float] | None = None
) -> GaitFile:
    """Read and check a gait file (module docstring); :class:`DataFileError` naming the
    problem (missing columns, unit not stated or implausible, non-monotonic time, NaN, too few
    samples, a span that is not one cycle)."""
    from scipy.interpolate import CubicSpline

    check_choice("gait file mode", mode, GAIT_FILE_MODES)
    path = Path(path)
    table = _read(path)
    src = table.source
    cols = _columns(table)
    _check_units(table, cols)
    angles = {r: sign * table.radians(c) for r, (c, sign) in cols.items()}
    strikes = _heel_strikes(table, heel_strikes)
    right = left = None
    bounds: list[tuple[float, float]] = []
    x = table.time
    if mode == "trial":
        if table.index_name != "time" or strikes is not None:
            raise DataFileError(
                f"{src!r}: a time-based trial needs a 'time' column [s] and no heel_strikes "
                "(those cut a trial into cycles: mode 'cycle')"
            )
        if len(cols) < 6:
            raise DataFileError(f"{src!r}: a time-based trial needs both legs' columns")
        if x.size < 4:
            raise DataFileError(f"{src!r} holds {x.size} samples; a trial needs at least 4")
        period: float | None = float(x[-1] - x[0])
    else:
        bounds = _cycle_bounds(table, strikes)
        _check_gaps(table, bounds)
        deg = {r: np.degrees(a) for r, a in angles.items()}
        spline = {r: CubicSpline(x, d) for r, d in deg.items()}  # not-a-knot
        cyc = {
            r: np.stack([s(a + _GRID / 100.0 * (b - a)) for a, b in bounds])
            for r, s in spline.items()
        }
        for r, c in cyc.items():
            gap = np.abs(c[:, -1] - c[:, 0])
            if gap.max() > CLOSURE_LIMIT_DEG:
                k = int(gap.argmax())
                a, b = bounds[k]
                raise DataFileError(
                    f"{src!r}: {cols[r][0]!r} ends cycle {k + 1} ({a:g}..{b:g}) "
                    f"{gap[k]:.3g} deg away from where it began (more than "
                    f"{CLOSURE_LIMIT_DEG:g}): not one gait cycle; give the right heel strikes "
                    "(heel_strikes) to cut it into cycles, or follow it in time (mode 'trial')"
                )
        name = path.stem
        for side in SIDES:
            if f"{side}_hip" in cyc:
                stack = np.stack([cyc[f"{side}_{j}"] for j in JOINT_KINDS], axis=-1)
                if side == "right":
                    right = _table(name, stack, src)
                else:
                    left = _table(f"{name} (left)", stack, src)
        period = None if table.index_name == "percent" else float(
            np.mean([b - a for a, b in bounds]))  # fmt: skip
    return GaitFile(
        source=src,
        sha256=hashlib.sha256(path.read_bytes()).hexdigest(),
        mode=mode,
        index_name=table.index_name,
        in_degrees=table.in_degrees,
        columns=MappingProxyType({r: c for r, (c, _) in cols.items()}),
        samples=read_only(x),
        angles=MappingProxyType({r: read_only(a) for r, a in angles.items()}),
        right=right,
        left=left,
        cycle_bounds=tuple(bounds),
        period_file=period,
        unused=tuple(c for c in table.columns if c not in {n for n, _ in cols.values()}),
    )
