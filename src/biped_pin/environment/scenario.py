"""Scenario models: the biped with its pelvis fixed, on a treadmill, or free in the plane.

``build_scenario(bm, pelvis)`` turns a :class:`~biped_pin.model.loader.BipedModel` into a Pinocchio
model whose first joint is the pelvis:

- ``fixed``: no root joint, the paper's model (q, v are the model's);
- ``treadmill``: a prismatic joint along the world z axis (``pelvis_z`` [m]): the pelvis is
  held horizontally and in pitch, free vertically (a Lokomat-like gait trainer);
- ``planar``: :func:`biped_pin.inverse.floating_biped`'s composite root, translation along y
  and z then rotation about x (``pelvis_y`` [m], ``pelvis_z`` [m], ``pelvis_tilt`` [rad]).

With a moving pelvis the head-arms-trunk (HAT) rides on it, so the body weight is right: the
HAT of :mod:`biped_pin.inverse.model` (Winter 2009, Table 4.1: mass 0.678 of body mass, centre
of mass 0.626 of the trochanter-to-shoulder distance 0.288 H above the mid-hip, radius of
gyration 0.496 of it), the same body in both modes. Body mass and height: the model's
:class:`~biped_pin.model.subject.Subject` when it has one, else inferred from the legs with
Winter's proportions (legs 0.322 of body mass; hip to ankle 0.491 H).

Contact points per foot: :func:`foot_contact_points` is the one place they come from. The
shipped biped's Winter foot has sole frames ``<side>_heel``, ``<side>_mtp`` (metatarsal-II
head) and ``<side>_toe`` (urdf/biped_params.yaml): three points per foot. A model without
them (robots of example-robot-data) gets one point per foot at its joint map's foot frame (a
point foot, exact for bolt's spherical feet, the sole centre for talos).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

import numpy as np
import pinocchio as pin

from biped_pin._checks import positive
from biped_pin.choices import PELVIS_MODES
from biped_pin.errors import ConfigError, ModelError
from biped_pin.inverse.model import HAT_MASS_FRACTION, ROOT_COORDINATES, floating_biped
from biped_pin.model.joint_map import SIDES
from biped_pin.model.loader import BipedModel
from biped_pin.model.subject import shipped_params

__all__ = [
    "FOOT_POINTS",
    "PELVIS_MODES",
    "ContactPoint",
    "Scenario",
    "build_scenario",
    "check_foot_points",
    "foot_contact_points",
]


_ROOT_NAMES: dict[str, tuple[str, ...]] = {
    "fixed": (),
    "treadmill": ("pelvis_z",),
    "planar": ROOT_COORDINATES,
}


@dataclass(frozen=True)
class ContactPoint:
    """A contact point: ``side``, ``kind`` (heel, mtp, toe; sole for a point foot), a model
    ``frame`` and the point's ``offset`` [m] in that frame."""

    side: str
    kind: str
    frame: str
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def name(self) -> str:
        """``<side>_<kind>_contact``, the frame name in the scenario model."""
        return f"{self.side}_{self.kind}_contact"


FOOT_POINTS: tuple[str, ...] = ("heel", "mtp", "toe")
"""Kinds of sole contact points of a foot with sole frames (all by default)."""


def check_foot_points(kinds: tuple[str, ...]) -> tuple[str, ...]:
    """``kinds`` as a tuple if they are sole points of :data:`FOOT_POINTS` with heel and mtp,
    else ConfigError naming them."""
    kinds = tuple(kinds)
    unknown = sorted(set(kinds) - set(FOOT_POINTS))
    if unknown or not {"heel", "mtp"} <= set(kinds):
        raise ConfigError(
            f"foot contact points {list(kinds)}: need 'heel' and 'mtp', optionally 'toe' "
            f"(of {list(FOOT_POINTS)}); unknown {unknown}"
        )
    return kinds


