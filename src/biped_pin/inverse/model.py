"""The biped with a moving pelvis: a planar root joint and the head-arms-trunk on it.

The legs are those of a :class:`~biped_pin.model.loader.BipedModel` (the shipped biped, scaled to
the
subject). Their base frame (mid-hip: x right, y forward, z up) becomes a body moved by a planar
root joint in the sagittal plane of the ground: a Pinocchio composite of a prismatic joint
along ground y (forward), one along ground z (up) and a revolute joint about x (the pelvis
tilt, + when the front of the pelvis rises: OpenSim's ``pelvis_tilt``). Its three
generalised coordinates are ``(y, z, tilt)`` [m, m, rad] of the mid-hip point; the three
matching generalised forces are the force [N] along ground y and z and the moment [N m] about
x at the mid-hip that an actuator at the pelvis would need: the **residual**, zero when
motion, masses and measured forces agree.

Head, arms and trunk (HAT) ride on the pelvis so that the residual is meaningful (without
them the residual's vertical force would be about two thirds of the body weight). Winter
2009, *Biomechanics and Motor Control of Human Movement*, 4th ed., Table 4.1, row "HAT"
(greater trochanter to glenohumeral joint): mass 0.678 of body mass, centre of mass 0.626 of
the segment length from the greater trochanter, radius of gyration 0.496 of the segment
length about the centre of mass; segment length from Fig. 4.1: glenohumeral joint at
0.818 H, greater trochanter at 0.530 H, so L = 0.288 H. The HAT stands upright on the pelvis
(its centre of mass 0.626 L = 0.180 H above the mid-hip at zero tilt); trunk motion relative
to the pelvis is not modelled. That changes the residual only: the moment of a leg joint
depends on the bodies distal to it and the loads on them, never on the HAT.

Joint armature is copied from the biped model; load a human model with ``armature=0.0``
(a human joint has no rotor inertia), as :func:`biped_pin.inverse.inverse_dynamics` requires.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
import pinocchio as pin

from biped_pin.errors import ConfigError, JointMapError
from biped_pin.model.joint_map import SIDES
from biped_pin.model.loader import BipedModel

__all__ = [
    "HAT_COM_FRACTION",
    "HAT_GYRATION_FRACTION",
    "HAT_LENGTH_PER_HEIGHT",
    "HAT_MASS_FRACTION",
    "ROOT_COORDINATES",
    "FloatingBiped",
    "floating_biped",
]

HAT_MASS_FRACTION = 0.678
"""HAT mass / body mass (Winter 2009, Table 4.1)."""
HAT_COM_FRACTION = 0.626
"""HAT centre of mass / segment length, from the greater trochanter (Winter 2009, Table 4.1)."""
HAT_GYRATION_FRACTION = 0.496
"""HAT radius of gyration about its centre of mass / segment length (Winter 2009, Table 4.1)."""
HAT_LENGTH_PER_HEIGHT = 0.818 - 0.530
"""Greater trochanter to glenohumeral joint / body height (Winter 2009, Fig. 4.1)."""
ROOT_COORDINATES: tuple[str, str, str] = ("pelvis_y", "pelvis_z", "pelvis_tilt")
"""The root joint's coordinates: mid-hip forward [m], up [m], tilt about x [rad]."""


