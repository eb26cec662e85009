"""Joint maps: which URDF joint plays which leg role, with its sign and zero offset.

A joint map is a TOML file::

    name = "bolt"
    urdf = "bolt_description/robots/bolt.urdf"   # optional; relative to the map or a robot dir
    armature = 0.05                               # optional [kg m^2], scalar or per role
    lenient_inertials = false                       # optional: accept mass 0 with inertia != 0
    up = "+z"          # optional: the model's up axis in its base frame ("+y": y-up URDFs)
    forward = "+x"     # optional: its walking direction (for the sign check, views)
    [roles.right_hip]
    joint = "FR_HFE"
    sign = -1.0        # q_joint = offset + sign * anatomical angle
    offset = 0.0       # [rad]
    [feet]             # optional: frame at the end of each leg, for kinematics and plots
    right = "FR_FOOT"

Roles are the six names of :data:`ROLES`; any may be absent (a robot without ankles). Every
joint that no role names is locked at its neutral position.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from biped_pin._checks import is_finite
from biped_pin._toml import read_toml
from biped_pin.errors import JointMapError

__all__ = ["JOINT_KINDS", "ROLES", "SIDES", "JointMap", "RoleSpec", "load_joint_map"]

SIDES: tuple[str, ...] = ("right", "left")
"""Leg sides, right first (the paper's theta1..3 are the right leg)."""

JOINT_KINDS: tuple[str, ...] = ("hip", "knee", "ankle")
"""The joints of a leg, hip first (the paper's theta1..3 of the right leg)."""

ROLES: tuple[str, ...] = tuple(f"{side}_{kind}" for side in SIDES for kind in JOINT_KINDS)
"""The six leg roles, in the paper's order theta1..theta6: right_hip, right_knee,
right_ankle, left_hip, left_knee, left_ankle."""

_TOP_KEYS = {
    "name",
    "urdf",
    "armature",
    "roles",
    "feet",
    "description",
    "lenient_inertials",
    "up",
    "forward",
}
_AXES = {f"{s}{a}": (s, a) for s in "+-" for a in "xyz"}
_ROLE_KEYS = {"joint", "sign", "offset"}


@dataclass(frozen=True)
class RoleSpec:
    """One role of a joint map: URDF joint name, sign (+1 or -1) and zero offset [rad].

    The model's joint angle is ``q = offset + sign * anatomical`` where the anatomical angle is
    hip flexion +, knee flexion +, ankle dorsiflexion + [rad].
    """

    joint: str
    sign: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class JointMap:
    """A validated joint map (see the module docstring for the file format)."""

    name: str
    roles: Mapping[str, RoleSpec]
    urdf: str | None = None
    armature: float | Mapping[str, float] | None = None
    feet: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))
    source: str | None = None
    lenient_inertials: bool = False
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    """Unit up axis in the base frame; gravity acts along -up."""
    forward: tuple[float, float, float] | None = None
    """Unit walking direction in the base frame, perpendicular to ``up`` (None: not stated)."""

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str = "<dict>") -> JointMap:
        """Validate a parsed joint map; raise :class:`JointMapError` naming the bad entry."""
        if not isinstance(data, Mapping):
            raise JointMapError(f"joint map {source}: expected a table, got {type(data).__name__}")
        unknown = set(data) - _TOP_KEYS
        if unknown:
            raise JointMapError(
                f"joint map {source}: unknown key(s) {sorted(unknown)}; "
                f"valid keys are {sorted(_TOP_KEYS)}"
            )
        roles_in = data.get("roles")
        if not isinstance(roles_in, Mapping) or not roles_in:
            raise JointMapError(
                f"joint map {source}: needs a [roles] table naming at least one of {list(ROLES)}"
            )
        roles: dict[str, RoleSpec] = {}
        seen: dict[str, str] = {}
        for role, spec in roles_in.items():
            if role not in ROLES:
                raise JointMapError(
                    f"joint map {source}: unknown role {role!r}; valid roles are {list(ROLES)}"
                )
            roles[role] = _role_spec(role, spec, source)
            joint = roles[role].joint
            if joint in seen:
                raise JointMapError(
                    f"joint map {source}: joint {joint!r} is mapped twice "
                    f"(roles {seen[joint]!r} and {role!r}); give each role its "
                    "own joint"
                )
            seen[joint] = role
        feet_in = data.get("feet", {})
        if not isinstance(feet_in, Mapping) or set(feet_in) - set(SIDES):
            raise JointMapError(
                f"joint map {source}: [feet] must map 'right'/'left' to frame "
                f"names, got {feet_in!r}"
            )
        armature = data.get("armature")
        _check_armature(armature, source)
        urdf = data.get("urdf")
        if urdf is not None and not isinstance(urdf, str):
            raise JointMapError(f"joint map {source}: 'urdf' must be a path string, got {urdf!r}")
        lenient_inertials = data.get("lenient_inertials", False)
        if not isinstance(lenient_inertials, bool):
            raise JointMapError(
                f"joint map {source}: lenient_inertials must be true or false, "
                f"got {lenient_inertials!r}"
            )
        name = data.get("name", Path(source).stem)
        up = _axis("up", data.get("up", "+z"), source)
        forward = None if "forward" not in data else _axis("forward", data["forward"], source)
        if forward is not None and abs(sum(a * b for a, b in zip(up, forward, strict=True))) > 1e-9:
            raise JointMapError(
                f"joint map {source}: forward {data['forward']!r} is not perpendicular to up "
                f"{data.get('up', '+z')!r}; give a horizontal walking direction"
            )
        return cls(
            name=str(name),
            roles=MappingProxyType({r: roles[r] for r in ROLES if r in roles}),
            urdf=urdf,
            armature=armature
            if not isinstance(armature, Mapping)
            else MappingProxyType(dict(armature)),
            feet=MappingProxyType({str(k): str(v) for k, v in feet_in.items()}),
            source=source,
            lenient_inertials=lenient_inertials,
            up=up,
            forward=forward,
        )