def foot_contact_points(
    bm: BipedModel, kinds: tuple[str, ...] = FOOT_POINTS
) -> tuple[ContactPoint, ...]:
    """The foot contact points of ``bm`` (module docstring), right foot first; ``kinds``:
    which sole points of :data:`FOOT_POINTS` (heel and mtp at least; a point foot has one)."""
    kinds = check_foot_points(kinds)
    model = bm.model
    points: list[ContactPoint] = []
    for side in SIDES:
        if model.existFrame(f"{side}_heel") and model.existFrame(f"{side}_mtp"):
            for kind in FOOT_POINTS:
                if kind in kinds and model.existFrame(f"{side}_{kind}"):
                    points.append(ContactPoint(side, kind, f"{side}_{kind}"))
            continue
        foot = bm.feet.get(side)
        if foot is None:
            raise ModelError(
                f"model {bm.name!r} has no {side} foot for contact: give it frames "
                f"{side}_heel and {side}_mtp, or a foot frame under [feet] in its joint map"
            )
        points.append(ContactPoint(side, "sole", foot))
    return tuple(points)


@dataclass(frozen=True, eq=False)
class Scenario:
    """The biped in a pelvis mode: Pinocchio model/data, coordinates and contact frames.

    q, v of ``model``: the root coordinates ``root_names`` first, then the leg joints; index
    them with :meth:`index` (role, joint or root name). ``ground_z`` [m]: the belt's height in
    the world frame; ``body_mass`` [kg]: legs + HAT (the legs alone in ``fixed``).
    """

    pelvis: str
    bm: BipedModel
    model: pin.Model
    data: pin.Data
    root_names: tuple[str, ...]
    contacts: tuple[ContactPoint, ...]
    contact_frames: tuple[int, ...]
    ground_z: float
    body_mass: float
    hat_mass: float
    _index: Mapping[str, int] = field(repr=False)

    @property
    def nv(self) -> int:
        """Number of generalised velocities (== nq)."""
        return int(self.model.nv)

    def index(self, name: str) -> int:
        """Index into q/v by role (``right_knee``), joint or root name (``pelvis_z``)."""
        if name in self.bm.roles:
            name = self.bm.roles[name].joint
        try:
            return self._index[name]
        except KeyError:
            raise ConfigError(
                f"{name!r} is not a coordinate of the {self.pelvis!r} scenario; "
                f"coordinates: {list(self._index)}, roles: {list(self.bm.roles)}"
            ) from None

    @property
    def leg_indices(self) -> np.ndarray:
        """Scenario q indices of the model's joints, in ``bm.joint_names`` order."""
        return np.array([self._index[j] for j in self.bm.joint_names], dtype=int)

    def q_from_legs(self, q_legs: np.ndarray, root: tuple[float, ...] | None = None) -> np.ndarray:
        """Scenario q from the biped's joint vector ``q_legs`` [rad] and root coordinates."""
        q = np.zeros(self.model.nq)
        q[self.leg_indices] = np.asarray(q_legs, float)
        if root is not None:
            q[: len(self.root_names)] = root
        return q

    @property
    def weight(self) -> float:
        """Body weight [N]: ``body_mass`` x |gravity|."""
        return float(self.body_mass * np.linalg.norm(self.model.gravity.linear))


def _leg_length(bm: BipedModel) -> float:
    data = bm.model.createData()
    pin.framesForwardKinematics(bm.model, data, np.zeros(bm.nq))
    hip = data.oMi[bm.roles["right_hip"].joint_id].translation
    ankle = data.oMi[bm.roles["right_ankle"].joint_id].translation
    return float(np.linalg.norm(ankle - hip))


def _leg_fractions() -> tuple[float, float]:
    """Both legs' mass / body mass and hip-to-ankle length / height (the shipped Winter 2009
    fractions of urdf/biped_params.yaml: 0.322 and 0.491)."""
    seg = shipped_params()["segments"]
    mass = 2.0 * sum(float(seg[s]["mass_fraction"]) for s in ("thigh", "shank", "foot"))
    return mass, float(seg["thigh"]["length_fraction"] + seg["shank"]["length_fraction"])


def _subject(bm: BipedModel, body_mass: float | None, height: float | None) -> tuple[float, float]:
    legs = float(sum(i.mass for i in bm.model.inertias))
    subject = bm.subject
    mass_fraction, length_fraction = _leg_fractions()
    if body_mass is None:
        body_mass = subject.mass if subject is not None else legs / mass_fraction
    if height is None:
        height = subject.height if subject is not None else _leg_length(bm) / length_fraction
    body_mass = positive("body mass [kg]", body_mass)
    height = positive("height [m]", height)
    if body_mass <= legs:
        raise ConfigError(f"body mass {body_mass!r} kg must exceed the legs' mass {legs:.3g} kg")
    return body_mass, height


