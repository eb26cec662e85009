"""Export a simulation result in the formats of gait labs: one writer per format.

Formats (:data:`biped_pin.choices.EXPORT_FORMATS`), file ``<stem>.<format>``:

- ``npz``: the results archive (:meth:`~biped_pin.sim.result.SimulationResult.to_npz`, its
  members stored: writing them deflated cost 55 ms for 26 % less space).
- ``sto``: OpenSim Storage, ``inDegrees=yes``: per role OpenSim's coordinate ``<coord>``
  [deg] (``hip_flexion_r``, ``knee_angle_r`` negative in flexion, ``ankle_angle_r``;
  :mod:`biped_pin.io.coordinates`), ``<coord>_speed`` [deg/s], ``<coord>_desired`` [deg],
  ``<coord>_moment`` [N m] (the generalised force of the coordinate, as OpenSim's inverse
  dynamics names it: hip flexor +, knee extensor +, ankle dorsiflexor +), ``<coord>_power``
  [W] (moment x speed, + when the actuator delivers energy to the limb).
- ``mot``: OpenSim motion, the coordinates only [deg] (loads onto a Gait2354/2392 model).
- ``mat``: MATLAB (``scipy.io.savemat``, v5): ``time`` and every array of the result in model
  joint order (``q`` [rad], ``v``, ``a``, ``tau`` [N m], ``q_des``, ``v_des``, ``a_des``,
  ``error``, ``power`` [W]; ``V``, ``Vdot``, ``kinetic``, ``potential`` as N x 1 columns),
  ``joint_names`` (cell), ``roles`` (struct: ``column`` 1-based, ``joint``, ``sign``,
  ``offset`` [rad]), ``anatomical`` (struct of the CSV's columns), ``units`` (struct of
  strings) and ``info`` (struct: the run information, ``info.gait_file`` the gait file's
  record when there is one; ``info.json`` all of it).
- ``csv``: a time-series CSV (:mod:`biped_pin.io.csv_table`), anatomical signs: per role
  ``<role>_angle``, ``<role>_angle_desired``, ``<role>_error`` [deg] (flexion/dorsiflexion +),
  ``<role>_velocity`` [deg/s], ``<role>_moment`` [N m] extensor (ankle plantarflexor) +, as
  :mod:`biped_pin.inverse.export`, ``<role>_moment_per_kg`` [N m/kg] when the subject's mass
  is recorded, ``<role>_power`` [W]; a ``# units = ...`` header line lists the unit of every
  column, ``#`` lines say unit and sign per column. A run with an environment
  (:class:`~biped_pin.sim.environment_record.EnvironmentRecord`) adds its columns, named as
  the record's own CSV columns with ``_`` for ``:`` (``root_pelvis_z`` [m], ``grf_fz_right``
  [N], ``cop_y_left`` [m], ``support`` [N], ``contact_energy`` [J], ``work_<term>`` [J]).

Joints without a role have no anatomical (nor OpenSim) angle: they are in ``npz``/``mat``.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from biped_pin.choices import EXPORT_FORMATS, check_choice
from biped_pin.io.coordinates import opensim_coordinate
from biped_pin.io.csv_table import write_csv_table
from biped_pin.io.matlab import write_mat
from biped_pin.io.storage import write_storage
from biped_pin.model.joint_map import ROLES

__all__ = [
    "UNITS",
    "anatomical_columns",
    "export_result",
    "export_run",
    "opensim_columns",
    "write_result_csv",
    "write_result_mat",
    "write_result_mot",
    "write_result_sto",
]

UNITS = {
    "time": "s", "t": "s", "q": "rad", "v": "rad/s", "a": "rad/s^2", "tau": "N m",
    "q_des": "rad", "v_des": "rad/s", "a_des": "rad/s^2", "error": "rad", "power": "W",
    "V": "J", "Vdot": "W", "kinetic": "J", "potential": "J",
}  # fmt: skip
"""Unit of every array of a result (``docs/conventions.md``)."""

_SIGN_TEXT = {"hip": "flexion +", "knee": "flexion +", "ankle": "dorsiflexion +"}
_MOMENT_TEXT = {"hip": "extensor +", "knee": "extensor +", "ankle": "plantarflexor +"}
_OSIM_MOMENT = {"hip": "flexor +", "knee": "extensor +", "ankle": "dorsiflexor +"}


def _roles(result: Any) -> list[tuple[str, int, float, float]]:
    """(role, column, sign, offset) of the result's roles in role order (right leg first)."""
    roles = result.info.roles
    return [
        (r, int(roles[r]["index"]), float(roles[r]["sign"]), float(roles[r]["offset"]))
        for r in ROLES
        if r in roles
    ]


