"""Compiled environment runs: the scenario's planar dynamics with contact, support and
resistance, verified against Pinocchio, integrated by RK4 in numba.

:func:`try_environment` turns a :class:`~biped_pin.environment.Scenario` (pelvis ``fixed``,
``treadmill`` or ``planar``) and an :class:`~biped_pin.environment.Environment` into the
kernel's inputs: the scenario's tree in planar (sagittal) form (:class:`SagittalTree`, the
planar ABA of :mod:`biped_pin.fast._sagittal`) and the environment's parameters
(:class:`EnvLaw`). Before first use it checks, at seeded random states with the feet in
contact, that the compiled accelerations equal ``pin.aba(scn.model, q, v, tau +
environment_forces(scn, env, q, v).total)`` and the ground reactions and support force
equal :func:`~biped_pin.environment.environment_forces`' (gap < :data:`TOL`); the result is
cached by the model's content and the environment's settings. :func:`run` integrates the
closed loop (PD + gravity or PD on the leg joints, torque limits, continuous control, RK4)
and records the state, the leg torques, the reference and the ground reaction per foot at
every ``every``-th step (:mod:`biped_pin.fast._env_loop`).

The planar form is exact for these scenarios: every joint turns about the world x axis or
slides in the y-z plane, gravity lies in that plane, and the contact forces (F_y, F_z) too.
A model with any other joint is refused with the reason (e.g. talos' full legs).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from biped_pin.environment import Environment, Scenario, environment_forces
from biped_pin.fast import _env_loop
from biped_pin.fast import kernel as kn
from biped_pin.fast._cache import content_key, new_cache
from biped_pin.fast._sagittal import REVOLUTE, SLIDE_Y, SLIDE_Z
from biped_pin.fast.structs import Curve, Steps
from biped_pin.model.joint_map import SIDES

__all__ = [
    "TOL",
    "EnvKernel",
    "EnvLaw",
    "EnvRun",
    "SagittalTree",
    "accelerations",
    "run",
    "sagittal_tree",
    "try_environment",
]

TOL = 1e-9
"""Largest accepted relative gap between the compiled environment dynamics and Pinocchio's:
|a - a_pin| <= TOL (1 + |a_pin|) [m/s^2, rad/s^2], same for the GRF [N] and support [N]."""

_KINDS = {"JointModelRX": REVOLUTE, "JointModelPY": SLIDE_Y, "JointModelPZ": SLIDE_Z}
_N_CHECK = 24
_CACHE: dict[bytes, tuple[EnvKernel | None, str]] = new_cache("environment")


class SagittalTree(NamedTuple):
    """The scenario's bodies in the y-z plane (conventions of :mod:`biped_pin.fast._sagittal`),
    one per coordinate (a composite root joint gives massless bodies but its last): ``parent``
    (n,) or -1, ``kind`` (n,) REVOLUTE / SLIDE_Y / SLIDE_Z, placement angle ``ct``, ``st``
    (n,) and origin ``r`` (n, 2) [m] in the parent frame, planar inertia ``inertia`` (n, 3, 3)
    [kg m^2, kg m, kg] at the body frame, ``armature`` (n,) [kg m^2], planar ``gravity`` (3,)
    = (0, g_y, g_z) [m/s^2], body ``mass`` (n,) [kg] and centre of mass ``com`` (n, 2) [m]."""

    parent: np.ndarray
    kind: np.ndarray
    ct: np.ndarray
    st: np.ndarray
    r: np.ndarray
    inertia: np.ndarray
    armature: np.ndarray
    gravity: np.ndarray
    mass: np.ndarray
    com: np.ndarray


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
    legs-only g takes out."""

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


