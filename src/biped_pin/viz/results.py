"""Saved results and the model they were made with.

A results file is data: the model is rebuilt from the URDF text and joint map it stores
(``info.model_urdf``, ``info.model_map``; :mod:`biped_pin.model.record`), and its fingerprint
must match the run's. A path read from a results file (``info.model_source``) is never
expanded or loaded: a file written before models were stored needs the model named by the
user (``--urdf``/``--joint-map`` on the command line, ``model=`` in the API), or a shipped
robot of the same fingerprint. A result is never animated on another model.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from biped_pin.errors import ConfigError, ModelError, ResultsFileError
from biped_pin.model.loader import BipedModel
from biped_pin.sim.result import SimulationResult

__all__ = ["find_results_file", "load_result_with_model", "model_for_result"]


def model_for_result(result: SimulationResult) -> BipedModel:
    """The model of ``result``, rebuilt from what it stores (fingerprint checked)."""
    import biped_pin
    from biped_pin.model.actuator import actuators_from_dict
    from biped_pin.model.record import rebuild_model

    info = result.info
    if info.model_urdf:
        return rebuild_model(
            info.model_urdf, info.model_map, info.model_fingerprint, source=info.model_source
        )
    found = ""
    kw: dict[str, Any] = {}  # the subject and actuators the run recorded
    if info.subject is not None:
        kw["subject"] = biped_pin.Subject(**info.subject)
    if info.actuator:
        kw["actuator"] = actuators_from_dict(info.actuator)
    if info.model_name in biped_pin.list_robots():
        try:
            bm = biped_pin.load_robot(info.model_name, **kw)
        except (ModelError, ConfigError) as exc:
            found = f"; shipped robot {info.model_name!r} cannot be loaded: {exc}"
        else:
            if bm.fingerprint == info.model_fingerprint:
                return bm
            found = f"; shipped robot {info.model_name!r} differs (fingerprint {bm.fingerprint})"
    raise ResultsFileError(
        f"the result was made with model {info.model_name!r} (fingerprint "
        f"{info.model_fingerprint}) and does not store it{found}; a path read from a results "
        f"file ({info.model_source!r}) is never loaded: name the model it was made with "
        "(--urdf PATH --joint-map PATH)"
    )


def load_result_with_model(
    path: str | Path, model: BipedModel | None = None
) -> tuple[SimulationResult, BipedModel]:
    """Read a results file and the model it was made with (``model``, checked, or reloaded)."""
    if model is not None:
        result = SimulationResult.from_npz(path, expect_fingerprint=model.fingerprint)
        return result, model
    result = SimulationResult.from_npz(path)
    return result, model_for_result(result)


def find_results_file(folder: str | Path) -> Path:
    """The results file of a run folder: ``results.npz``, else its only ``*.npz``."""
    folder = Path(folder)
    if folder.is_file():
        return folder
    if not folder.is_dir():
        raise ResultsFileError(f"results file or folder {str(folder)!r} does not exist")
    preferred = folder / "results.npz"
    if preferred.is_file():
        return preferred
    found = sorted(folder.glob("*.npz"))
    if len(found) == 1:
        return found[0]
    if not found:
        raise ResultsFileError(f"no results file (*.npz) in {str(folder)!r}; run a simulation")
    names = [p.name for p in found]
    raise ResultsFileError(
        f"{str(folder)!r} holds several results files {names}; pass one of them instead"
    )
