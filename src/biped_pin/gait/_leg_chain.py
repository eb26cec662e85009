"""The sagittal chain of one leg (hip, knee, ankle, the foot's heel and metatarsal head) in
closed form, for the belt reference (:mod:`biped_pin.gait.treadmill`): positions from the hip
and their two time derivatives, rotations about +x of (y, z) vectors."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from biped_pin.errors import ModelError
from biped_pin.model.joint_map import JOINT_KINDS
from biped_pin.model.loader import BipedModel

__all__ = ["Leg", "ankle", "leg_chain", "perp", "point", "rot", "smooth"]

FloatArray = NDArray[np.float64]


def smooth(x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Quintic smoothstep S(x) = 10x^3 - 15x^4 + 6x^5 on [0, 1] (clipped) and S', S''."""
    u = np.clip(x, 0.0, 1.0)
    inside = (x > 0.0) & (x < 1.0)
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    d1 = np.where(inside, 30 * u**2 * (1 - u) ** 2, 0.0)
    d2 = np.where(inside, 60 * u * (1 - u) * (1 - 2 * u), 0.0)
    return s, d1, d2


def rot(phi: FloatArray, r: FloatArray) -> FloatArray:
    """R(phi) r for rotations about +x of (y, z) vectors: phi (N,), r (N, 2) or (2,)."""
    c, s = np.cos(phi), np.sin(phi)
    r = np.broadcast_to(r, (*np.shape(phi), 2))
    return np.stack([c * r[..., 0] - s * r[..., 1], s * r[..., 0] + c * r[..., 1]], -1)


def perp(r: FloatArray) -> FloatArray:
    """Omega r = (-r_z, r_y): d/dphi R(phi) r."""
    return np.stack([-r[..., 1], r[..., 0]], -1)


@dataclass(frozen=True)
class Leg:
    """The sagittal chain of one leg at q = 0: hip-to-knee ``d1``, knee-to-ankle ``d2``, ankle
    to heel and to metatarsal head [m] (y, z), the flat-foot angle ``phi_flat`` [rad] and the
    q indices of hip, knee, ankle."""

    d1: FloatArray
    d2: FloatArray
    heel: FloatArray
    mtp: FloatArray
    phi_flat: float
    idx: tuple[int, int, int]


def leg_chain(bm: BipedModel, side: str) -> Leg:
    model = bm.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.zeros(model.nq))
    pts = []
    for j in JOINT_KINDS:
        jid = bm.roles[f"{side}_{j}"].joint_id
        if model.joints[jid].shortname() != "JointModelRX" or not np.allclose(
            data.oMi[jid].rotation, np.eye(3)
        ):
            raise ModelError(
                f"the belt reference needs sagittal legs (revolute joints about the world x "
                f"axis); {side}_{j} of {bm.name!r} is {model.joints[jid].shortname()}"
            )
        pts.append(data.oMi[jid].translation[1:].copy())
    feet = []
    for kind in ("heel", "mtp"):
        name = f"{side}_{kind}"
        if not model.existFrame(name):
            raise ModelError(f"the belt reference needs the sole frame {name!r} on {bm.name!r}")
        feet.append(data.oMf[model.getFrameId(name)].translation[1:] - pts[2])
    sole = feet[1] - feet[0]
    idx = (bm.index(f"{side}_hip"), bm.index(f"{side}_knee"), bm.index(f"{side}_ankle"))
    return Leg(pts[1] - pts[0], pts[2] - pts[1], feet[0], feet[1],
                -math.atan2(sole[1], sole[0]), idx)  # fmt: skip


def ankle(leg: Leg, q: FloatArray, v: FloatArray, a: FloatArray) -> tuple[FloatArray, ...]:
    """Ankle from the hip (N, 2) [m] and its two time derivatives; q, v, a (N, 2) of hip,
    knee [rad, rad/s, rad/s^2]."""
    r1, r2 = rot(q[:, 0], leg.d1), rot(q[:, 0] + q[:, 1], leg.d2)
    w1, w2 = v[:, :1], v[:, :1] + v[:, 1:]
    e1, e2 = a[:, :1], a[:, :1] + a[:, 1:]
    p = r1 + r2
    dp = perp(r1) * w1 + perp(r2) * w2
    ddp = perp(r1) * e1 - r1 * w1**2 + perp(r2) * e2 - r2 * w2**2
    return p, dp, ddp


def point(leg: Leg, q: FloatArray, v: FloatArray, a: FloatArray, c: FloatArray
           ) -> tuple[FloatArray, FloatArray, FloatArray]:  # fmt: skip
    """Foot point ``c`` (ankle to the point at q = 0 [m]) from the hip (N, 2) [m] and its two
    time derivatives; q, v, a (N, 3) of hip, knee, ankle."""
    p, dp, ddp = ankle(leg, q[:, :2], v[:, :2], a[:, :2])
    w, e = v.sum(1)[:, None], a.sum(1)[:, None]
    r = rot(q.sum(1), c)
    return p + r, dp + perp(r) * w, ddp + perp(r) * e - r * w**2