@dataclass(frozen=True, eq=False)
class EnvKernel:
    """A verified scenario + environment: the tree, the environment part of the law (gains
    zero until :meth:`with_law`), and the verification's largest relative gap."""

    tree: SagittalTree
    law: EnvLaw
    gap: float

    def with_law(
        self, kind: int, kp: np.ndarray, kv: np.ndarray, lim: np.ndarray, stance: bool = False
    ) -> EnvLaw:
        """The :class:`EnvLaw` with the controller ``kind`` (kernel code), gains (6, 6),
        torque limits (6,) [N m] (inf: none) and the stance feedforward on or off."""
        return self.law._replace(
            stance=1.0 if stance else 0.0,
            kind=int(kind),
            kp=np.array(kp, dtype=float),
            kv=np.array(kv, dtype=float),
            lim=np.array(lim, dtype=float),
        )


def _angle(rot: np.ndarray) -> float | None:
    """The angle of a rotation about x, or None for any other rotation."""
    if abs(rot[0, 0] - 1.0) > 1e-12 or np.max(np.abs(rot[0, 1:])) > 1e-12:
        return None
    if np.max(np.abs(rot[1:, 0])) > 1e-12:
        return None
    return math.atan2(rot[2, 1], rot[1, 1])


def sagittal_tree(model: Any) -> tuple[SagittalTree | None, dict[int, int], str]:
    """The planar form of a Pinocchio ``model`` (joints RX, PY, PZ or a composite of them,
    placements rotating about x, gravity in the y-z plane), the map joint id -> body index of
    its last body, and ``""``; else ``(None, {}, reason)``."""
    grav = np.asarray(model.gravity.linear, dtype=float)
    if abs(grav[0]) > 0.0:
        return None, {}, f"gravity {grav.tolist()} leaves the y-z plane"
    rows: list[tuple[int, int, float, float, float]] = []  # parent, kind, angle, ry, rz
    inertia: list[np.ndarray] = []
    mass: list[float] = []
    com: list[tuple[float, float]] = []
    body_of: dict[int, int] = {}
    for j in range(1, model.njoints):
        jm = model.joints[j]
        name = jm.shortname()
        if name == "JointModelComposite":
            sub = jm.extract()
            parts = list(zip([k.shortname() for k in sub.joints], sub.jointPlacements,
                             strict=True))  # fmt: skip
        else:
            parts = [(name, pin.SE3.Identity())]
        placement = model.jointPlacements[j]
        parent = body_of.get(int(model.parents[j]), -1)
        for k, (kind_name, local) in enumerate(parts):
            kind = _KINDS.get(kind_name)
            place = placement * local if k == 0 else local
            angle = _angle(place.rotation)
            if kind is None or angle is None:
                why = f"a {kind_name}" if kind is None else "placed with a rotation not about x"
                return None, {}, f"joint {model.names[j]!r} is {why}: not a sagittal-plane joint"
            if jm.idx_v + k != len(rows):
                return None, {}, f"joint {model.names[j]!r} is not stored in tree order"
            rows.append((parent, kind, angle, place.translation[1], place.translation[2]))
            parent = len(rows) - 1
            last = k == len(parts) - 1
            full = model.inertias[j].matrix() if last else np.zeros((6, 6))
            inertia.append(full[np.ix_([3, 1, 2], [3, 1, 2])])
            mass.append(float(model.inertias[j].mass) if last else 0.0)
            lever = model.inertias[j].lever if last else np.zeros(3)
            com.append((float(lever[1]), float(lever[2])))
        body_of[j] = len(rows) - 1
    if len(rows) != model.nv or model.nq != model.nv:
        return None, {}, f"nq = {model.nq}, nv = {model.nv}: not one coordinate per body"
    angles = np.array([r[2] for r in rows])
    tree = SagittalTree(
        parent=np.array([r[0] for r in rows], dtype=np.int64),
        kind=np.array([r[1] for r in rows], dtype=np.int64),
        ct=np.cos(angles),
        st=np.sin(angles),
        r=np.array([(r[3], r[4]) for r in rows], dtype=float).reshape(-1, 2),
        inertia=np.ascontiguousarray(np.array(inertia, dtype=float).reshape(-1, 3, 3)),
        armature=np.asarray(model.armature, dtype=float).copy(),
        gravity=np.array([0.0, grav[1], grav[2]]),
        mass=np.array(mass, dtype=float),
        com=np.array(com, dtype=float).reshape(-1, 2),
    )
    return tree, body_of, ""