def anatomical_columns(
    result: Any,
) -> tuple[dict[str, np.ndarray], dict[str, tuple[str, str]]]:
    """The CSV's columns (module docstring) and, per column, (unit, sign text)."""
    from biped_pin.outputs.statistics import subject_mass

    mass = subject_mass(result.info)
    cols: dict[str, np.ndarray] = {}
    text: dict[str, tuple[str, str]] = {}
    for role, i, sign, off in _roles(result):
        joint = role.split("_")[1]
        angle = np.degrees(sign * (result.q[:, i] - off))
        desired = np.degrees(sign * (result.q_des[:, i] - off))
        moment = -sign * result.tau[:, i]
        entries = [
            ("angle", angle, "deg", _SIGN_TEXT[joint]),
            ("angle_desired", desired, "deg", _SIGN_TEXT[joint]),
            ("error", desired - angle, "deg", "desired - actual"),
            ("velocity", np.degrees(sign * result.v[:, i]), "deg/s", _SIGN_TEXT[joint]),
            ("moment", moment, "N m", _MOMENT_TEXT[joint]),
        ]
        if mass is not None:
            entries.append(("moment_per_kg", moment / mass, "N m/kg", _MOMENT_TEXT[joint]))
        entries.append(("power", result.power[:, i], "W", "+ actuator delivers energy"))
        for name, values, unit, sign_text in entries:
            cols[f"{role}_{name}"] = values
            text[f"{role}_{name}"] = (unit, sign_text)
    return cols, text


def opensim_columns(result: Any, *, motion_only: bool = False) -> dict[str, np.ndarray]:
    """The ``.sto`` columns (``motion_only``: the ``.mot``'s), OpenSim names and signs."""
    cols: dict[str, np.ndarray] = {}
    extra: dict[str, np.ndarray] = {}
    for role, i, sign, off in _roles(result):
        coord, s_os = opensim_coordinate(role)
        # anatomical = sign (q - off) = s_os * coord, so coord = s_os * sign * (q - off)
        k = s_os * sign
        cols[coord] = np.degrees(k * (result.q[:, i] - off))
        if motion_only:
            continue
        extra[f"{coord}_speed"] = np.degrees(k * result.v[:, i])
        extra[f"{coord}_desired"] = np.degrees(k * (result.q_des[:, i] - off))
        extra[f"{coord}_moment"] = k * result.tau[:, i]  # dq/dcoord = k: conjugate force
        extra[f"{coord}_power"] = result.power[:, i]
    return {**cols, **extra}


def _header(result: Any) -> list[str]:
    info = result.info
    dt = "adaptive" if info.dt is None else f"{info.dt:g} s"
    control = info.control + (f" {info.control_period:g} s" if info.control_period else "")
    lines = [
        f"biped_pin simulation of {info.model_name} ({info.status})",
        f"controller {info.controller}, integrator {info.integrator} dt {dt}, control {control}",
    ]
    gait = info.extra.get("gait_file")
    if gait:
        rms = ", ".join(f"{r} {v:.3f}" for r, v in gait["fit_rms_deg"].items())
        lines.append(f"gait file {Path(gait['file']).name} ({gait['mode']}, sha256 "
                     f"{gait['sha256'][:16]}), fit RMS [deg] {rms}")  # fmt: skip
    return lines


def write_result_sto(result: Any, path: str | Path) -> Path:
    """OpenSim Storage of angles, speeds, desired angles, moments and powers."""
    comments = [
        *_header(result),
        "angles [deg], speeds [deg/s] in OpenSim coordinate signs: hip_flexion + flexion, "
        "knee_angle - flexion, ankle_angle + dorsiflexion",
        "<coordinate>_moment [N m]: generalised force of the coordinate (hip flexor +, knee "
        "extensor +, ankle dorsiflexor +); <coordinate>_power [W] + when the actuator "
        "delivers energy",
    ]
    return write_storage(path, result.t, opensim_columns(result), name=result.info.model_name,
                         in_degrees=True, comments=comments)  # fmt: skip


def write_result_mot(result: Any, path: str | Path) -> Path:
    """OpenSim motion: the coordinates [deg] in OpenSim's names and signs."""
    comments = [*_header(result), "coordinates [deg] in OpenSim signs (knee_angle - flexion)"]
    cols = opensim_columns(result, motion_only=True)
    return write_storage(path, result.t, cols, name=result.info.model_name, in_degrees=True,
                         comments=comments)  # fmt: skip


