"""A gait trial in the biped's frames: pelvis motion, anatomical angles, ground loads per foot.

Readers convert explicitly from the files' conventions:

- **OpenSim** (``.mot``/``.sto`` from inverse kinematics, force-plate ``.mot``, ExternalLoads
  ``.xml``): ground x forward, y up, z to the right; the biped's ground frame is x right,
  y forward, z up, so (x, y, z)_biped = (z, x, y)_OpenSim (a proper rotation: moments map the
  same way). Angles in degrees when ``inDegrees=yes``. ``hip_flexion_<s>`` is hip flexion,
  ``knee_angle_<s>`` is **minus** knee flexion, ``ankle_angle_<s>`` is dorsiflexion (all
  about OpenSim's z = the biped's x). ``pelvis_tilt`` turns about the same axis.
- **Pelvis to mid-hip:** OpenSim's pelvis origin is not the hip joint centre. The mid-hip
  point (the biped's base) is ``pelvis + R(tilt) (-0.0707, -0.0661)`` m in OpenSim's (x, y):
  the hip joint location in the pelvis frame of the generic Gait2354/Gait2392 model
  (``hip_r``/``hip_l`` ``location_in_parent``), scaled by ``pelvis_scale``.
- **Loads:** the force of the ground on the foot [N], its point of application (centre of
  pressure) [m] and the free moment [N m], all in the ground frame, per foot; the
  ExternalLoads body ``*_r`` / ``*_l`` (``calcn_r``) names the side.

CSV inputs use the same column names and conventions (:mod:`biped_pin.io.csv_table`): a
kinematics CSV with OpenSim coordinate names, a force CSV with ``right_force_x`` ...,
``right_cop_x`` ..., ``right_moment_x`` ... (and ``left_``), in the frame its header names:
``# frame = opensim`` (default) or ``# frame = biped``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np

from biped_pin.errors import DataFileError
from biped_pin.io import (
    ExternalForce,
    ExternalLoads,
    StorageTable,
    read_csv_table,
    read_external_loads,
    read_storage,
)
from biped_pin.model.joint_map import SIDES

__all__ = [
    "GAIT2354_HEIGHT",
    "GENERIC_PELVIS_TO_HIP",
    "OPENSIM_TO_BIPED",
    "FootLoad",
    "GaitTrial",
    "load_trial",
    "read_table",
    "trial_from_tables",
]

OPENSIM_TO_BIPED = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
"""Rotation: OpenSim ground vectors (x fwd, y up, z right) -> biped (x right, y fwd, z up)."""
GENERIC_PELVIS_TO_HIP = (-0.0707, -0.0661)
"""Hip joint centre in the pelvis frame of generic Gait2354, OpenSim (x, y) [m]."""
GAIT2354_HEIGHT = 1.8
"""Standing height of the unscaled Gait2354 model [m]; ``pelvis_scale = H / 1.8``."""

_SUFFIX = {"right": "r", "left": "l"}
# OpenSim coordinate -> (kind, sign): anatomical angle = sign * coordinate
_COORDINATES = {
    "hip": ("hip_flexion", 1.0),
    "knee": ("knee_angle", -1.0),
    "ankle": ("ankle_angle", 1.0),
}


@dataclass(frozen=True)
class FootLoad:
    """Ground load on one foot, in the biped's ground frame, at the load file's samples.

    ``force`` [N] (ground on foot), ``point`` [m] (centre of pressure), ``moment`` [N m] (free
    moment about the point); each (n, 3).
    """

    time: np.ndarray
    force: np.ndarray
    point: np.ndarray
    moment: np.ndarray


@dataclass(frozen=True)
class GaitTrial:
    """Measured motion and loads, converted to the biped's conventions, at native samples.

    ``time`` [s] are the kinematics samples; ``pelvis`` (n, 3) the mid-hip ``(y, z, tilt)``
    [m, m, rad] in the ground frame (``None``: the file has no pelvis motion, the pelvis is
    held still); ``angles`` anatomical angles [rad] by role (hip flexion +, knee flexion +,
    ankle dorsiflexion +); ``loads`` the ground loads by side (empty: none measured).
    """

    name: str
    time: np.ndarray
    pelvis: np.ndarray | None
    angles: Mapping[str, np.ndarray]
    loads: Mapping[str, FootLoad]
    sources: tuple[str, ...] = ()


def read_table(path: str | Path) -> StorageTable:
    """A ``.csv`` (documented header) or OpenSim ``.mot``/``.sto`` table, by suffix."""
    path = Path(path)
    if not path.is_file():
        raise DataFileError(f"data file {str(path)!r} does not exist; check the path")
    return read_csv_table(path) if path.suffix.lower() == ".csv" else read_storage(path)


def _angles(motion: StorageTable) -> dict[str, np.ndarray]:
    angles: dict[str, np.ndarray] = {}
    for side in SIDES:
        for kind, (coordinate, sign) in _COORDINATES.items():
            name = f"{coordinate}_{_SUFFIX[side]}"
            if motion.has(name):
                angles[f"{side}_{kind}"] = sign * motion.radians(name)
    if not angles:
        raise DataFileError(
            f"{motion.source!r} has none of the coordinates "
            f"{[f'{c}_{s}' for c, _ in _COORDINATES.values() for s in 'rl']}"
        )
    return angles


def _pelvis(motion: StorageTable, pelvis_scale: float) -> np.ndarray | None:
    names = ("pelvis_tx", "pelvis_ty", "pelvis_tilt")
    present = [motion.has(n) for n in names]
    if not any(present):
        return None
    if not all(present):
        missing = [n for n, p in zip(names, present, strict=True) if not p]
        raise DataFileError(f"{motion.source!r} has part of the pelvis motion; add {missing}")
    tilt = motion.radians("pelvis_tilt")
    dx, dy = (pelvis_scale * c for c in GENERIC_PELVIS_TO_HIP)
    forward = motion.column("pelvis_tx") + np.cos(tilt) * dx - np.sin(tilt) * dy
    up = motion.column("pelvis_ty") + np.sin(tilt) * dx + np.cos(tilt) * dy
    return np.column_stack([forward, up, tilt])


def _side_of(body: str) -> str:
    lower = body.lower()
    for side in SIDES:
        if lower.endswith("_" + _SUFFIX[side]) or side in lower:
            return side
    raise DataFileError(
        f"cannot tell which foot body {body!r} is; name it '*_r' / '*_l' (OpenSim) or "
        "with 'right' / 'left'"
    )


def _vectors(table: StorageTable, columns: tuple[str, ...], to_biped: np.ndarray) -> np.ndarray:
    if not columns:
        return np.zeros((table.time.size, 3))
    return np.column_stack([table.column(c) for c in columns]) @ to_biped.T


def _csv_loads(grf: StorageTable) -> ExternalLoads:
    forces = tuple(
        ExternalForce(
            side, side, "ground", "ground", f"{side}_force_", f"{side}_cop_", f"{side}_moment_"
        )
        for side in SIDES
        if grf.has(f"{side}_force_x")
    )
    if not forces:
        raise DataFileError(
            f"{grf.source!r} has no 'right_force_x' / 'left_force_x' columns and no "
            "ExternalLoads file was given (--loads)"
        )
    return ExternalLoads(forces=forces, datafile="", source=grf.source)


def _loads(grf: StorageTable, loads: ExternalLoads | None) -> dict[str, FootLoad]:
    if loads is None:
        loads = _csv_loads(grf)
    frame = grf.header.get("frame", "opensim").lower()
    if frame not in ("opensim", "biped"):
        raise DataFileError(f"{grf.source!r}: frame = {frame!r}; write 'opensim' or 'biped'")
    to_biped = OPENSIM_TO_BIPED if frame == "opensim" else np.eye(3)
    out: dict[str, FootLoad] = {}
    for f in loads.forces:
        if f.force_frame != "ground" or f.point_frame != "ground":
            raise DataFileError(
                f"{loads.source!r}: force {f.name!r} is expressed in {f.force_frame!r} / "
                f"{f.point_frame!r}; only 'ground' (force plates) is supported"
            )
        side = _side_of(f.body)
        if side in out:
            raise DataFileError(f"{loads.source!r} applies two forces to the {side} foot")
        out[side] = FootLoad(
            time=grf.time,
            force=_vectors(grf, f.force_columns, to_biped),
            point=_vectors(grf, f.point_columns, to_biped),
            moment=_vectors(grf, f.torque_columns, to_biped),
        )
    return out


def trial_from_tables(
    motion: StorageTable,
    grf: StorageTable | None = None,
    loads: ExternalLoads | None = None,
    *,
    pelvis_scale: float = 1.0,
    name: str | None = None,
) -> GaitTrial:
    """Convert read tables (OpenSim conventions, see the module docstring) into a trial."""
    if loads is not None and grf is None:
        raise DataFileError(f"the load mapping {loads.source!r} needs its force file (--grf)")
    return GaitTrial(
        name=name or (Path(motion.source).stem if motion.source else motion.name),
        time=motion.time,
        pelvis=_pelvis(motion, pelvis_scale),
        angles=MappingProxyType(_angles(motion)),
        loads=MappingProxyType(_loads(grf, loads) if grf is not None else {}),
        sources=tuple(s for s in (motion.source, grf and grf.source, loads and loads.source) if s),
    )


def load_trial(
    motion: str | Path,
    grf: str | Path | None = None,
    loads: str | Path | None = None,
    *,
    pelvis_scale: float = 1.0,
) -> GaitTrial:
    """Read a trial: kinematics (``.mot``/``.sto``/``.csv``), forces and their mapping."""
    motion_table = read_table(motion)
    grf_table = read_table(grf) if grf is not None else None
    mapping = None
    if loads is not None:
        if not Path(loads).is_file():
            raise DataFileError(f"load mapping {str(loads)!r} does not exist; check the path")
        mapping = read_external_loads(loads)
    return trial_from_tables(motion_table, grf_table, mapping, pelvis_scale=pelvis_scale)
