"""Compiled general path: Featherstone ABA and gravity RNEA over a Pinocchio model's tree.

For fixed-base models whose joints are all one-degree-of-freedom revolute joints (``RX``,
``RY``, ``RZ``, ``RevoluteUnaligned``), :func:`try_tree` extracts the tree (parents, joint
placements, axes, spatial inertias, armature, gravity), checks the compiled ABA and
generalized gravity against Pinocchio at seeded random states (max error < 1e-10) and caches
the result keyed by the model's content (:mod:`biped_pin.fast._cache`); :func:`run`
integrates the closed loop (PD + gravity or PD, continuous control, fixed-step RK4) and
records q [rad] and v [rad/s] with the same arithmetic as the
Pinocchio path of :func:`biped_pin.simulate`.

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
from biped_pin.fast._spatial import WS_FIXED, WS_PER_JOINT
from biped_pin.fast._spatial import aba as _aba
from biped_pin.fast._spatial import gravity as _gravity
from biped_pin.fast._spatial import placements as _placements
from biped_pin.fast.structs import Curve, Law, Steps

__all__ = [
    "CONTROLLERS",
    "TOL",
    "TreeModel",
    "TreeRun",
    "aba",
    "gravity",
    "run",
    "terms",
    "try_tree",
]

TOL = 1e-10
"""Largest accepted gap [rad/s^2, N m] between the compiled dynamics and Pinocchio's."""
CONTROLLERS: dict[str, int] = {"pd-gravity": kn.PD_GRAVITY, "pd": kn.PD}
"""``GainLaw.kind`` -> law code of :func:`run` (the laws of :func:`biped_pin.fast.kernel.
pd_law`)."""

_FIXED_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0)}
_FIXED_AXES["JointModelRZ"] = (0.0, 0.0, 1.0)
_N_CHECK = 20
_N_PROGRESS = 100  # progress calls per run
_CACHE: dict[bytes, tuple[TreeModel | None, str]] = new_cache("tree")


class TreeModel(NamedTuple):
    """The tree of n revolute joints (a named structure the compiled loop reads by field):
    ``parent`` (n,) index or -1, placement rotation ``R`` (n, 3, 3) and translation ``p``
    (n, 3) [m] in the parent joint's frame, unit ``axis`` (n, 3), spatial inertia ``inertia``
    (n, 6, 6) [kg, kg m, kg m^2] at the joint frame, ``armature`` (n,) [kg m^2], spatial
    ``gravity`` (6,) [m/s^2]; body ``mass`` (n,) [kg] and centre of mass ``lever`` (n, 3) [m]
    in the joint frame."""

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
class TreeRun:
    """Output of :func:`run`: recorded ``t`` (N,) [s], ``q`` (N, n) [rad], ``v`` (N, n)
    [rad/s]; ``failure`` (time [s], joint index) of a divergence or None; ``wall`` [s]."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    failure: tuple[float, int] | None
    wall: float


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


def _verify(m: Any, tree: TreeModel) -> str:
    """Empty when ABA and gravity match Pinocchio at seeded random states, else the gap."""
    d = m.createData()
    rng = np.random.default_rng(20141023)
    n = m.nv
    worst = 0.0
    for _ in range(_N_CHECK):
        q, v, tau = rng.uniform(-2.0, 2.0, (3, n))
        tau *= 20.0
        theirs_a = pin.aba(m, d, q, v, tau)
        theirs_g = pin.computeGeneralizedGravity(m, d, q)
        gap_a = np.max(np.abs(aba(tree, q, v, tau) - theirs_a))
        gap_g = np.max(np.abs(gravity(tree, q) - theirs_g))
        M = pin.crba(m, d, q)
        M = np.triu(M) + np.triu(M, 1).T
        kin, pot = 0.5 * v @ M @ v, pin.computePotentialEnergy(m, d, q)
        none = Law(kn.PD, np.zeros((n, n)), np.zeros((n, n)), np.full(n, np.inf), False)
        tr = terms(tree, none, q[None], v[None], q[None], v[None])
        gap_e = max(abs(tr[2][0] - kin), abs(tr[3][0] - pot), abs(tr[4][0] - v @ theirs_g))
        worst = max(worst, float(gap_a), float(gap_g), float(gap_e))
    if not worst < TOL:
        return f"the compiled tree dynamics differ from Pinocchio by {worst:.3g} (> {TOL:g})"
    return ""


def _verified(m: Any, tree: TreeModel, content: bytes) -> str:
    """:func:`_verify`, a pass kept in the on-disk cache of checks (:mod:`biped_pin.
    _check_cache`) under the model's content (and URDF fingerprint), the package sources and
    Pinocchio's version."""
    digest = _check_cache.key(
        "tree",
        _check_cache.stamp(f"pinocchio {pin.__version__}", f"numpy {np.__version__}"),
        content,
    )
    if _check_cache.load("tree", digest) == "verified":
        return ""
    reason = _verify(m, tree)
    if not reason:
        _check_cache.store("tree", digest, "verified")
    return reason


