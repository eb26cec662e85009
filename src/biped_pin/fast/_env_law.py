"""The environment's parameters as the compiled environment kernel reads them
(:class:`EnvLaw`, :func:`env_law`): the mapping of :func:`biped_pin.environment.environment_forces`
(contact points on their bodies, support and guidance on the root, resistance on the legs by the
roles' signs and offsets) in arrays and numbers, for :mod:`biped_pin.fast._env_loop`.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numba import njit

from biped_pin.environment import Environment, Scenario
from biped_pin.fast import kernel as kn
from biped_pin.model.joint_map import JOINT_KINDS, SIDES

__all__ = ["EnvLaw", "env_law", "feedforward", "with_schedule"]


class EnvLaw(NamedTuple):
    """Controller and environment of a run, read by field by :mod:`~biped_pin.fast._env_loop`.

    Controller: ``legs`` (6,) scenario indices of ``bm.joint_names``, ``kind`` (kernel law
    code), ``kp``, ``kv`` (6, 6), ``lim`` (6,) [N m]. Contact (empty arrays: none): body
    ``cbody``, point ``cpoint`` (y, z) [m] in the body frame, ``cstiff``, foot ``cside`` (index
    in ``SIDES``), ``claw`` = (exponent, dissipation, mu_s, mu_d, mu_v, v_t), belt surface
    velocity ``belt`` [m/s], ``ground`` z [m]. Support at coordinate ``iz`` (-1: none):
    ``lift0`` = fraction x weight [N], ``sk`` [N/m], ``zref`` [m]; guidance at ``iy``: ``gk``
    [N/m], ``gd`` [N s/m]. Passive legs ``pidx``, ``psign``, ``poff`` (P, 3) (hip, knee,
    ankle), ``pscale``; friction on ``fidx`` (``fvisc``, ``fcoul``, ``feps``); spasticity on
    ``sidx`` with role signs ``ssign`` (``sgain``, ``sthr``, ``sdir``). ``stance``: add the
    stance feedforward -J_legs^T F (:func:`biped_pin.control.laws.stance_feedforward`);
    ``groot``: the body the legs hang from (-1: the world), whose tilt the controller's
    legs-only g takes out. ``fft`` (K, 2, 6), ``ffh`` [s]: the law's feedforward schedule
    (:class:`biped_pin.control.feedforward.FeedforwardTable`: per leg joint the stance
    feedforward's weight and the inertial torque [N m], sampled every ``ffh``; K = 0: none,
    weight 1), read by :func:`feedforward`."""

    legs: np.ndarray
    kind: int
    kp: np.ndarray
    kv: np.ndarray
    lim: np.ndarray
    cbody: np.ndarray
    cpoint: np.ndarray
    cstiff: np.ndarray
    cside: np.ndarray
    claw: np.ndarray
    belt: float
    ground: float
    iz: int
    lift0: float
    sk: float
    zref: float
    iy: int
    gk: float
    gd: float
    pidx: np.ndarray
    psign: np.ndarray
    poff: np.ndarray
    pscale: float
    fidx: np.ndarray
    fvisc: float
    fcoul: float
    feps: float
    sidx: np.ndarray
    ssign: np.ndarray
    sgain: float
    sthr: float
    sdir: int
    stance: float
    gbase: int
    gweight: float
    fft: np.ndarray
    ffh: float


def _ints(values: Any, shape: tuple[int, ...] = (-1,)) -> np.ndarray:
    return np.array(values, dtype=np.int64).reshape(shape)


def _floats(values: Any, shape: tuple[int, ...] = (-1,)) -> np.ndarray:
    return np.array(values, dtype=float).reshape(shape)


def env_law(scn: Scenario, env: Environment, tree: Any, body_of: dict[int, int]) -> EnvLaw:
    """The environment's parameters as the kernel reads them (forces.py's mapping); ``tree``
    a :class:`~biped_pin.fast.environment.SagittalTree`, ``body_of`` its joint -> body map."""
    model, roles = scn.model, scn.bm.roles
    groot = tree.parent[scn.leg_indices[0]]
    cbody, cpoint, cstiff, cside = [], [], [], []
    claw = np.zeros(6)
    if env.contact is not None:
        law = env.contact
        for cp, f in zip(scn.contacts, scn.contact_frames, strict=True):
            frame = model.frames[f]
            cbody.append(body_of[int(frame.parentJoint)])
            cpoint.append(frame.placement.translation[1:])
            cstiff.append(law.stiffness_of(cp.kind))
            cside.append(SIDES.index(cp.side))
        claw = _floats([law.exponent, law.dissipation, law.mu_static, law.mu_dynamic,
                        law.mu_viscous, law.transition_velocity])  # fmt: skip
    iz = scn.index("pelvis_z") if "pelvis_z" in scn.root_names else -1
    iy = scn.index("pelvis_y") if "pelvis_y" in scn.root_names else -1
    sup, gui = env.support, env.guidance
    pidx, psign, poff = [], [], []
    if env.passive is not None:
        for side in SIDES:
            names = [f"{side}_{k}" for k in JOINT_KINDS]
            if all(r in roles for r in names):
                pidx.append([scn.index(r) for r in names])
                psign.append([roles[r].sign for r in names])
                poff.append([roles[r].offset for r in names])
    fr, sp = env.friction, env.spasticity
    fidx = [scn.index(r.joint) for r in roles.values()] if fr is not None else []
    sidx = [scn.index(r) for r in sp.joints] if sp is not None else []
    ssign = [roles[r].sign for r in sp.joints] if sp is not None else []
    nl = len(scn.bm.joint_names)
    return EnvLaw(
        legs=_ints(scn.leg_indices), kind=kn.PD, kp=np.zeros((nl, nl)), kv=np.zeros((nl, nl)),
        lim=np.full(nl, np.inf), cbody=_ints(cbody), cpoint=_floats(cpoint, (-1, 2)),
        cstiff=_floats(cstiff), cside=_ints(cside), claw=claw, belt=-float(env.belt_speed),
        ground=float(scn.ground_z), iz=int(iz), iy=int(iy),
        lift0=0.0 if sup is None else float(sup.fraction * scn.weight),
        sk=0.0 if sup is None else float(sup.stiffness),
        zref=0.0 if sup is None else float(sup.z_ref),
        gk=0.0 if gui is None else float(gui.stiffness),
        gd=0.0 if gui is None else float(gui.damping),
        pidx=_ints(pidx, (-1, 3)), psign=_floats(psign, (-1, 3)), poff=_floats(poff, (-1, 3)),
        pscale=0.0 if env.passive is None else float(env.passive.scale),
        fidx=_ints(fidx), fvisc=0.0 if fr is None else float(fr.viscous),
        fcoul=0.0 if fr is None else float(fr.coulomb), feps=1.0 if fr is None else fr.v_eps,
        sidx=_ints(sidx), ssign=_floats(ssign), sgain=0.0 if sp is None else float(sp.gain),
        sthr=0.0 if sp is None else float(sp.threshold),
        sdir=0 if sp is None else int(sp.direction_code), stance=0.0,
        gbase=max(int(groot), 0), gweight=1.0 if groot >= 0 else 0.0,
        fft=np.zeros((0, 2, nl)), ffh=1.0,
    )  # fmt: skip


def with_schedule(law: EnvLaw, table: Any) -> EnvLaw:
    """``law`` with the feedforward schedule ``table`` (a :class:`~biped_pin.control.
    feedforward.FeedforwardTable`, None: none)."""
    if table is None:
        return law
    return law._replace(fft=np.ascontiguousarray(table.values, dtype=float).copy(),
                        ffh=float(table.step))  # fmt: skip


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def feedforward(fft, ffh, t, i):  # pragma: no cover - compiled
    """(stance weight [-], inertial torque [N m]) of leg joint ``i`` at t [s]: the schedule
    interpolated linearly, as :meth:`biped_pin.control.feedforward.FeedforwardTable.at`
    (weight 1 and no torque without one)."""
    n = fft.shape[0]
    if n == 0:
        return 1.0, 0.0
    u = t / ffh
    k = min(max(math.floor(u), 0), n - 2)
    f = min(max(u - k, 0.0), 1.0)
    w = fft[k, 0, i] + f * (fft[k + 1, 0, i] - fft[k, 0, i])
    tau = fft[k, 1, i] + f * (fft[k + 1, 1, i] - fft[k, 1, i])
    return w, tau
