"""Compiled general path: a kernel generated for each fixed-base tree of revolute joints.

For fixed-base models whose joints are all one-degree-of-freedom revolute joints (``RX``,
``RY``, ``RZ``, ``RevoluteUnaligned``), :func:`try_tree` extracts the tree (parents, joint
placements, axes, spatial inertias, armature, gravity), generates the model's dynamics as
machine code with its constants folded (:mod:`biped_pin.fast._tree_codegen`: ABA, gravity
RNEA, potential energy; LLVM IR compiled by numba's code generator in about 0.1 s), checks the
compiled functions against Pinocchio at seeded random states (accelerations, gravity, kinetic
and potential energy; max error < 1e-10) and caches the verified kernel by the model's
content (:mod:`biped_pin.fast._cache`). :func:`run` integrates the closed loop (PD + gravity
or PD, continuous control, fixed-step RK4; :mod:`biped_pin.fast._tree_loop`, one compiled loop
for every model, cached by numba) and records every array of a
:class:`~biped_pin.sim.result.SimulationResult` with the arithmetic of the Pinocchio path of
:func:`biped_pin.simulate`.

Spatial vectors follow Pinocchio: motion ``[linear; angular]``, force ``[force; torque]``,
each expressed in the joint's frame.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from biped_pin import _check_cache
from biped_pin.fast import _tree_loop
from biped_pin.fast import kernel as kn
from biped_pin.fast._cache import content_key, new_cache
from biped_pin.fast._tree_codegen import FUNCTIONS, compile_dynamics
from biped_pin.fast.structs import Curve, Law, Steps

__all__ = [
    "CONTROLLERS",
    "REC_E",
    "REC_X",
    "TOL",
    "CompiledTree",
    "TreeModel",
    "TreeRun",
    "aba",
    "gravity",
    "run",
    "terms",
    "try_tree",
]

TOL = 1e-10
"""Largest accepted gap [rad/s^2, N m, J] between the generated dynamics and Pinocchio's."""
CONTROLLERS: dict[str, int] = {"pd-gravity": kn.PD_GRAVITY, "pd": kn.PD}
"""``GainLaw.kind`` -> law code of :func:`run` (the laws of :func:`biped_pin.fast.kernel.
pd_law`)."""

_FIXED_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0)}
_FIXED_AXES["JointModelRZ"] = (0.0, 0.0, 1.0)
_N_CHECK = 20
_N_PROGRESS = 100  # progress calls per run
_CACHE: dict[bytes, tuple[CompiledTree | None, str]] = new_cache("tree")


class TreeModel(NamedTuple):
    """The tree of n revolute joints read from a Pinocchio model: ``parent`` (n,) index or
    -1, placement rotation ``R`` (n, 3, 3) and translation ``p`` (n, 3) [m] in the parent
    joint's frame, unit ``axis`` (n, 3), spatial inertia ``inertia`` (n, 6, 6) [kg, kg m,
    kg m^2] at the joint frame, ``armature`` (n,) [kg m^2], spatial ``gravity`` (6,) [m/s^2];
    body ``mass`` (n,) [kg] and centre of mass ``lever`` (n, 3) [m] in the joint frame."""

    parent: np.ndarray
    R: np.ndarray
    p: np.ndarray
    axis: np.ndarray
    inertia: np.ndarray
    armature: np.ndarray
    gravity: np.ndarray
    mass: np.ndarray
    lever: np.ndarray


@dataclass(frozen=True, eq=False)
class CompiledTree:
    """A verified tree and its generated dynamics (:mod:`biped_pin.fast._tree_codegen`):
    ``fns`` the addresses of its gravity, ABA and potential-energy functions (int64, in the
    order of ``FUNCTIONS``), ``library`` the numba code library that owns their machine code
    (held here: the addresses are valid as long as this object lives)."""

    tree: TreeModel
    fns: np.ndarray
    library: Any

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.tree.parent.size)


REC_X = ("q", "v", "a", "tau", "q_des", "v_des", "a_des", "error", "power")
REC_E = ("t", "V", "Vdot", "kinetic", "potential", "gravity_power")
"""Rows of :class:`TreeRun`'s ``rec_x`` (each (N, n)) and ``rec_e`` (each (N,)): the arrays
of :class:`biped_pin.sim.result.SimulationResult` (its definitions, :func:`biped_pin.sim._job.
package`) and the gravity power v'g(q) [W]."""


@dataclass(frozen=True, eq=False)
class TreeRun:
    """Output of :func:`run` at the N recorded samples: ``rec_x`` (9, N, n) and ``rec_e``
    (6, N) with the rows of :data:`REC_X`, :data:`REC_E` (views of one fresh buffer), ``sat``
    (n,) samples whose unclipped torque exceeded the limit; ``failure`` (time [s], joint
    index) of a divergence or None; ``wall`` [s] of the stepping."""

    rec_x: np.ndarray
    rec_e: np.ndarray
    sat: np.ndarray
    failure: tuple[float, int] | None
    wall: float

    def arrays(self) -> dict[str, np.ndarray]:
        """Every recorded array by name (:data:`REC_X`, :data:`REC_E`)."""
        out = dict(zip(REC_X, self.rec_x, strict=True))
        out.update(zip(REC_E, self.rec_e, strict=True))
        return out


