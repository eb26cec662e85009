"""The shipped normative gait tables: sagittal hip, knee and ankle angles over one cycle.

51 rows per table, 0..100 % of the cycle in 2 % steps (right heel strike to the next): hip
flexion +, knee flexion +, ankle dorsiflexion + [deg], and standard deviations where the
source gives them. Files and attribution: ``biped_pin/data/gait`` and its ``SOURCE.md``;
:mod:`biped_pin.gait.normative` builds references from them.
"""

from __future__ import annotations

import csv
import functools
import io
import json
from dataclasses import dataclass
from importlib.resources import files
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from biped_pin.errors import TrajectoryError

__all__ = ["STEP_PCT", "GaitTable", "gait_sources", "load_gait_table", "read_only"]

FloatArray = NDArray[np.float64]
STEP_PCT = 2.0
"""Spacing of the table rows [% of the cycle]."""


def _specs() -> dict[str, dict[str, Any]]:
    """Source name -> file, columns, sd_columns, ankle_offset_deg, citation, licence."""
    text = files("biped_pin").joinpath("data", "gait", "sources.json").read_text("utf-8")
    return dict(json.loads(text))


def gait_sources() -> tuple[str, ...]:
    """Names of the shipped gait tables; the first, ``"opensim"``, is the default."""
    return tuple(_specs())


def read_only(a: ArrayLike) -> FloatArray:
    """A read-only float64 copy."""
    out = np.array(a, dtype=float)
    out.flags.writeable = False
    return out


@dataclass(frozen=True, eq=False)
class GaitTable:
    """A normative table: ``cycle_pct`` (51,) [%], angles (51,) [deg], ``*_sd`` [deg] or None.

    ``ankle_offset_deg`` was added to the file's ankle column (Winter: -8 deg to a clinical
    zero, as its notes suggest).
    """

    source: str
    cycle_pct: FloatArray
    hip: FloatArray
    knee: FloatArray
    ankle: FloatArray
    hip_sd: FloatArray | None
    knee_sd: FloatArray | None
    ankle_sd: FloatArray | None
    ankle_offset_deg: float
    citation: str
    licence: str

    @property
    def angles(self) -> FloatArray:
        """(51, 3) hip, knee, ankle [deg]."""
        return np.stack([self.hip, self.knee, self.ankle], axis=1)

    @property
    def closure_gap(self) -> FloatArray:
        """Row 100 % minus row 0 % per joint [deg]."""
        return self.angles[-1] - self.angles[0]


def load_gait_table(source: str = "opensim") -> GaitTable:
    """Read a shipped table (package data) by name; see :func:`gait_sources`.

    The files are read on every call; their parsing is cached by content (the same text and
    spec give the same, immutable :class:`GaitTable`)."""
    specs = _specs()
    if not isinstance(source, str) or source not in specs:
        raise TrajectoryError(f"unknown gait source {source!r}; valid names: {list(specs)}")
    spec = specs[source]
    text = files("biped_pin").joinpath("data", "gait", spec["file"]).read_text("utf-8")
    return _parse_table(source, text, json.dumps(spec, sort_keys=True))


@functools.lru_cache(maxsize=32)
def _parse_table(source: str, text: str, spec_json: str) -> GaitTable:
    spec = json.loads(spec_json)
    rows = list(csv.DictReader(io.StringIO(text)))
    pct = np.array([float(r["gait_cycle_pct"]) for r in rows])
    if not np.array_equal(pct, np.arange(51) * STEP_PCT):
        raise TrajectoryError(f"{spec['file']}: cycle_pct is not 0..100 in 2 % steps")
    off = float(spec["ankle_offset_deg"])
    hip, knee, ankle = (read_only([float(r[c]) for r in rows]) for c in spec["columns"])
    sd: list[FloatArray | None] = [None] * 3
    if spec["sd_columns"]:
        sd = [read_only([float(r[c]) for r in rows]) for c in spec["sd_columns"]]
    cite, lic = str(spec["citation"]), str(spec["licence"])
    return GaitTable(
        source,
        read_only(pct),
        hip,
        knee,
        read_only(ankle + off),
        sd[0],
        sd[1],
        sd[2],
        off,
        cite,
        lic,
    )