def _ints(values: Any, shape: tuple[int, ...] = (-1,)) -> np.ndarray:
    return np.array(values, dtype=np.int64).reshape(shape)


def _floats(values: Any, shape: tuple[int, ...] = (-1,)) -> np.ndarray:
    return np.array(values, dtype=float).reshape(shape)


def _env_law(
    scn: Scenario, env: Environment, tree: SagittalTree, body_of: dict[int, int]
) -> EnvLaw:
    """The environment's parameters as the kernel reads them (forces.py's mapping)."""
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
            names = [f"{side}_{k}" for k in ("hip", "knee", "ankle")]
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
    )  # fmt: skip


def random_state(scn: Scenario, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A state near the stance pose with the feet about the belt: legs q_rest +- 0.3 rad,
    pelvis z in [-3, 1] cm (penetrating the belt by up to 3 cm), y +- 0.1 m, tilt +- 0.1
    rad; velocities +- 1 [m/s, rad/s]."""
    q = scn.q_from_legs(scn.bm.q_rest + rng.uniform(-0.3, 0.3, scn.bm.nq))
    for name, (lo, hi) in {"pelvis_z": (-0.03, 0.01), "pelvis_y": (-0.1, 0.1),
                           "pelvis_tilt": (-0.1, 0.1)}.items():  # fmt: skip
        if name in scn.root_names:
            q[scn.index(name)] = rng.uniform(lo, hi)
    return q, rng.uniform(-1.0, 1.0, scn.nv)


def _verify(scn: Scenario, env: Environment, ker: EnvKernel) -> float:
    """Largest relative gap of accelerations, GRF and support force against Pinocchio and
    :func:`environment_forces` at seeded random states (``tau`` +- 50 N m on every
    coordinate)."""
    rng = np.random.default_rng(20141023)
    worst = 0.0
    for _ in range(_N_CHECK):
        q, v = random_state(scn, rng)
        tau = rng.uniform(-50.0, 50.0, scn.nv)
        f = environment_forces(scn, env, q, v)
        theirs = pin.aba(scn.model, scn.data, q, v, tau + f.total)
        a, grf, lift, power = accelerations(ker, q, v, tau)
        gaps = [np.abs(a - theirs) / (1.0 + np.abs(theirs)), [abs(lift - f.support_force)]]
        gaps.append([abs(power - f.contact_power) / (1.0 + abs(f.contact_power))])
        for s, side in enumerate(SIDES):
            r = f.reactions.get(side)
            if r is not None:
                mine = grf[s]
                gaps.append(np.abs(mine[:2] - (r.fy, r.fz)) / (1.0 + abs(r.fz)))
                if r.fz > 0.0:
                    gaps.append([abs(mine[2] - r.cop_y)])
        worst = max(worst, max(float(np.max(g)) for g in gaps))
    return worst


def try_environment(scn: Scenario, env: Environment) -> tuple[EnvKernel | None, str]:
    """The verified kernel inputs of ``scn`` under ``env``, or ``(None, reason)``; cached by
    the Pinocchio model's content, the contact frames, the ground and the environment."""
    key = content_key(scn.model) + repr((scn.pelvis, scn.ground_z, scn.contact_frames,
                                         scn.body_mass, env)).encode()  # fmt: skip
    hit = _CACHE.get(key)
    if hit is not None:
        return hit
    tree, body_of, reason = sagittal_tree(scn.model)
    out: tuple[EnvKernel | None, str] = (None, reason)
    if tree is not None:
        ker = EnvKernel(tree, _env_law(scn, env, tree, body_of), 0.0)
        gap = _verify(scn, env, ker)
        if gap < TOL:
            out = (EnvKernel(ker.tree, ker.law, gap), "")
        else:
            out = (None, f"the compiled environment dynamics differ from Pinocchio by {gap:.3g}")
    _CACHE[key] = out
    return out


def accelerations(
    ker: EnvKernel, q: np.ndarray, v: np.ndarray, tau: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float, float]:
    """At (q, v) under the generalised actuator force ``tau`` (scenario order): the
    accelerations, the ground reaction per foot (2, 3) = (F_y [N], F_z [N], COP y [m]) in
    ``SIDES`` order, the support force [N] and the contact power [W]. Evaluated by the run's
    own compiled stage (:func:`biped_pin.fast._env_loop.accel`) with the gains zero."""
    n = ker.tree.parent.size
    out, grf = np.empty(n), np.zeros((2, _env_loop.N_GRF))
    still = Curve(np.array([0.0, 1.0]), np.zeros((1, 6, ker.law.legs.size)), False)  # unused
    ws = _env_loop.workspace(n, ker.law.cbody.shape[0])
    lift, power = _env_loop.accel(ker.tree, ker.law, still, np.array(q, dtype=float),
                                  np.array(v, dtype=float), np.array(tau, dtype=float), out,
                                  grf, ws)  # fmt: skip
    return out, grf, float(lift), float(power)


@dataclass(frozen=True, eq=False)
class EnvRun:
    """Output of :func:`run` at N recorded samples (scenario order for (N, nv) arrays):
    ``t`` [s], ``q``, ``v``, ``a``, ``tau`` (actuator torques on the leg coordinates, zero on
    the root), ``q_des``, ``v_des``, ``a_des`` (legs, zero on the root), ``grf`` (N, 2, 3) =
    (F_y, F_z [N], COP y [m]) per foot in ``SIDES`` order, ``support`` [N], ``kinetic``,
    ``potential``, contact ``elastic`` energy [J], cumulative ``work`` (N, 4) [J] of
    :data:`biped_pin.sim.environment_record.WORK_TERMS`; ``saturated`` counts per leg joint (bm
    order); ``failure`` (time [s], scenario coordinate) of a divergence or None; ``wall``
    [s]."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray
    q_des: np.ndarray
    v_des: np.ndarray
    a_des: np.ndarray
    grf: np.ndarray
    support: np.ndarray
    kinetic: np.ndarray
    potential: np.ndarray
    elastic: np.ndarray
    work: np.ndarray
    saturated: np.ndarray
    failure: tuple[float, int] | None
    wall: float


def run(
    ker: EnvKernel, law: EnvLaw, re: Curve, q0: np.ndarray, v0: np.ndarray, grid: Steps
) -> EnvRun:
    """Integrate ``grid.n_steps`` RK4 steps of ``grid.dt`` [s] from (q0, v0) (scenario order)
    under ``law`` (:meth:`EnvKernel.with_law`) tracking ``re`` on the legs (bm order);
    records every ``grid.every``-th step and the last."""
    n = ker.tree.parent.size
    n_rec = -(-grid.n_steps // grid.every) + 1
    rec, scal = np.zeros((7, n_rec, n)), np.zeros((5, n_rec))
    grf = np.zeros((n_rec, 2, _env_loop.N_GRF))
    work = np.zeros((n_rec, _env_loop.N_WORK))
    sat = np.zeros(law.legs.shape[0], dtype=np.int64)
    q, v = np.array(q0, dtype=float), np.array(v0, dtype=float)
    wall = time.perf_counter()
    ws = _env_loop.workspace(n, law.cbody.shape[0])
    row, fail, coord = _env_loop.run(ker.tree, law, re, q, v, grid, rec, scal, grf, work, sat,
                                     ws)  # fmt: skip
    wall = time.perf_counter() - wall
    failure = None if fail < 0 else ((fail + 1) * grid.dt, int(coord))
    r, s = rec[:, :row], scal[:, :row]
    return EnvRun(s[0], r[0], r[1], r[2], r[3], r[4], r[5], r[6], grf[:row], s[1], s[2], s[3],
                  s[4], work[:row], sat, failure, wall)  # fmt: skip
