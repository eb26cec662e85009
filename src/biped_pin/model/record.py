"""What a results file keeps of its model, and the model rebuilt from it.

A results file is data: it never names a file that is then expanded or loaded as a model
(a xacro file is code, see ``docs/robustness.md``). Instead it stores the *expanded* URDF
text and the joint map the run used (roles with sign and offset [rad], feet, armature
[kg m^2] per role, gravity [m/s^2]); :func:`rebuild_model` parses that text as plain URDF
(XML, never xacro) and checks the rebuilt model's fingerprint (hash of URDF text, roles and
armature) against the one the run recorded.
"""

from __future__ import annotations

import dataclasses
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from biped_pin.errors import ModelError, ResultsFileError
from biped_pin.model.loader import BipedModel

__all__ = ["model_record", "rebuild_model"]


def model_record(model: BipedModel) -> dict[str, Any]:
    """The joint map of ``model`` as plain JSON data (the URDF text is stored beside it)."""
    arm = model.armature
    return {
        "name": model.name,
        "roles": {
            r.role: {"joint": r.joint, "sign": float(r.sign), "offset": float(r.offset)}
            for r in model.roles.values()
        },
        "feet": dict(model.feet),
        "armature": {r.role: float(arm[r.index]) for r in model.roles.values()},
        "gravity": [float(x) for x in model.model.gravity.linear],
    }


def rebuild_model(
    urdf_xml: str, record: dict[str, Any], fingerprint: str, *, source: str = ""
) -> BipedModel:
    """The model of a results file from its stored URDF text and joint map.

    The text is parsed as plain URDF; meshes named ``package://`` resolve through the
    installed robot packages. Raises :class:`ResultsFileError` if the record is incomplete,
    the model cannot be built, or its fingerprint is not ``fingerprint``.
    """
    from biped_pin.model.loader import load_model

    where = f"the model stored in the results file ({record.get('name', '?')!r})"
    try:
        joint_map = {
            "name": str(record["name"]),
            "roles": {k: dict(v) for k, v in record["roles"].items()},
            "feet": dict(record.get("feet", {})),
            "lenient_inertials": True,  # it was accepted once; the fingerprint checks the text
        }
        armature = {k: float(v) for k, v in record["armature"].items()}
        gravity = np.array(record["gravity"], dtype=float).reshape(3)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise ResultsFileError(f"{where} is incomplete ({exc!r}); re-run the simulation") from exc
    with tempfile.TemporaryDirectory(prefix="biped-model-") as tmp:
        path = Path(tmp) / "model.urdf"
        path.write_text(urdf_xml, encoding="utf-8")
        try:
            bm = load_model(path, joint_map=joint_map, armature=armature)
        except ModelError as exc:
            message = str(exc).replace(str(path), "<stored URDF>")
            raise ResultsFileError(f"{where} cannot be built: {message}") from exc
    bm.model.gravity.linear = gravity
    if bm.fingerprint != fingerprint:
        raise ResultsFileError(
            f"the run recorded model fingerprint {fingerprint}, but {where} has "
            f"{bm.fingerprint}: the file was altered; re-run the simulation, or name the "
            "model it was made with (--urdf PATH --joint-map PATH)"
        )
    return dataclasses.replace(bm, source=source or bm.source)