def try_tree(bm: Any) -> tuple[TreeModel | None, str]:
    """The verified tree of a loaded model, or ``(None, reason)``; cached by the Pinocchio
    model's content (an edited model is extracted and verified again)."""
    m = bm.model
    key = content_key(m)
    hit = _CACHE.get(key)
    if hit is not None:
        return hit
    tree, reason = _extract(m)
    if tree is not None:
        reason = _verified(m, tree, key + getattr(bm, "fingerprint", "").encode())
        if reason:
            tree = None
    _CACHE[key] = (tree, reason)
    return tree, reason


def aba(tree: TreeModel, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Joint accelerations [rad/s^2] at (q [rad], v [rad/s], tau [N m])."""
    n = tree.parent.size
    X, S, ws = _workspace(n)
    out = np.empty(n)
    _placements(tree.R, tree.p, tree.axis, np.asarray(q, float), X, S)
    _aba(tree.parent, X, S, tree.inertia, tree.armature, tree.gravity,
         np.asarray(v, float), np.asarray(tau, float), out, ws)  # fmt: skip
    return out


def gravity(tree: TreeModel, q: np.ndarray) -> np.ndarray:
    """Generalized gravity g(q) [N m] (RNEA at zero velocity and acceleration)."""
    n = tree.parent.size
    X, S, ws = _workspace(n)
    out = np.empty(n)
    _placements(tree.R, tree.p, tree.axis, np.asarray(q, float), X, S)
    _gravity(tree.parent, X, S, tree.inertia, tree.gravity, out, ws)
    return out


def _workspace(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return np.zeros((n, 6, 6)), np.zeros((n, 6)), np.zeros(WS_PER_JOINT * n + WS_FIXED)


def run(
    tree: TreeModel,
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
    n = tree.parent.size
    n_steps, dt = grid.n_steps, grid.dt
    n_rec = -(-n_steps // grid.every) + 1
    t_rec, q_rec, v_rec = np.empty(n_rec), np.empty((n_rec, n)), np.empty((n_rec, n))
    q, v = np.array(q0, float), np.array(v0, float)
    chunk = n_steps if progress is None else max(1, -(-n_steps // _N_PROGRESS))
    row, fail, joint = 0, -1, -1
    wall = time.perf_counter()
    for k0 in range(0, n_steps, chunk):
        k1 = min(n_steps, k0 + chunk)
        row, fail, joint = _tree_loop.run(tree, law, re, q, v, grid, k0, k1, t_rec, q_rec, v_rec,
                                          row)  # fmt: skip
        if fail >= 0:
            break
        if progress is not None:
            progress(k1 * dt)
    wall = time.perf_counter() - wall
    failure = None if fail < 0 else ((fail + 1) * dt, int(joint))
    return TreeRun(t_rec[:row], q_rec[:row], v_rec[:row], failure, wall)


def terms(
    tree: TreeModel,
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
    N, n = q.shape
    tau, acc = np.empty((N, n)), np.empty((N, n))
    kin, pot, gpow = np.empty(N), np.empty(N), np.empty(N)
    sat = np.zeros(n, dtype=np.int64)
    _tree_loop.terms(
        tree, law, np.ascontiguousarray(qd, float), np.ascontiguousarray(vd, float),
        np.ascontiguousarray(q, float), np.ascontiguousarray(v, float),
        tau, acc, kin, pot, gpow, sat,
    )  # fmt: skip
    return tau, acc, kin, pot, gpow, sat
