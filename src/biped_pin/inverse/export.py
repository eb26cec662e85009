"""Write an inverse-dynamics result: ``.sto``, CSV, ``.mat``, the sizing table, events, figures.

Files in the output folder:

- ``inverse_dynamics.sto`` and ``inverse_dynamics.csv``: one row per grid sample: per role
  ``<role>_moment`` [N m] (extensor +), ``<role>_moment_per_kg`` [N m/kg], ``<role>_power``
  [W] (+ generation), ``<role>_angle`` [deg] (hip/knee flexion +, ankle dorsiflexion +), per
  foot ``<side>_stance`` (1 loaded, 0 not), the pelvis residual ``residual_force_y``,
  ``residual_force_z`` [N] and ``residual_moment_x`` [N m]. The ``.sto`` says
  ``inDegrees=yes`` (the angle columns).
- ``inverse_dynamics.mat`` (``scipy.io.savemat``): the same columns as arrays plus ``q``,
  ``v``, ``a``, ``tau`` (model joint order ``joint_names``), ``pelvis`` (y [m], z [m], tilt
  [rad]), the loads per foot and the events.
- ``sizing.csv`` / ``sizing.txt``: :func:`~biped_pin.inverse.sizing.sizing_table`.
- ``events.json``: heel strikes, toe offs [s], stance % per foot; the assumptions.
- figures (``moments_powers``, ``residual``; PNG and SVG) unless ``figures=False``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from biped_pin._files import atomic_write_text, ensure_output_dir
from biped_pin.inverse.sizing import sizing_table
from biped_pin.inverse.solve import InverseResult
from biped_pin.io import write_csv_table, write_storage
from biped_pin.io.matlab import write_mat

__all__ = ["result_columns", "write_inverse_outputs"]


def result_columns(result: InverseResult) -> dict[str, np.ndarray]:
    """The exported columns (see the module docstring), in file order."""
    cols: dict[str, np.ndarray] = {}
    per_kg = result.per_kg()
    for role in result.roles:
        cols[f"{role}_moment"] = result.moments[role]
        cols[f"{role}_moment_per_kg"] = per_kg[role]
        cols[f"{role}_power"] = result.powers[role]
    for role, angle in result.anatomical_angles().items():
        cols[f"{role}_angle"] = np.degrees(angle)
    for side, stance in result.stance.items():
        cols[f"{side}_stance"] = stance.astype(float)
    cols["residual_force_y"] = result.residual[:, 0]
    cols["residual_force_z"] = result.residual[:, 1]
    cols["residual_moment_x"] = result.residual[:, 2]
    return cols


def _comments(result: InverseResult) -> list[str]:
    return [
        "biped_pin inverse dynamics",
        f"body mass {result.body_mass:g} kg; moments [N m] extensor +; powers [W] + generation",
        "angles [deg] hip/knee flexion +, ankle dorsiflexion +",
        "residual at the mid-hip: force [N] along ground y (forward) and z (up), "
        "moment [N m] about x",
        *result.assumptions,
    ]


def _events(result: InverseResult) -> dict[str, object]:
    return {
        "body_mass_kg": result.body_mass,
        "model_mass_kg": result.model_mass,
        "feet": {
            side: {
                "heel_strikes_s": list(ev.heel_strikes),
                "toe_offs_s": list(ev.toe_offs),
                "stance_percent": list(ev.stance_percent),
                "threshold_N": ev.threshold,
            }
            for side, ev in result.events.items()
        },
        "assumptions": list(result.assumptions),
    }


def write_inverse_outputs(
    result: InverseResult, out: str | Path, *, figures: bool = True
) -> list[Path]:
    """Write every file of the module docstring into folder ``out``; return the paths."""
    out = ensure_output_dir(out)
    cols = result_columns(result)
    comments = _comments(result)
    paths = [
        write(out / f"inverse_dynamics.{suffix}", result.time, cols, name=result.name,
              in_degrees=True, comments=comments)
        for write, suffix in ((write_storage, "sto"), (write_csv_table, "csv"))
    ]  # fmt: skip
    mat = {
        "time": result.time,
        **cols,
        "q": result.q,
        "v": result.v,
        "a": result.a,
        "tau": result.tau,
    }
    mat["joint_names"] = np.array(result.joint_names, dtype=object)
    mat["pelvis"] = result.pelvis
    for side, load in result.loads.items():
        mat[f"{side}_force"], mat[f"{side}_cop"], mat[f"{side}_free_moment"] = (
            load.force,
            load.point,
            load.moment,
        )
    paths.append(write_mat(out / "inverse_dynamics.mat", mat, oned_as="row"))
    table = sizing_table(result)
    paths.append(atomic_write_text(out / "sizing.csv", table.to_csv()))
    paths.append(atomic_write_text(out / "sizing.txt", table.to_text() + "\n"))
    paths.append(
        atomic_write_text(out / "events.json", json.dumps(_events(result), indent=2) + "\n")
    )
    if figures:
        from biped_pin.inverse.figures import save_inverse_figures

        paths += save_inverse_figures(result, out)
    return paths