def _environment_columns(
    result: Any,
) -> tuple[dict[str, np.ndarray], dict[str, tuple[str, str]]]:
    """The environment record's columns (module docstring) and their (unit, sign text)."""
    env = getattr(result, "environment", None)
    if env is None:
        return {}, {}
    names, blocks = env.csv_columns()
    data = np.hstack([np.asarray(b, dtype=float).reshape(len(result.t), -1) for b in blocks])
    cols: dict[str, np.ndarray] = {}
    text: dict[str, tuple[str, str]] = {}
    for k, label in enumerate(names):
        name, _, unit = label.partition(" [")
        key = name.replace(":", "_")
        cols[key] = data[:, k]
        text[key] = (unit.removesuffix("]") or "-", "environment record")
    return cols, text


def write_result_csv(result: Any, path: str | Path) -> Path:
    """Time-series CSV, anatomical signs, units in the header (an environment run: its
    record's columns after the joints')."""
    cols, text = anatomical_columns(result)
    env_cols, env_text = _environment_columns(result)
    cols, text = {**cols, **env_cols}, {**text, **env_text}
    units = ",".join(["s", *(text[c][0] for c in cols)])
    comments = [
        *_header(result),
        f"units = {units}",
        *(f"{c}: [{text[c][0]}], {text[c][1]}" for c in cols),
    ]
    return write_csv_table(path, result.t, cols, name=result.info.model_name, in_degrees=True,
                           comments=comments)  # fmt: skip


def _mat_value(x: Any) -> Any:
    """A value savemat stores (None -> empty, nested containers made plain)."""
    if x is None:
        return np.zeros((0, 0))
    if isinstance(x, dict):
        return {str(k): _mat_value(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        if all(isinstance(v, str) for v in x):
            return np.array(list(x), dtype=object)
        return np.asarray(x, dtype=float) if x else np.zeros((0, 0))
    return x


def write_result_mat(result: Any, path: str | Path) -> Path:
    """MATLAB v5 ``.mat`` (module docstring), written atomically."""
    from biped_pin.sim.result import ARRAY_KEYS

    info = result.info
    data: dict[str, Any] = {"time": result.t}
    data.update({k: getattr(result, k) for k in ARRAY_KEYS if k != "t"})
    data["joint_names"] = np.array(info.joint_names, dtype=object)
    data["roles"] = {
        r: {"column": i + 1, "joint": info.joint_names[i], "sign": s, "offset": o}
        for r, i, s, o in _roles(result)
    }
    cols, text = anatomical_columns(result)
    data["anatomical"] = cols
    units = {k: UNITS[k] for k in ("time", *ARRAY_KEYS) if k != "t"}
    units.update({c: text[c][0] for c in cols})
    data["units"] = units
    record = json.loads(info.to_json())
    record.pop("model_urdf", None)
    plain = {k: _mat_value(v) for k, v in record.items() if not isinstance(v, dict)}
    if "gait_file" in info.extra:
        plain["gait_file"] = _mat_value(info.extra["gait_file"])
    plain["json"] = info.to_json()
    data["info"] = plain
    return write_mat(path, data)


def _npz(result: Any, path: str | Path) -> Path:
    # members stored, not deflated: 1.4 ms against 55 ms for a 10 s run (float arrays deflate
    # to 0.74 of their size only), the same arrays
    return Path(result.to_npz(path, compress=False))


_WRITERS: dict[str, Callable[[Any, str | Path], Path]] = {
    "npz": _npz,
    "sto": write_result_sto,
    "mot": write_result_mot,
    "mat": write_result_mat,
    "csv": write_result_csv,
}


def export_result(result: Any, path: str | Path, format: str | None = None) -> Path:
    """Write ``result`` to ``path`` in ``format`` (default: from the suffix); one of
    :data:`~biped_pin.choices.EXPORT_FORMATS`."""
    fmt = format if format is not None else Path(path).suffix.lstrip(".").lower()
    check_choice("export format", fmt, EXPORT_FORMATS)
    return _WRITERS[fmt](result, path)


def export_run(
    result: Any, out_dir: str | Path, formats: Sequence[str], *, stem: str = "results"
) -> list[Path]:
    """Write ``<stem>.<format>`` into ``out_dir`` for every format (checked first)."""
    for fmt in formats:
        check_choice("export format", fmt, EXPORT_FORMATS)
    return [export_result(result, Path(out_dir) / f"{stem}.{fmt}", fmt) for fmt in formats]