def _treadmill_model(bm: BipedModel, body_mass: float, height: float) -> pin.Model:
    """The legs under a prismatic z root joint carrying the HAT of the planar model."""
    planar = floating_biped(bm, body_mass=body_mass, height=height)
    root = pin.Model()
    root.name = f"{bm.name}_treadmill"
    pelvis = root.addJoint(0, pin.JointModelPZ(), pin.SE3.Identity(), "pelvis")
    root.appendBodyToJoint(pelvis, planar.model.inertias[planar.pelvis_joint], pin.SE3.Identity())
    frame = root.addFrame(pin.Frame("pelvis", pelvis, 0, pin.SE3.Identity(), pin.FrameType.BODY))
    model = pin.appendModel(root, bm.model, frame, pin.SE3.Identity())
    model.gravity = bm.model.gravity.copy()
    model.armature[:] = 0.0
    for j, name in enumerate(bm.joint_names):
        model.armature[model.joints[model.getJointId(name)].idx_v] = bm.armature[j]
    return model


def build_scenario(
    bm: BipedModel,
    pelvis: Literal["fixed", "treadmill", "planar"] = "fixed",
    *,
    body_mass: float | None = None,
    height: float | None = None,
    ground_z: float | None = None,
    stance: np.ndarray | None = None,
    points: tuple[str, ...] = FOOT_POINTS,
) -> Scenario:
    """The biped ``bm`` in a pelvis mode (module docstring), with its foot contact frames.

    ``body_mass`` [kg] and ``height`` [m] size the HAT (default: ``bm.subject``, else from the
    legs with Winter's proportions; module docstring). ``ground_z`` [m]: the belt's
    height in the world frame; default: the lowest contact point at the ``stance`` pose
    (default ``bm.q_rest``) with the root coordinates zero, so that the feet just touch.
    ``points``: the sole points of :func:`foot_contact_points` (default heel, mtp, toe).
    """
    if pelvis not in PELVIS_MODES:
        raise ConfigError(f"pelvis mode {pelvis!r} unknown; use one of {list(PELVIS_MODES)}")
    legs_mass = float(sum(i.mass for i in bm.model.inertias))
    hat = 0.0
    if pelvis == "fixed":
        model = bm.model.copy()
    else:
        mass, tall = _subject(bm, body_mass, height)
        if pelvis == "planar":
            model = floating_biped(bm, body_mass=mass, height=tall).model.copy()
        else:
            model = _treadmill_model(bm, mass, tall)
        hat = HAT_MASS_FRACTION * mass
    contacts = foot_contact_points(bm, tuple(points))
    frames = []
    for cp in contacts:
        parent = model.frames[model.getFrameId(cp.frame)]
        placement = parent.placement * pin.SE3(np.eye(3), np.asarray(cp.offset, float))
        frames.append(
            model.addFrame(
                pin.Frame(cp.name, parent.parentJoint, placement, pin.FrameType.OP_FRAME)
            )
        )
    index = {n: i for i, n in enumerate(_ROOT_NAMES[pelvis])}
    for j in range(1, model.njoints):
        if model.names[j] in bm.joint_names:
            index[model.names[j]] = int(model.joints[j].idx_q)
    data = model.createData()
    scn = Scenario(
        pelvis=pelvis,
        bm=bm,
        model=model,
        data=data,
        root_names=_ROOT_NAMES[pelvis],
        contacts=contacts,
        contact_frames=tuple(int(f) for f in frames),
        ground_z=0.0,
        body_mass=legs_mass + hat,
        hat_mass=hat,
        _index=MappingProxyType(index),
    )
    if ground_z is None:
        q = scn.q_from_legs(bm.q_rest if stance is None else stance)
        pin.framesForwardKinematics(model, data, q)
        ground_z = min(float(data.oMf[f].translation[2]) for f in frames)
    object.__setattr__(scn, "ground_z", float(ground_z))
    return scn