@dataclass(frozen=True, eq=False)
class FloatingBiped:
    """The biped's legs under a planar root joint, with the HAT on the pelvis.

    ``model.nv == 3 + biped.nq``: v[0:3] are the root's ``(y, z, tilt)`` rates, the rest the
    leg joints at ``leg_index[biped q index]``. ``foot_joint[side]`` is the Pinocchio joint
    carrying that foot (where ground forces act). ``hat_mass`` [kg] and ``hat_com`` [m] (in
    the pelvis frame) describe the HAT body (0 and the origin when no body mass is given).
    """

    biped: BipedModel
    model: pin.Model
    data: pin.Data
    leg_index: tuple[int, ...]
    foot_joint: Mapping[str, int]
    pelvis_joint: int
    hat_mass: float
    hat_com: np.ndarray

    @property
    def nv(self) -> int:
        """Number of generalised velocities (3 root + legs)."""
        return int(self.model.nv)

    def configuration(self, pelvis: np.ndarray, q_legs: np.ndarray) -> np.ndarray:
        """q of the floating model from root ``(y, z, tilt)`` (..., 3) and leg q (..., nq)."""
        pelvis = np.asarray(pelvis, float)
        q_legs = np.asarray(q_legs, float)
        q = np.zeros((*q_legs.shape[:-1], self.model.nq))
        q[..., :3] = pelvis
        q[..., list(self.leg_index)] = q_legs
        return q

    def legs(self, x: np.ndarray) -> np.ndarray:
        """The leg part (..., biped.nq) of a floating-model vector (..., nv), in biped order."""
        return np.asarray(x)[..., list(self.leg_index)]


def _root_joint() -> pin.JointModelComposite:
    root = pin.JointModelComposite(3)
    root.addJoint(pin.JointModelPY())
    root.addJoint(pin.JointModelPZ())
    root.addJoint(pin.JointModelRX())
    return root


def floating_biped(
    biped: BipedModel, *, body_mass: float | None = None, height: float | None = None
) -> FloatingBiped:
    """The biped with a planar root joint and, given ``body_mass`` [kg], the HAT on the pelvis.

    Args:
        biped: the legs (scaled to the subject).
        body_mass: the subject's mass [kg]; the HAT gets :data:`HAT_MASS_FRACTION` of it.
            ``None``: no HAT (the pelvis carries nothing; residuals then lack the trunk).
        height: the subject's height [m], which places the HAT's centre of mass; required
            with ``body_mass``.
    """
    if body_mass is not None and (not np.isfinite(body_mass) or body_mass <= 0):
        raise ConfigError(f"body mass {body_mass!r} must be a positive number [kg]")
    if body_mass is not None and (height is None or not np.isfinite(height) or height <= 0):
        raise ConfigError(f"height {height!r} must be a positive number [m] to place the HAT")
    root = pin.Model()
    root.name = f"{biped.name}_floating"
    pelvis = root.addJoint(0, _root_joint(), pin.SE3.Identity(), "pelvis")
    hat_mass, hat_com = 0.0, np.zeros(3)
    if body_mass is not None and height is not None:
        length = HAT_LENGTH_PER_HEIGHT * height
        hat_mass = HAT_MASS_FRACTION * body_mass
        hat_com = np.array([0.0, 0.0, HAT_COM_FRACTION * length])
        k = HAT_GYRATION_FRACTION * length
        # m k^2 about x (the only axis planar motion turns about) and y; about the trunk's
        # long axis (z) a small value, which keeps the triangle inequality
        inertia = np.diag([hat_mass * k**2, hat_mass * k**2, 1e-3 * hat_mass * k**2])
        root.appendBodyToJoint(pelvis, pin.Inertia(hat_mass, hat_com, inertia), pin.SE3.Identity())
    frame = root.addFrame(pin.Frame("pelvis", pelvis, 0, pin.SE3.Identity(), pin.FrameType.BODY))
    model = pin.appendModel(root, biped.model, frame, pin.SE3.Identity())
    model.gravity = biped.model.gravity.copy()
    leg_index = []
    for name in biped.joint_names:
        jid = model.getJointId(name)
        leg_index.append(int(model.joints[jid].idx_v))
    model.armature[:] = 0.0
    model.armature[leg_index] = biped.model.armature
    feet: dict[str, int] = {}
    for side in SIDES:
        if side not in biped.feet:
            continue
        feet[side] = int(model.frames[model.getFrameId(biped.feet[side])].parentJoint)
    if not feet:
        raise JointMapError(
            f"model {biped.name!r} names no foot frames; give [feet] in its joint map"
        )
    return FloatingBiped(
        biped=biped,
        model=model,
        data=model.createData(),
        leg_index=tuple(leg_index),
        foot_joint=MappingProxyType(feet),
        pelvis_joint=int(pelvis),
        hat_mass=hat_mass,
        hat_com=hat_com,
    )
