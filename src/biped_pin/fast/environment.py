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

from biped_pin import _check_cache
from biped_pin.environment import Environment, Scenario, environment_forces
from biped_pin.fast import _env_loop
from biped_pin.fast import kernel as kn
from biped_pin.fast._cache import content_key, new_cache
from biped_pin.fast._env_law import EnvLaw, env_law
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
    "random_state",
    "run",
    "sagittal_tree",
    "stage",
    "terms",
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
    states = []
    for _ in range(_N_CHECK):
        q, v = random_state(scn, rng)
        states.append((q, v, rng.uniform(-50.0, 50.0, scn.nv)))
    Q, V, TAU = (np.array([s[k] for s in states]) for k in range(3))
    A, GRF, SP = stage(ker, ker.law, None, np.zeros(_N_CHECK), Q, V, TAU)
    worst = 0.0
    for k, (q, v, tau) in enumerate(states):
        f = environment_forces(scn, env, q, v)
        theirs = pin.aba(scn.model, scn.data, q, v, tau + f.total)
        lift, power = SP[k]
        gaps = [np.abs(A[k] - theirs) / (1.0 + np.abs(theirs)), [abs(lift - f.support_force)]]
        gaps.append([abs(power - f.contact_power) / (1.0 + abs(f.contact_power))])
        for s, side in enumerate(SIDES):
            r = f.reactions.get(side)
            if r is not None:
                mine = GRF[k, s]
                gaps.append(np.abs(mine[:2] - (r.fy, r.fz)) / (1.0 + abs(r.fz)))
                if r.fz > 0.0:
                    gaps.append([abs(mine[2] - r.cop_y)])
        worst = max(worst, max(float(np.max(g)) for g in gaps))
    return worst


def _verified(scn: Scenario, env: Environment, ker: EnvKernel) -> float:
    """:func:`_verify`, its passing outcome kept in the on-disk cache of checks
    (:mod:`biped_pin._check_cache`) under the scenario model's content, the kernel's inputs
    (tree and environment arrays), the environment's settings, the package sources and the
    versions of Pinocchio and numpy."""
    parts = [np.ascontiguousarray(x).tobytes() for x in (*ker.tree, *ker.law)]
    digest = _check_cache.key(
        "environment",
        _check_cache.stamp(f"pinocchio {pin.__version__}", f"numpy {np.__version__}"),
        content_key(scn.model),
        repr((scn.pelvis, scn.ground_z, scn.contact_frames, scn.body_mass, env)),
        *parts,
    )
    hit = _check_cache.load("environment", digest)
    if isinstance(hit, float) and 0.0 <= hit < TOL:
        return hit
    gap = _verify(scn, env, ker)
    if gap < TOL:
        _check_cache.store("environment", digest, gap)
    return gap


def try_environment(scn: Scenario, env: Environment) -> tuple[EnvKernel | None, str]:
    """The verified kernel inputs of ``scn`` under ``env``, or ``(None, reason)``; cached by
    the Pinocchio model's content, the contact frames, the ground and the environment (in
    memory, and the verification's outcome on disk: :func:`_verified`)."""
    key = content_key(scn.model) + repr((scn.pelvis, scn.ground_z, scn.contact_frames,
                                         scn.body_mass, env)).encode()  # fmt: skip
    hit = _CACHE.get(key)
    if hit is not None:
        return hit
    tree, body_of, reason = sagittal_tree(scn.model)
    out: tuple[EnvKernel | None, str] = (None, reason)
    if tree is not None:
        ker = EnvKernel(tree, env_law(scn, env, tree, body_of), 0.0)
        gap = _verified(scn, env, ker)
        if gap < TOL:
            out = (EnvKernel(ker.tree, ker.law, gap), "")
        else:
            out = (None, f"the compiled environment dynamics differ from Pinocchio by {gap:.3g}")
    _CACHE[key] = out
    return out