def _extract(m: Any) -> tuple[TreeModel | None, str]:
    n = m.njoints - 1
    if n < 1 or m.nq != n or m.nv != n:
        return None, f"nq = {m.nq}, nv = {m.nv} for {n} joints: not all 1-dof joints"
    parent = np.empty(n, dtype=np.int64)
    R, p = np.empty((n, 3, 3)), np.empty((n, 3))
    axis, inertia = np.empty((n, 3)), np.empty((n, 6, 6))
    mass, lever = np.empty(n), np.empty((n, 3))
    for i in range(1, m.njoints):
        joint = m.joints[i]
        name = joint.shortname()
        if joint.idx_v != i - 1 or joint.idx_q != i - 1:
            return None, f"joint {m.names[i]!r} is not stored in tree order"
        if name in _FIXED_AXES:
            axis[i - 1] = _FIXED_AXES[name]
        elif name == "JointModelRevoluteUnaligned":
            axis[i - 1] = np.asarray(joint.extract().axis, dtype=float)
        else:
            return None, f"joint {m.names[i]!r} is a {name}, not a revolute RX/RY/RZ/unaligned"
        parent[i - 1] = int(m.parents[i]) - 1
        placement = m.jointPlacements[i]
        R[i - 1], p[i - 1] = placement.rotation, placement.translation
        inertia[i - 1] = m.inertias[i].matrix()
        mass[i - 1], lever[i - 1] = m.inertias[i].mass, m.inertias[i].lever
    gravity = np.asarray(m.gravity.vector, dtype=float).copy()
    armature = np.asarray(m.armature, dtype=float).copy()
    return TreeModel(parent, R, p, axis, inertia, armature, gravity, mass, lever), ""


def _ctypes(fns: np.ndarray) -> dict[str, Any]:
    """The generated functions callable from Python (the check calls the machine code)."""
    import ctypes

    ptr = ctypes.POINTER(ctypes.c_double)
    proto = ctypes.CFUNCTYPE(ctypes.c_double, ptr, ptr, ptr, ctypes.c_int64)
    return {name: proto(int(addr)) for name, addr in zip(FUNCTIONS, fns, strict=True)}


def _verify(m: Any, kern: CompiledTree) -> str:
    """Empty when the compiled ABA, gravity and energies match Pinocchio at seeded random
    states, else the gap."""
    import ctypes

    d = m.createData()
    rng = np.random.default_rng(20141023)
    n = m.nv
    fn = _ctypes(kern.fns)
    worst = 0.0
    sc, V, A = np.zeros((5, n)), np.zeros((1, n)), np.zeros((1, n))
    args = [x.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for x in (sc, V, A)]
    for _ in range(_N_CHECK):
        q, v, tau = rng.uniform(-2.0, 2.0, (3, n))
        tau *= 20.0
        sc[0], sc[1], sc[3], V[0] = np.sin(q), np.cos(q), tau, v
        kin = fn["aba"](*args, 0)
        fn["gravity"](*args, 0)
        M = pin.crba(m, d, q)
        M = np.triu(M) + np.triu(M, 1).T
        gaps = (
            np.max(np.abs(A[0] - pin.aba(m, d, q, v, tau))),
            np.max(np.abs(sc[4] - pin.computeGeneralizedGravity(m, d, q))),
            abs(kin - 0.5 * v @ M @ v),
            abs(fn["potential"](*args, 0) - pin.computePotentialEnergy(m, d, q)),
        )
        worst = max(worst, *(float(x) for x in gaps))
    if not worst < TOL:
        return f"the compiled tree dynamics differ from Pinocchio by {worst:.3g} (> {TOL:g})"
    return ""


def _verified(m: Any, kern: CompiledTree, content: bytes) -> str:
    """:func:`_verify`, a pass kept in the on-disk cache of checks (:mod:`biped_pin.
    _check_cache`) under the model's content (and URDF fingerprint), the package sources (the
    code generator among them) and the versions of Pinocchio, numpy and llvmlite."""
    import llvmlite

    digest = _check_cache.key(
        "tree",
        _check_cache.stamp(
            f"pinocchio {pin.__version__}",
            f"numpy {np.__version__}",
            f"llvmlite {llvmlite.__version__}",
        ),
        content,
    )
    if _check_cache.load("tree", digest) == "verified":
        return ""
    reason = _verify(m, kern)
    if not reason:
        _check_cache.store("tree", digest, "verified")
    return reason