def _axis(key: str, value: Any, source: str) -> tuple[float, float, float]:
    """A unit vector from "+x" ... "-z" or three numbers."""
    if isinstance(value, str) and value in _AXES:
        sign, axis = _AXES[value]
        vec = [0.0, 0.0, 0.0]
        vec["xyz".index(axis)] = 1.0 if sign == "+" else -1.0
        return (vec[0], vec[1], vec[2])
    if isinstance(value, list | tuple) and len(value) == 3 and all(is_finite(c) for c in value):
        x, y, z = (float(c) for c in value)
        norm = math.sqrt(x * x + y * y + z * z)
        if math.isfinite(norm) and norm > 0:
            return (x / norm, y / norm, z / norm)
    raise JointMapError(
        f"joint map {source}: {key} = {value!r}; give an axis of the base frame, one of "
        f"{sorted(_AXES)} or three numbers"
    )


def _role_spec(role: str, spec: Any, source: str) -> RoleSpec:
    if isinstance(spec, str):
        spec = {"joint": spec}
    if not isinstance(spec, Mapping):
        raise JointMapError(
            f"joint map {source}: role {role!r} must be a table with 'joint', "
            f"'sign', 'offset'; got {spec!r}"
        )
    unknown = set(spec) - _ROLE_KEYS
    if unknown:
        raise JointMapError(
            f"joint map {source}: role {role!r} has unknown key(s) "
            f"{sorted(unknown)}; valid keys are {sorted(_ROLE_KEYS)}"
        )
    joint = spec.get("joint")
    if not isinstance(joint, str) or not joint:
        raise JointMapError(
            f'joint map {source}: role {role!r} needs joint = "<URDF joint name>", got {joint!r}'
        )
    sign = spec.get("sign", 1.0)
    # compared, not converted: float() of a huge integer overflows
    if isinstance(sign, bool) or not isinstance(sign, int | float) or sign not in (-1.0, 1.0):
        raise JointMapError(f"joint map {source}: role {role!r} has sign {sign!r}; use 1 or -1")
    offset = spec.get("offset", 0.0)
    if not is_finite(offset):
        raise JointMapError(
            f"joint map {source}: role {role!r} has offset {offset!r}; give a "
            "finite angle in radians"
        )
    return RoleSpec(joint=joint, sign=float(sign), offset=float(offset))


def _check_armature(armature: Any, source: str) -> None:
    values = armature.values() if isinstance(armature, Mapping) else [armature]
    if isinstance(armature, Mapping) and set(armature) - set(ROLES):
        raise JointMapError(
            f"joint map {source}: armature roles {sorted(set(armature) - set(ROLES))}"
            f" unknown; valid roles are {list(ROLES)}"
        )
    for value in values:
        if value is None:
            continue
        if not (is_finite(value) and value >= 0.0):
            raise JointMapError(
                f"joint map {source}: armature {value!r} must be a finite number >= 0 [kg m^2]"
            )


def load_joint_map(path: str | Path | Mapping[str, Any] | JointMap) -> JointMap:
    """Read and validate a joint map from a TOML file (or pass a dict / JointMap through)."""
    if isinstance(path, JointMap):
        return path
    if isinstance(path, Mapping):
        return JointMap.from_dict(path)
    data = read_toml(
        path,
        error=JointMapError,
        what="joint map",
        missing="give a TOML file (see biped_pin.list_robots() for the shipped ones)",
        hint=" (format: the biped_pin.model.joint_map docstring)",
    )
    return JointMap.from_dict(data, source=str(path))