def _samples(
    ker: EnvKernel, law: EnvLaw, re: Curve | None, t: np.ndarray, Q: np.ndarray, V: np.ndarray,
    TAU: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """The run's first sample at each of m states: rec (7, m, n), scal (N_SCAL, m), GRF."""
    Q = np.ascontiguousarray(Q, dtype=float)
    m, n = Q.shape
    V = np.ascontiguousarray(V, dtype=float)
    TAU = np.zeros((m, n)) if TAU is None else np.ascontiguousarray(TAU, dtype=float)
    if re is None:
        re = Curve(np.array([0.0, 1.0]), np.zeros((1, 6, law.legs.size)), False)
    rec, scal, GRF = _buffers(m, n)
    work = np.zeros((m, _env_loop.N_WORK))
    sat = np.zeros(law.legs.shape[0], dtype=np.int64)
    grid = Steps(1.0, 0, 0, 1, math.inf)
    _env_loop.run(ker.tree, law, re, np.ascontiguousarray(t, dtype=float), Q, V, TAU, grid, rec,
                  scal, GRF, work, sat)  # fmt: skip
    return rec, scal, GRF


def stage(
    ker: EnvKernel,
    law: EnvLaw,
    re: Curve | None,
    t: np.ndarray,
    Q: np.ndarray,
    V: np.ndarray,
    TAU: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The run's compiled stage at m states (t (m,) [s], Q, V (m, n), scenario order) under
    ``law`` tracking ``re`` (None: a still reference, for zero gains), plus the generalised
    force ``TAU`` (m, n) (None: zero): accelerations (m, n), the ground reaction per foot (m,
    2, 3) = (F_y [N], F_z [N], COP y [m]) in ``SIDES`` order, and (support force [N], contact
    power [W]) (m, 2). The very compiled code of :func:`run`
    (:func:`biped_pin.fast._env_loop.run` with zero steps: each state gives its first sample)."""
    rec, scal, GRF = _samples(ker, law, re, t, Q, V, TAU)
    return rec[2], GRF, np.ascontiguousarray(scal[[1, 5]].T)


def terms(ker: EnvKernel, Q: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, ...]:
    """At m states (Q, V (m, n), scenario order), by the run's compiled code: the kinetic
    energy 1/2 v'Mv (armature included) and the potential energy [J] (m,), and the
    controller's gravity g (m, n_legs) [N m] on the leg joints (bm order): the legs-only
    model's g_legs(q_legs), the pelvis's tilt taken out (PD + gravity with zero gains)."""
    nl = ker.law.legs.size
    law = ker.with_law(kn.PD_GRAVITY, np.zeros((nl, nl)), np.zeros((nl, nl)), np.full(nl, np.inf))
    rec, scal, _ = _samples(ker, law, None, np.zeros(len(Q)), Q, V, None)
    return scal[2], scal[3], rec[3][:, ker.law.legs]


def accelerations(
    ker: EnvKernel, q: np.ndarray, v: np.ndarray, tau: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float, float]:
    """At (q, v) under the generalised actuator force ``tau`` (scenario order): the
    accelerations, the ground reaction per foot (2, 3) = (F_y [N], F_z [N], COP y [m]) in
    ``SIDES`` order, the support force [N] and the contact power [W]. Evaluated by the run's
    own compiled stage (:func:`stage`) with the gains zero."""
    A, GRF, SP = stage(ker, ker.law, None, np.zeros(1), np.array([q], dtype=float),
                       np.array([v], dtype=float), np.array([tau], dtype=float))  # fmt: skip
    return A[0], GRF[0], float(SP[0, 0]), float(SP[0, 1])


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


def _buffers(n_rec: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return (np.zeros((7, n_rec, n)), np.zeros((_env_loop.N_SCAL, n_rec)),
            np.zeros((n_rec, 2, _env_loop.N_GRF)))  # fmt: skip


def run(
    ker: EnvKernel, law: EnvLaw, re: Curve, q0: np.ndarray, v0: np.ndarray, grid: Steps
) -> EnvRun:
    """Integrate ``grid.n_steps`` RK4 steps of ``grid.dt`` [s] from (q0, v0) (scenario order)
    under ``law`` (:meth:`EnvKernel.with_law`) tracking ``re`` on the legs (bm order);
    records every ``grid.every``-th step and the last."""
    n = ker.tree.parent.size
    n_rec = -(-grid.n_steps // grid.every) + 1
    rec, scal, grf = _buffers(n_rec, n)
    work = np.zeros((n_rec, _env_loop.N_WORK))
    sat = np.zeros(law.legs.shape[0], dtype=np.int64)
    q = np.array(q0, dtype=float).reshape(1, n)
    v = np.array(v0, dtype=float).reshape(1, n)
    wall = time.perf_counter()
    row, fail, coord = _env_loop.run(
        ker.tree, law, re, np.zeros(1), q, v, np.zeros((1, n)), grid, rec, scal, grf, work, sat
    )
    wall = time.perf_counter() - wall
    failure = None if fail < 0 else ((fail + 1) * grid.dt, int(coord))
    r, s = rec[:, :row], scal[:, :row]
    return EnvRun(s[0], r[0], r[1], r[2], r[3], r[4], r[5], r[6], grf[:row], s[1], s[2], s[3],
                  s[4], work[:row], sat, failure, wall)  # fmt: skip
