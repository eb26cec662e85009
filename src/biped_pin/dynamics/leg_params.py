"""The physical parameters of one leg of the paper's closed-form model, checked, and read from
a loaded model (:meth:`LegParams.from_model`); the model itself is :mod:`.paper`."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from biped_pin._checks import is_finite
from biped_pin.errors import ConfigError, ModelError
from biped_pin.model.joint_map import JOINT_KINDS, SIDES

__all__ = ["LegParams"]

_TIP_FRAMES = ("{side}_mtp", "{side}_toe", "{side}_foot_tip", "{side}_toe_tip", "{side}_tip")
_PLANAR_TOL = 1e-9
_MAX_PARAM = 1e50  # products of three parameters stay far below the float range


@dataclass(frozen=True)
class LegParams:
    """Physical parameters of one leg.

    Lengths ``l1 l2 l3`` [m] (hip-knee, knee-ankle, ankle-foot tip), COM distances ``lc1 lc2 lc3``
    [m] from the proximal joint (``0 <= lc_i <= l_i``), masses ``m1 m2 m3`` [kg], inertias
    ``I1 I2 I3`` [kg m^2] about the COM about the joint axis, gravity ``g`` [m/s^2] (>= 0) and
    ``armature`` [kg m^2], three values added to the diagonal of M. Each link needs inertia about
    its joint (``I_i + m_i lc_i^2 + armature_i > 0``), which makes M positive definite.
    """

    l1: float
    l2: float
    l3: float
    lc1: float
    lc2: float
    lc3: float
    m1: float
    m2: float
    m3: float
    I1: float
    I2: float
    I3: float
    g: float = 9.81
    armature: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "armature":
                continue
            v = getattr(self, f.name)
            if not isinstance(v, int | float) or not is_finite(v):
                raise ConfigError(f"LegParams.{f.name} = {v!r} must be a finite number")
            if abs(v) > _MAX_PARAM:
                raise ConfigError(
                    f"LegParams.{f.name} = {v:g} is unphysically large (the closed "
                    f"form overflows); give SI values below {_MAX_PARAM:g}"
                )
            object.__setattr__(self, f.name, float(v))
        for name in ("l1", "l2", "l3", "m1", "m2", "m3", "I1", "I2", "I3", "g"):
            v, strict = getattr(self, name), name[0] in "lm"
            if v < 0.0 or (strict and v == 0.0):
                raise ConfigError(f"LegParams.{name} = {v!r} must be {'>' if strict else '>='} 0")
        for i in (1, 2, 3):
            lc, ln = getattr(self, f"lc{i}"), getattr(self, f"l{i}")
            if not 0.0 <= lc <= ln:
                raise ConfigError(f"LegParams.lc{i} = {lc!r} must lie in [0, l{i} = {ln!r}] m")
        arm = tuple(self.armature)
        if len(arm) != 3 or not all(
            isinstance(a, int | float) and is_finite(a) and a >= 0 for a in arm
        ):
            raise ConfigError(
                f"LegParams.armature = {self.armature!r} must be three finite values >= 0"
            )
        object.__setattr__(self, "armature", tuple(float(a) for a in arm))
        for i in (1, 2, 3):  # J_i > 0 for every link makes M positive definite for all theta
            j = getattr(self, f"I{i}") + getattr(self, f"m{i}") * getattr(self, f"lc{i}") ** 2
            if j + self.armature[i - 1] <= 0.0:
                raise ConfigError(
                    f"LegParams: link {i} has no inertia about its joint (I{i} = 0, lc{i} = 0, "
                    "no armature): M would be singular"
                )

    @classmethod
    def from_model(cls, bm: Any, side: str) -> LegParams:
        """Extract one leg's parameters from a loaded model (``bm.model``, ``bm.roles``).

        ``side`` is ``"right"`` or ``"left"``. The geometry is read at ``q = 0`` from
        ``model.jointPlacements`` / ``model.inertias`` through forward kinematics; ``l3`` comes
        from the first foot-tip frame present on the foot's line (``<side>_mtp``: the shipped
        biped's metatarsal head, the end of Winter's foot segment; else ``<side>_toe`` ...),
        else ``2 lc3``. Raises
        :class:`ModelError` if the chain is not a fixed-hip planar chain about +x hanging
        along -z with each COM on its link line (tolerance 1e-9 m). The closed-form angles are
        ``q[bm.roles[<side>_<joint>].index]``; the roles' anatomical sign/offset do not enter.
        """
        import pinocchio as pin

        if side not in SIDES:
            raise ConfigError(f"side = {side!r} must be 'right' or 'left'")
        model = bm.model
        names = [f"{side}_{j}" for j in JOINT_KINDS]
        missing = [n for n in names if n not in bm.roles]
        if missing:
            raise ModelError(f"joint roles {missing} missing from the model's joint map")
        jids = [model.getJointId(bm.roles[n].joint) for n in names]
        for n, jid in zip(names, jids, strict=True):
            if jid >= model.njoints or model.joints[jid].nv != 1:
                raise ModelError(f"role {n!r}: joint {bm.roles[n].joint!r} is not a 1-dof joint")
        if model.parents[jids[0]] != 0:
            raise ModelError(f"{names[0]}: the closed form needs the hip fixed to the universe")
        for k in (1, 2):
            if model.parents[jids[k]] != jids[k - 1]:
                raise ModelError(f"{names[k]}: its parent joint is not {names[k - 1]}")
        data = model.createData()
        pin.computeJointJacobians(model, data, pin.neutral(model))
        pin.updateFramePlacements(model, data)
        origins, axes = [], []
        for n, jid in zip(names, jids, strict=True):
            jac = pin.getJointJacobian(model, data, jid, pin.ReferenceFrame.WORLD)
            axis = jac[3:, model.joints[jid].idx_v]
            if np.linalg.norm(axis - (1.0, 0.0, 0.0)) > _PLANAR_TOL:
                raise ModelError(f"{n}: joint axis {axis} in the base frame is not +x")
            axes.append(axis)
            origins.append(data.oMi[jid].translation.copy())
        fnames = (t.format(side=side) for t in _TIP_FRAMES)
        fname = next((n for n in fnames if model.existFrame(n)), None)
        tip = None
        if fname is not None:
            fid = model.getFrameId(fname)
            if model.frames[fid].parentJoint != jids[2]:
                raise ModelError(f"frame {fname!r} is not attached to {names[2]}")
            tip = data.oMf[fid].translation.copy()
        links = ("thigh", "shank", "foot")
        ends = [origins[1], origins[2], tip]
        vals: dict[str, float] = {}
        down = np.array([0.0, 0.0, -1.0])
        for i, (jid, start, end) in enumerate(zip(jids, origins, ends, strict=True), 1):
            inertia = model.inertias[jid]
            com = data.oMi[jid].act(inertia.lever)
            rel = com - start
            lc = float(rel @ down)
            if end is not None:
                seg = end - start
                length = float(np.linalg.norm(seg))
                dev = float(np.linalg.norm(seg - length * down))
                if dev > _PLANAR_TOL:
                    raise ModelError(
                        f"{side} {links[i - 1]}: link line deviates {dev:.3e} m from hanging "
                        "along -z at q = 0 (chain not planar / not straight)"
                    )
            else:
                length = 2.0 * lc
            dev = float(np.linalg.norm(rel - lc * down))
            if dev > _PLANAR_TOL:
                raise ModelError(
                    f"{side} {links[i - 1]}: COM lies {dev:.3e} m off the link line; "
                    "the closed form does not apply"
                )
            rot = data.oMi[jid].rotation
            vals[f"l{i}"] = length
            vals[f"lc{i}"] = lc
            vals[f"m{i}"] = float(inertia.mass)
            vals[f"I{i}"] = float(axes[i - 1] @ rot @ inertia.inertia @ rot.T @ axes[i - 1])
        grav = np.asarray(model.gravity.linear, dtype=float)
        if np.linalg.norm(grav[:2]) > _PLANAR_TOL or grav[2] > 0:
            raise ModelError(f"model gravity {grav} is not along -z")
        arm = tuple(float(model.armature[model.joints[j].idx_v]) for j in jids)
        try:
            return cls(**vals, g=float(-grav[2]), armature=(arm[0], arm[1], arm[2]))
        except ConfigError as exc:  # e.g. a COM above its joint: the model, not the user, is wrong
            raise ModelError(f"{side} leg of the model: {exc}") from exc
