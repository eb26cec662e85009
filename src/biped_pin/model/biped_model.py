"""A loaded biped: the Pinocchio model with named leg roles, geometry and anatomical angles.

:func:`biped_pin.model.loader.load_model` builds a :class:`BipedModel` from a URDF or xacro
file and a joint map; each mapped joint becomes a :class:`JointRole`
(``q[index] = offset + sign * anatomical`` [rad]).
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType
from typing import Any

import numpy as np
import pinocchio as pin

from biped_pin.errors import JointMapError, ModelError
from biped_pin.model.actuator import Actuator
from biped_pin.model.joint_map import ROLES, SIDES
from biped_pin.model.subject import Subject

__all__ = ["BipedModel", "JointRole"]


@dataclass(frozen=True)
class JointRole:
    """A leg role bound to a joint of the loaded (reduced) model.

    ``q[index] = offset + sign * anatomical`` [rad]; ``joint_id`` indexes ``model.joints``.
    """

    role: str
    joint: str
    index: int
    joint_id: int
    sign: float
    offset: float

    @property
    def side(self) -> str:
        """``"right"`` or ``"left"``."""
        return self.role.split("_", 1)[0]

    @property
    def kind(self) -> str:
        """``"hip"``, ``"knee"`` or ``"ankle"``."""
        return self.role.split("_", 1)[1]


@dataclass(frozen=True, eq=False)
class BipedModel:
    """A loaded biped: Pinocchio model and data, geometry, joint names and roles.

    ``model`` holds only the mapped joints (nq == nv == number of roles present), in
    Pinocchio's tree order, which ``joint_names`` lists. Always index by name
    (:meth:`index`), never by position.
    """

    name: str
    model: pin.Model
    data: pin.Data
    joint_names: tuple[str, ...]
    roles: Mapping[str, JointRole]
    feet: Mapping[str, str]
    source: str
    urdf_xml: str = field(repr=False)
    _full_model: pin.Model = field(repr=False)
    _locked: tuple[int, ...] = field(repr=False)
    _package_dirs: tuple[str, ...] = field(repr=False)
    subject: Subject | None = None
    """The subject the shipped model was scaled to; ``None`` for any other URDF."""
    actuators: Mapping[str, Actuator] = field(default_factory=lambda: MappingProxyType({}))
    """The actuator behind each role that has one (its J N^2 is that joint's armature)."""
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    """The joint map's up axis (base frame); gravity acts along -up."""
    forward: tuple[float, float, float] | None = None
    """The joint map's walking direction (base frame), if stated."""

    @property
    def nq(self) -> int:
        """Number of joint coordinates (== nv)."""
        return int(self.model.nq)

    def index(self, name: str) -> int:
        """Index into q/v of a joint, by role name (``"right_knee"``) or URDF joint name."""
        if name in self.roles:
            return self.roles[name].index
        if name in self.joint_names:
            return self.joint_names.index(name)
        raise JointMapError(
            f"{name!r} is neither a role nor a joint of model {self.name!r}; "
            f"roles: {list(self.roles)}, joints: {list(self.joint_names)}"
        )

    def role_of(self, index: int) -> JointRole:
        """The role bound to q[index]."""
        for r in self.roles.values():
            if r.index == index:
                return r
        raise JointMapError(f"index {index} is not a joint of model {self.name!r} (nq = {self.nq})")

    @property
    def package_dirs(self) -> tuple[str, ...]:
        """Folders that resolve the URDF's ``package://`` mesh paths, in search order."""
        return self._package_dirs

    @property
    def armature(self) -> np.ndarray:
        """Joint armature [kg m^2] per q index (a copy)."""
        return np.array(self.model.armature, dtype=float)

    @property
    def effort_limit(self) -> np.ndarray:
        """URDF effort limits [N m] per q index (a copy)."""
        return np.array(self.model.effortLimit, dtype=float)

    @property
    def position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """URDF lower and upper position limits [rad] per q index (copies)."""
        return (
            np.array(self.model.lowerPositionLimit, dtype=float),
            np.array(self.model.upperPositionLimit, dtype=float),
        )

    def anatomical_to_q(self, angles: Mapping[str, Any]) -> np.ndarray:
        """Model joint angles from anatomical angles [rad] keyed by role (missing roles: 0)."""
        unknown = set(angles) - set(self.roles)
        if unknown:
            raise JointMapError(
                f"roles {sorted(unknown)} are not in model {self.name!r}; it has {list(self.roles)}"
            )
        first = next(iter(angles.values()), 0.0)
        q = np.zeros((*np.shape(first), self.nq))
        for r in self.roles.values():
            q[..., r.index] = r.offset + r.sign * np.asarray(angles.get(r.role, 0.0), float)
        return q

    def q_to_anatomical(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """Anatomical angles [rad] keyed by role from model joint angles q (..., nq)."""
        q = np.asarray(q, float)
        return {r.role: r.sign * (q[..., r.index] - r.offset) for r in self.roles.values()}

    @property
    def q_rest(self) -> np.ndarray:
        """Standing pose: every anatomical angle zero, as model angles [rad]."""
        return self.anatomical_to_q({})

    @cached_property
    def fingerprint(self) -> str:
        """Hash of the URDF text, roles and armature: tells results of two models apart."""
        h = hashlib.sha256(self.urdf_xml.encode())
        for r in self.roles.values():
            h.update(f"{r.role}:{r.joint}:{r.sign}:{r.offset!r};".encode())
        h.update(np.asarray(self.model.armature, float).tobytes())
        if self.up != (0.0, 0.0, 1.0):  # gravity's direction (z-up fingerprints unchanged)
            h.update(np.asarray(self.up, float).tobytes())
        return h.hexdigest()[:16]

    def _geometry(self, kind: pin.GeometryType) -> pin.GeometryModel:
        try:
            geom = pin.buildGeomFromUrdfString(
                self._full_model, self.urdf_xml, kind, package_dirs=list(self._package_dirs)
            )
        except (ValueError, RuntimeError) as exc:
            raise ModelError(
                f"cannot load the {kind} geometry of {self.source!r}: {exc}; "
                "check mesh paths (package_dirs)"
            ) from exc
        if not self._locked:
            return geom
        q_ref = pin.neutral(self._full_model)
        _, geoms = pin.buildReducedModel(self._full_model, [geom], list(self._locked), q_ref)
        return geoms[0]

    @cached_property
    def visual_model(self) -> pin.GeometryModel:
        """Visual geometry of the reduced model (loaded on first use)."""
        return self._geometry(pin.GeometryType.VISUAL)

    @cached_property
    def collision_model(self) -> pin.GeometryModel:
        """Collision geometry of the reduced model (loaded on first use)."""
        return self._geometry(pin.GeometryType.COLLISION)

    def side_indices(self, side: str) -> tuple[int, ...]:
        """q indices of one leg's joints, proximal to distal (hip, knee, ankle present)."""
        if side not in SIDES:
            raise JointMapError(f"side {side!r} unknown; use one of {list(SIDES)}")
        return tuple(
            self.roles[r].index for r in ROLES if r.startswith(side + "_") and r in self.roles
        )
