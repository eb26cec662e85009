"""The paper's closed-form leg model (eq. 1-26), corrected, plus the entries exactly as printed.

One leg of "Simulator Based on a Simple Biped System" (Research in Computing Science 80, 2014):
a planar 3-link chain (thigh, shank, foot) hanging from a fixed hip, revolute joints about the
base x axis, ``theta = 0`` hanging straight down, positive angles about +x. Link i: length
``l_i`` [m], mass ``m_i`` [kg], COM at ``lc_i`` [m] from its proximal joint on the link line,
inertia ``I_i`` [kg m^2] about its COM about the joint axis; gravity ``g`` [m/s^2] along -z.

``M ddtheta + C dtheta + g = tau`` with ``C`` from the Christoffel symbols of the first kind
(``Mdot - 2 C`` skew-symmetric). Potential energy is zero at the hip: ``U = g sum_i m_i z_ci``,
``z_ci <= 0`` the height of COM i. Joint ``armature`` [kg m^2] is added to ``M_ii`` everywhere
(M, K, both dynamics, and the printed M, so comparisons isolate the printed errors); C and g do
not change. Angles are the model coordinates ``q`` of the shipped URDF (not anatomical angles).
Every function takes the leg's :class:`LegParams` first, then the state, as
:mod:`biped_pin.dynamics.rigid_body` takes the model first (``mass_matrix(p, theta)`` beside
``mass_matrix(bm, q)``), and a leading batch axis (``theta`` of shape ``(..., 3)``); the left
leg uses the same equations (theta4..6, ``x = -L``), :func:`biped` stacks both. ``printed_*``
reproduce eq. 9-26 with their typos: see ``docs/paper_errata.md``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from biped_pin.errors import ConfigError, ModelError

__all__ = [
    "BipedTerms",
    "LegParams",
    "LegPoints",
    "biped",
    "coriolis_matrix",
    "dh_transforms",
    "forward_dynamics",
    "forward_kinematics",
    "gravity",
    "inverse_dynamics",
    "kinetic_energy",
    "mass_matrix",
    "potential_energy",
    "printed_coriolis_matrix",
    "printed_gravity",
    "printed_mass_matrix",
]

Array = NDArray[np.float64]
_TIP_FRAMES = ("{side}_mtp", "{side}_toe", "{side}_foot_tip", "{side}_toe_tip", "{side}_tip")
_PLANAR_TOL = 1e-9
_MAX_PARAM = 1e50  # products of three parameters stay far below the float range


def _finite(v: float) -> bool:
    try:
        return math.isfinite(v)
    except OverflowError:  # an int beyond the float range
        return False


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
            if isinstance(v, bool) or not isinstance(v, int | float) or not _finite(v):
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
            isinstance(a, int | float) and not isinstance(a, bool) and math.isfinite(a) and a >= 0
            for a in arm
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

        if side not in ("right", "left"):
            raise ConfigError(f"side = {side!r} must be 'right' or 'left'")
        model = bm.model
        names = [f"{side}_{j}" for j in ("hip", "knee", "ankle")]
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


@dataclass(frozen=True)
class LegPoints:
    """Leg points in the leg plane, ``(..., 2)`` arrays of (y, z) [m] relative to the hip."""

    knee: Array
    ankle: Array
    toe: Array  # the end of the foot's line (l3 from the ankle): the shipped biped's mtp frame
    com1: Array
    com2: Array
    com3: Array
    com: Array  # COM of the whole leg


@dataclass(frozen=True)
class BipedTerms:
    """Both legs stacked (right then left): ``M`` (..., 6, 6), ``C`` (..., 6, 6), ``g`` (..., 6)."""

    M: Array
    C: Array
    g: Array


def _vec3(x: ArrayLike, name: str) -> Array:
    a = np.asarray(x, dtype=float)
    if a.ndim == 0 or a.shape[-1] != 3:
        raise ConfigError(f"{name} must have shape (..., 3), got {a.shape}")
    return a


def _coeffs(p: LegParams) -> tuple[float, ...]:
    a1 = p.m1 * p.lc1**2 + (p.m2 + p.m3) * p.l1**2 + p.I1
    a2 = p.m2 * p.lc2**2 + p.m3 * p.l2**2 + p.I2
    a3 = p.m3 * p.lc3**2 + p.I3
    A = p.l1 * (p.m2 * p.lc2 + p.m3 * p.l2)
    B = p.m3 * p.lc3 * p.l2
    D = p.m3 * p.lc3 * p.l1
    return a1 + a2 + a3, a2 + a3, a3, A, B, D


def _mat(rows: Sequence[Sequence[Array | float]], like: Array) -> Array:
    z = np.zeros(like.shape[:-1])
    return np.stack([np.stack([z + e for e in r], axis=-1) for r in rows], axis=-2)


def mass_matrix(p: LegParams, theta: ArrayLike) -> Array:
    """Inertia matrix M(theta) [kg m^2], shape (..., 3, 3), armature included."""
    th = _vec3(theta, "theta")
    k0, k1, k2, A, B, D = _coeffs(p)
    c2, c3, c23 = np.cos(th[..., 1]), np.cos(th[..., 2]), np.cos(th[..., 1] + th[..., 2])
    m11 = k0 + 2 * A * c2 + 2 * B * c3 + 2 * D * c23
    m12 = k1 + A * c2 + 2 * B * c3 + D * c23
    m13 = k2 + B * c3 + D * c23
    m22 = k1 + 2 * B * c3
    m23 = k2 + B * c3
    return _mat([[m11, m12, m13], [m12, m22, m23], [m13, m23, k2]], th) + np.diag(p.armature)


def coriolis_matrix(p: LegParams, theta: ArrayLike, dtheta: ArrayLike) -> Array:
    """Coriolis/centrifugal matrix C(theta, dtheta) [kg m^2/s] from Christoffel symbols.

    ``C_kj = sum_i 1/2 (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) dq_i``; ``Mdot - 2 C`` is skew.
    """
    th, dth = np.broadcast_arrays(_vec3(theta, "theta"), _vec3(dtheta, "dtheta"))
    _, _, _, A, B, D = _coeffs(p)
    s2, s3, s23 = np.sin(th[..., 1]), np.sin(th[..., 2]), np.sin(th[..., 1] + th[..., 2])
    d1, d2, d3 = dth[..., 0], dth[..., 1], dth[..., 2]
    h2 = A * s2 + D * s23  # -dM12/dq2
    h3 = B * s3 + D * s23  # -dM13/dq3
    b3 = B * s3
    rows = [
        [-h2 * d2 - h3 * d3, -h2 * (d1 + d2) - h3 * d3, -h3 * (d1 + d2 + d3)],
        [h2 * d1 - b3 * d3, -b3 * d3, -b3 * (d1 + d2 + d3)],
        [h3 * d1 + b3 * d2, b3 * (d1 + d2), 0.0],
    ]
    return _mat(rows, th)


def gravity(p: LegParams, theta: ArrayLike) -> Array:
    """Gravity torque vector g(theta) = dU/dtheta [N m], shape (..., 3)."""
    th = _vec3(theta, "theta")
    a = np.cumsum(th, axis=-1)
    b1 = p.m1 * p.lc1 + (p.m2 + p.m3) * p.l1
    b2 = p.m2 * p.lc2 + p.m3 * p.l2
    b3 = p.m3 * p.lc3
    t = np.stack([b1 * np.sin(a[..., 0]), b2 * np.sin(a[..., 1]), b3 * np.sin(a[..., 2])], -1)
    return p.g * np.cumsum(t[..., ::-1], axis=-1)[..., ::-1]


def inverse_dynamics(
    p: LegParams, theta: ArrayLike, dtheta: ArrayLike, ddtheta: ArrayLike
) -> Array:
    """Joint torques tau = M ddtheta + C dtheta + g [N m], shape (..., 3)."""
    dd = _vec3(ddtheta, "ddtheta")
    dth = _vec3(dtheta, "dtheta")
    M = mass_matrix(p, theta)
    C = coriolis_matrix(p, theta, dtheta)
    return (
        np.einsum("...ij,...j->...i", M, dd)
        + np.einsum("...ij,...j->...i", C, dth)
        + gravity(p, theta)
    )


def forward_dynamics(p: LegParams, theta: ArrayLike, dtheta: ArrayLike, tau: ArrayLike) -> Array:
    """Joint accelerations ddtheta = M^-1 (tau - C dtheta - g) [rad/s^2], shape (..., 3)."""
    bias = inverse_dynamics(p, theta, dtheta, np.zeros(3))
    rhs = _vec3(tau, "tau") - bias
    M = np.broadcast_to(mass_matrix(p, theta), (*rhs.shape, 3))
    return np.asarray(np.linalg.solve(M, rhs[..., None])[..., 0], dtype=float)


def kinetic_energy(p: LegParams, theta: ArrayLike, dtheta: ArrayLike) -> Array:
    """Kinetic energy K = 1/2 dtheta^T M dtheta [J] (armature included), shape (...)."""
    dth = _vec3(dtheta, "dtheta")
    return np.asarray(0.5 * np.einsum("...i,...ij,...j->...", dth, mass_matrix(p, theta), dth))


def potential_energy(p: LegParams, theta: ArrayLike) -> Array:
    """Potential energy U = g sum m_i z_ci [J], zero at the hip (U <= 0 hanging), shape (...)."""
    pts = forward_kinematics(p, theta)
    z = p.m1 * pts.com1[..., 1] + p.m2 * pts.com2[..., 1] + p.m3 * pts.com3[..., 1]
    return np.asarray(p.g * z, dtype=float)


def forward_kinematics(p: LegParams, theta: ArrayLike) -> LegPoints:
    """Knee, ankle, toe and COM positions (y, z) [m] relative to the hip, in the leg plane."""
    th = _vec3(theta, "theta")
    a = np.cumsum(th, axis=-1)
    u = np.stack([np.sin(a), -np.cos(a)], axis=-1)  # (..., 3, 2) link directions
    knee = p.l1 * u[..., 0, :]
    ankle = knee + p.l2 * u[..., 1, :]
    toe = ankle + p.l3 * u[..., 2, :]
    com1 = p.lc1 * u[..., 0, :]
    com2 = knee + p.lc2 * u[..., 1, :]
    com3 = ankle + p.lc3 * u[..., 2, :]
    com = (p.m1 * com1 + p.m2 * com2 + p.m3 * com3) / (p.m1 + p.m2 + p.m3)
    return LegPoints(knee, ankle, toe, com1, com2, com3, com)


def dh_transforms(p: LegParams, theta: ArrayLike, L: float) -> tuple[Array, Array, Array, Array]:
    """Homogeneous transforms BA0..BA3 of eq. 1-4 [m], each (..., 4, 4), leg at x = L.

    Frame i's x axis runs along link i, its z axis is the joint axis (base x); BA_i maps
    frame-i coordinates to base coordinates: ``BA_i = BA0 Rz(theta_1+..+theta_i) Tx(.)``.
    Use ``L = +L`` for the right leg and ``-L`` for the left one.
    """
    th = _vec3(theta, "theta")
    a = np.cumsum(th, axis=-1)
    y = zz = z = np.zeros(th.shape[:-1])
    one = z + 1.0
    out = [_mat([[0, 0, 1, L], [0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1]], th)]
    for i, ln in enumerate((p.l1, p.l2, p.l3)):
        s, c = np.sin(a[..., i]), np.cos(a[..., i])
        y, zz = y + ln * s, zz - ln * c
        out.append(_mat([[z, z, one, L], [s, c, z, y], [-c, s, z, zz], [z, z, z, one]], th))
    return out[0], out[1], out[2], out[3]


def biped(
    right: LegParams, q: ArrayLike, dq: ArrayLike, left: LegParams | None = None
) -> BipedTerms:
    """Stack both legs block-diagonally; ``q``, ``dq`` (..., 6) = (right theta1..3, left 4..6)."""
    qa, dqa = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
    if qa.ndim == 0 or qa.shape[-1] != 6 or dqa.ndim == 0 or dqa.shape[-1] != 6:
        raise ConfigError(f"q and dq must have shape (..., 6), got {qa.shape} and {dqa.shape}")
    qa, dqa = np.broadcast_arrays(qa, dqa)
    lp = right if left is None else left
    M = np.zeros((*qa.shape, 6))
    C = np.zeros((*qa.shape, 6))
    g = np.zeros(qa.shape)
    for sl, par in ((slice(0, 3), right), (slice(3, 6), lp)):
        M[..., sl, sl] = mass_matrix(par, qa[..., sl])
        C[..., sl, sl] = coriolis_matrix(par, qa[..., sl], dqa[..., sl])
        g[..., sl] = gravity(par, qa[..., sl])
    return BipedTerms(M, C, g)


def printed_mass_matrix(p: LegParams, theta: ArrayLike) -> Array:
    """M(theta) of eq. 9-14 exactly as printed (typos kept), armature added [kg m^2]."""
    th = _vec3(theta, "theta")
    l1, l2, lc1, lc2, lc3 = p.l1, p.l2, p.lc1, p.lc2, p.lc3
    m1, m2, m3, I1, I2, I3 = p.m1, p.m2, p.m3, p.I1, p.I2, p.I3
    c2, c3, c23 = np.cos(th[..., 1]), np.cos(th[..., 2]), np.cos(th[..., 1] + th[..., 2])
    m11 = (
        m1 * lc1**2 + m2 * l1**2 + m3 * l1**2 + m2 * lc2**2 + m3 * l2**2
        + 2 * (m2 * lc2 * l1 + m3 * l2 * l1) * c2
        + m3 * lc3**2 + 2 * m3 * lc3 * l2 * c3 + 2 * m3 * lc2 * l1 * c23 + I1 + I2 + I3
    )  # fmt: skip
    m12 = (
        m2 * lc2 + m3 * l2**2 + (m2 * lc2 * l1 + m3 * l2 * l1) * c2 + 2 * m3 * lc3 * l2 * c3
        + m3 * lc3 * l1 * c23 + m3 * lc3**2 + I2 + I3
    )  # fmt: skip
    m13 = m3 * lc3**2 + m3 * lc3 * l2 * c3 + m3 * lc3 * l1 * c23 + I3
    m22 = m2 * lc2**2 + m3 * l2**2 + m3 * lc3**2 + 2 * m3 * lc3 * l2 * c3 + I2 + I3
    m23 = m3 * lc3**2 + m3 * lc3 * l2 * c3 + I3
    m33 = m3 * lc3**2 + I3
    return _mat([[m11, m12, m13], [m12, m22, m23], [m13, m23, m33]], th) + np.diag(p.armature)


def printed_coriolis_matrix(p: LegParams, theta: ArrayLike, dtheta: ArrayLike) -> Array:
    """C(theta, dtheta) of eq. 15-23 exactly as printed (typos kept) [kg m^2/s]."""
    th, dth = np.broadcast_arrays(_vec3(theta, "theta"), _vec3(dtheta, "dtheta"))
    l1, l2, lc2, lc3, m2, m3 = p.l1, p.l2, p.lc2, p.lc3, p.m2, p.m3
    s2, s3, s23 = np.sin(th[..., 1]), np.sin(th[..., 2]), np.sin(th[..., 1] + th[..., 2])
    d1, d2, d3 = dth[..., 0], dth[..., 1], dth[..., 2]
    c11 = (
        -2 * (m2 * lc2 * l1 + m3 * l2 * l1) * s2 * d2 - 2 * m3 * lc3 * l2 * s3 * d3
        + 2 * m3 * lc3 * l1 * s23 * (d2 + d3)
    )  # fmt: skip
    c12 = -2 * m3 * lc3 * l2 * s3 * d3 - m3 * lc3 * l1 * s23 * (d2 + d3)
    c13 = -m3 * lc3 * l2 * s3 * d3 - m3 * lc3 * l1 * s23 * (d2 + d3)
    c21 = (
        (m2 * lc2 + m3 * l2) * l1 * s2 * d1 + m3 * lc3 * l1 * s23 * d1 - 2 * m3 * lc3 * l2 * s3 * d3
    )
    c22 = -2 * m3 * lc3 * l2 * s3 * d3
    c23 = -m3 * lc3 * l2 * s3 * d3
    c31 = m3 * lc3 * l2 * s3 * d1 + 2 * m3 * lc3 * l2 * s3 * d2 + m3 * lc3 * l1 * s23 * d1
    c32 = m3 * lc3 * l2 * s3 * d2
    return _mat([[c11, c12, c13], [c21, c22, c23], [c31, c32, 0.0]], th)


def printed_gravity(p: LegParams, theta: ArrayLike) -> Array:
    """g(theta) of eq. 24-26 exactly as printed (g1 lacks the factor g); mixed units."""
    th = _vec3(theta, "theta")
    s1, s12, s123 = (np.sin(x) for x in np.moveaxis(np.cumsum(th, axis=-1), -1, 0))
    b2 = p.m2 * p.lc2 + p.m3 * p.l2
    b3 = p.m3 * p.lc3
    g1 = (p.m1 * p.lc1 + p.m2 * p.l1 + p.m3 * p.l1) * s1 + b2 * s12 + b3 * s123
    g2 = b2 * p.g * s12 + b3 * p.g * s123
    g3 = b3 * p.g * s123
    return np.stack([g1, g2, g3], axis=-1)
