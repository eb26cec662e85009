"""Load a biped: URDF or xacro -> checked Pinocchio model with named leg roles.

``load_model()`` with no argument loads the shipped biped (``urdf/biped.urdf``). Any other
URDF works with a joint map (:mod:`biped_pin.model.joint_map`): the mapped joints are kept, all
others are locked at their neutral position with :func:`pinocchio.buildReducedModel`. The
result, :class:`~biped_pin.model.biped_model.BipedModel` with its
:class:`~biped_pin.model.biped_model.JointRole` s, is re-exported here.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import pinocchio as pin

from biped_pin.errors import ConfigError, JointMapError, ModelError
from biped_pin.model.actuator import Actuator
from biped_pin.model.biped_model import BipedModel, JointRole
from biped_pin.model.joint_map import ROLES, SIDES, JointMap, load_joint_map
from biped_pin.model.robot_files import (
    default_package_dirs,
    default_urdf_path,
    resolve_map_urdf,
    shipped_joint_map_path,
    urdf_dir,
)
from biped_pin.model.subject import Subject, shipped_params
from biped_pin.model.urdf_check import check_urdf
from biped_pin.model.urdf_read import build_pinocchio_model, read_description

__all__ = ["BipedModel", "JointRole", "default_urdf_path", "load_model", "urdf_dir"]

_ONE_DOF_REVOLUTE = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")


def _armature_vector(
    jm: JointMap,
    roles: Mapping[str, JointRole],
    nq: int,
    armature: float | Mapping[str, float] | None,
    default: float,
) -> np.ndarray:
    value: Any = armature if armature is not None else jm.armature
    if value is None:
        value = default
    arm = np.zeros(nq)
    if isinstance(value, Mapping):
        bad = set(value) - set(roles)
        if bad:
            raise JointMapError(
                f"armature given for roles {sorted(bad)} absent from the model; "
                f"roles present: {list(roles)}"
            )
        for role, a in value.items():
            arm[roles[role].index] = _armature_value(a, value)
    else:
        arm[:] = _armature_value(value, value)
    if not np.all(np.isfinite(arm)) or np.any(arm < 0):
        raise JointMapError(f"armature {value!r} must be finite and >= 0 [kg m^2]")
    return arm


def _armature_value(a: Any, given: Any) -> float:
    if isinstance(a, bool) or not isinstance(a, int | float | np.floating | np.integer):
        raise JointMapError(
            f"armature {given!r} holds {a!r}; give a number >= 0 [kg m^2] or a table by role"
        )
    try:
        return float(a)
    except OverflowError as exc:
        raise JointMapError(f"armature {a!r} is too large; give a finite number [kg m^2]") from exc


def _resolve_joint_map(urdf: Path | None, joint_map: Any) -> tuple[JointMap, Path]:
    if joint_map is None:
        return load_joint_map(shipped_joint_map_path("biped")), urdf or default_urdf_path()
    jm = load_joint_map(joint_map)
    if urdf is None:
        if jm.urdf is None:
            raise JointMapError(f"joint map {jm.source!r} names no 'urdf'; pass urdf=PATH")
        urdf = resolve_map_urdf(jm)
    return jm, urdf


def load_model(
    urdf: str | Path | None = None,
    *,
    joint_map: Any = None,
    armature: float | Mapping[str, float] | None = None,
    package_dirs: Sequence[str | Path] = (),
    subject: Subject | None = None,
    actuator: Actuator | Mapping[str, Actuator] | None = None,
) -> BipedModel:
    """Load a biped from a ``.urdf`` or ``.xacro`` file (default: the shipped model).

    Args:
        urdf: robot description; ``None`` loads the shipped biped.
        joint_map: TOML path, dict or :class:`~biped_pin.model.joint_map.JointMap`; default: the
            shipped biped's map (joints named ``right_hip`` ... ``left_ankle``).
        armature: joint armature [kg m^2], scalar or per role; default: the map's value, else
            the shipped parameter file's (0: the shipped biped is a human model, no rotors).
        package_dirs: folders that resolve ``package://`` mesh paths.
        subject: body mass and height the shipped biped is scaled to (Winter 2009 fractions,
            :mod:`biped_pin.model.subject`); default: the shipped 75 kg, 1.75 m. Only for the
            shipped biped (``urdf`` and ``joint_map`` left at their defaults).
        actuator: the motor and gear behind every mapped joint, or a table by role
            (:class:`~biped_pin.model.actuator.Actuator`); its J N^2 becomes the joint's armature.
            Not together with ``armature``.
    """
    jm, path = _resolve_joint_map(Path(urdf) if urdf is not None else None, joint_map)
    shipped = path.resolve().parent == urdf_dir().resolve()
    if subject is not None and not (shipped and joint_map is None):
        raise ConfigError(
            f"subject={subject!r} scales only the shipped biped, not {str(path)!r}; "
            "drop the subject or load the shipped model (no urdf/joint map)"
        )
    if shipped:
        subject = subject if subject is not None else Subject.shipped()
    if subject is not None and subject != Subject.shipped():
        path = urdf_dir() / "biped.urdf.xacro"
        xml = _expand_for_subject(path, subject)
    else:
        subargs = {}
        if path.suffix == ".xacro":
            subargs["params"] = str((path.parent / "biped_params.yaml").resolve())
        xml = read_description(path, subargs=subargs)
    inertials = check_urdf(xml, source=str(path), lenient_inertials=jm.lenient_inertials)
    full = build_pinocchio_model(xml, source=str(path))
    names = list(full.names)
    missing = [f"{r}={s.joint!r}" for r, s in jm.roles.items() if s.joint not in names]
    if missing:
        raise JointMapError(
            f"joint map {jm.source!r} names joints absent from {str(path)!r}: "
            f"{', '.join(missing)}; joints available: {names[1:]}"
        )
    keep = {s.joint for s in jm.roles.values()}
    for role, spec in jm.roles.items():
        jmodel = full.joints[full.getJointId(spec.joint)]
        if jmodel.shortname() not in _ONE_DOF_REVOLUTE:
            raise JointMapError(
                f"role {role!r} maps joint {spec.joint!r} of type "
                f"{jmodel.shortname()}; only 1-DOF revolute joints can play a "
                f"role (continuous, prismatic and floating joints cannot)"
            )
    locked = tuple(j for j in range(1, full.njoints) if full.names[j] not in keep)
    model = pin.buildReducedModel(full, list(locked), pin.neutral(full)) if locked else full.copy()
    roles: dict[str, JointRole] = {}
    for role, spec in jm.roles.items():
        jid = model.getJointId(spec.joint)
        roles[role] = JointRole(
            role=role,
            joint=spec.joint,
            index=int(model.joints[jid].idx_q),
            joint_id=int(jid),
            sign=spec.sign,
            offset=spec.offset,
        )
    roles = {r: roles[r] for r in ROLES if r in roles}
    params = shipped_params() if shipped else {}
    default_arm = float(params.get("armature", 0.0))
    model.armature[:] = _armature_vector(jm, roles, model.nq, armature, default_arm)
    actuators = _actuator_table(actuator, roles, armature)
    for role, act in actuators.items():
        model.armature[roles[role].index] = act.armature
    g0 = float(params.get("gravity", np.linalg.norm(model.gravity.linear)))
    model.gravity.linear = -g0 * np.asarray(jm.up, dtype=float)  # along the map's -up
    _check_driven_bodies(model, roles, inertials, str(path))
    _check_mass_matrix(model, roles, inertials, str(path))
    for side, frame in jm.feet.items():
        if not model.existFrame(frame):
            raise JointMapError(
                f"joint map {jm.source!r}: foot frame {frame!r} ({side}) is not in "
                f"{str(path)!r}; name a link or frame of the URDF under [feet]"
            )
    feet = dict(jm.feet)
    for side in SIDES:
        if side not in feet and model.existFrame(f"{side}_toe"):
            feet[side] = f"{side}_toe"
    dirs = tuple(str(d) for d in (*package_dirs, path.parent, *default_package_dirs()))
    return BipedModel(
        name=jm.name,
        model=model,
        data=model.createData(),
        joint_names=tuple(model.names[1:]),
        roles=MappingProxyType(roles),
        feet=MappingProxyType(feet),
        source=str(path),
        urdf_xml=xml,
        _full_model=full,
        _locked=locked,
        _package_dirs=dirs,
        subject=subject,
        actuators=MappingProxyType(actuators),
        up=jm.up,
        forward=jm.forward,
    )


def _actuator_table(
    actuator: Actuator | Mapping[str, Actuator] | None,
    roles: Mapping[str, JointRole],
    armature: Any,
) -> dict[str, Actuator]:
    if actuator is None:
        return {}
    if armature is not None:
        raise ConfigError(
            f"give either armature={armature!r} or actuator= (armature = J N^2), not both"
        )
    if isinstance(actuator, Actuator):
        return {role: actuator for role in roles}
    if not isinstance(actuator, Mapping) or not all(
        isinstance(a, Actuator) for a in actuator.values()
    ):
        raise ConfigError(
            f"actuator {actuator!r} must be an Actuator or a table of Actuators by role"
        )
    bad = set(actuator) - set(roles)
    if bad:
        raise ConfigError(
            f"actuators given for roles {sorted(bad)} absent from the model; "
            f"roles present: {list(roles)}"
        )
    return {r: actuator[r] for r in roles if r in actuator}


def _expand_for_subject(xacro_path: Path, subject: Subject) -> str:
    """The shipped xacro expanded with ``subject``'s parameters (a temporary params file)."""
    import tempfile

    import yaml

    with tempfile.TemporaryDirectory(prefix="biped_pin_subject_") as tmp:
        params = Path(tmp) / "biped_params.yaml"
        params.write_text(yaml.safe_dump(subject.params()), encoding="utf-8")
        return read_description(xacro_path, subargs={"params": str(params)})