def try_tree(bm: Any) -> tuple[CompiledTree | None, str]:
    """The verified compiled tree kernel of a loaded model, or ``(None, reason)``; cached by
    the Pinocchio model's content (an edited model is extracted and verified again)."""
    m = bm.model
    key = content_key(m)
    hit = _CACHE.get(key)
    if hit is not None:
        return hit
    tree, reason = _extract(m)
    out: CompiledTree | None = None
    if tree is not None:
        library, fns = compile_dynamics(tree)
        out = CompiledTree(tree, np.array(fns, dtype=np.int64), library)
        reason = _verified(m, out, key + getattr(bm, "fingerprint", "").encode())
        if reason:
            out = None
    _CACHE[key] = (out, reason)
    return out, reason


def _law(n: int, kind: int, kp: np.ndarray, kv: np.ndarray) -> Law:
    from biped_pin.fast.structs import law

    return law(kind, kp, kv, np.full(n, np.inf))


def aba(kern: CompiledTree, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Joint accelerations [rad/s^2] at (q [rad], v [rad/s], tau [N m]), compiled (through
    :func:`terms` under PD with Kp = 1, Kv = 0 and q_des = q + tau: tau = (q + tau) - q)."""
    n = kern.n
    q, v, tau = (np.asarray(x, dtype=float).reshape(1, n) for x in (q, v, tau))
    _, acc, *_ = terms(kern, _law(n, kn.PD, np.eye(n), np.zeros((n, n))), q + tau, v, q, v)
    return acc[0]


def gravity(kern: CompiledTree, q: np.ndarray) -> np.ndarray:
    """Generalized gravity g(q) [N m], compiled (the torque of PD + gravity with zero gains)."""
    n = kern.n
    q = np.asarray(q, dtype=float).reshape(1, n)
    zero = np.zeros((n, n))
    tau, *_ = terms(kern, _law(n, kn.PD_GRAVITY, zero, zero), q, q, q, np.zeros((1, n)))
    return tau[0]


def _scratch(n: int) -> tuple[np.ndarray, np.ndarray]:
    return np.zeros((kn.NW, n)), np.zeros((5, n))


def run(
    kern: CompiledTree,
    law: Law,
    re: Curve,
    q0: np.ndarray,
    v0: np.ndarray,
    grid: Steps,
    progress: Callable[[float], None] | None = None,
) -> TreeRun:
    """Integrate ``grid.n_steps`` RK4 steps of size ``grid.dt`` [s] from (q0 [rad], v0
    [rad/s]) under ``tau = clip(Kp e + Kv de/dt [+ g(q)], -lim, lim)`` [N m] (``law.kind``
    from :data:`CONTROLLERS`) tracking the piecewise-quintic ``re``; records every
    ``grid.every``-th step and the last. ``progress(t)`` [s] is called about 100 times."""
    n = kern.n
    n_steps, dt = grid.n_steps, grid.dt
    n_rec = -(-n_steps // grid.every) + 1
    buf = np.empty((9 * n + 6) * n_rec)  # one fresh buffer the result adopts
    rec_x = buf[: 9 * n * n_rec].reshape(9, n_rec, n)
    rec_e = buf[9 * n * n_rec :].reshape(6, n_rec)
    sat = np.zeros(n, dtype=np.int64)
    W, sc = _scratch(n)
    Q, V, A = np.empty((4, n)), np.empty((4, n)), np.empty((4, n))
    q, v = np.array(q0, float), np.array(v0, float)
    chunk = max(1, n_steps if progress is None else -(-n_steps // _N_PROGRESS))
    fail, joint = -1, -1
    wall = time.perf_counter()
    for k0 in range(0, max(n_steps, 1), chunk):
        k1 = min(n_steps, k0 + chunk)
        fail, joint = _tree_loop.run(kern.fns, law, re, q, v, grid, k0, k1, rec_x, rec_e, sat,
                                     W, sc, Q, V, A)  # fmt: skip
        if fail >= 0:
            break
        if progress is not None:
            progress(k1 * dt)
    wall = time.perf_counter() - wall
    rows = n_rec if fail < 0 else fail // grid.every + 1
    failure = None if fail < 0 else ((fail + 1) * dt, int(joint))
    return TreeRun(rec_x[:, :rows], rec_e[:, :rows], sat, failure, wall)


def terms(
    kern: CompiledTree,
    law: Law,
    qd: np.ndarray,
    vd: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """At N samples (N, n) of reference qd [rad], vd [rad/s] and state q, v: torque tau
    [N m] (clipped at ``law.lim``), acceleration a [rad/s^2], kinetic energy 1/2 v'Mv (with
    armature) and potential energy [J], gravity power v'g(q) [W], and per joint the number of
    samples whose unclipped torque exceeded the limit."""
    q, v, qd, vd = (np.ascontiguousarray(x, dtype=float) for x in (q, v, qd, vd))
    N, n = q.shape
    rec_x, rec_e = np.empty((9, N, n)), np.empty((6, N))
    sat = np.zeros(n, dtype=np.int64)
    W, sc = _scratch(n)
    _tree_loop.terms(kern.fns, law, qd, vd, q, v, rec_x, rec_e, sat, W, sc, np.empty((N, n)))
    return rec_x[3], rec_x[2], rec_e[3], rec_e[4], rec_e[5], sat