def _check_driven_bodies(
    model: pin.Model, roles: Mapping[str, JointRole], inertials: Mapping[str, Any], source: str
) -> None:
    """The rigid body a mapped joint moves (its links, locked ones merged) must have mass."""
    for r in roles.values():
        if model.inertias[r.joint_id].mass > 0.0:
            continue
        links = [
            f.name
            for f in model.frames
            if f.parentJoint == r.joint_id and f.type == pin.FrameType.BODY
        ]
        bare = [n for n in links if inertials.get(n) is None]
        raise ModelError(
            f"joint {r.joint!r} (role {r.role}) moves a body of zero mass in "
            f"{source}: its links {bare or links} have no <inertial> (or mass 0);"
            " give them a mass and an inertia"
        )


def _check_mass_matrix(
    model: pin.Model, roles: Mapping[str, JointRole], inertials: Mapping[str, Any], source: str
) -> None:
    data = model.createData()
    M = pin.crba(model, data, pin.neutral(model))
    M = np.triu(M) + np.triu(M, 1).T
    diag = np.diag(M)
    for r in roles.values():
        if diag[r.index] <= 1e-12:
            massless = [n for n, i in inertials.items() if i is None]
            raise ModelError(
                f"joint {r.joint!r} ({r.role}) moves no inertia in {source}: the "
                f"links it carries have no <inertial> (links without one: "
                f"{massless}); add inertials or an armature"
            )
    if np.linalg.eigvalsh(M)[0] <= 0.0:
        raise ModelError(
            f"the mass matrix of {source} is not positive definite at the neutral "
            "pose; check the inertials"
        )
