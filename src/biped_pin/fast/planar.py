"""When the closed form applies: parameter extraction and its check against Pinocchio.

A model qualifies when its six joints are two fixed-hip planar hip-knee-ankle chains of the
paper (all joint axes +x of the base, links hanging along -z at q = 0, every centre of mass on
its link line, gravity along -z): :meth:`biped_pin.dynamics.paper.LegParams.from_model` reads the
parameters of each leg. The closed-form M (armature included), C (Christoffel), C(q, v) v,
g and the potential energy are then compared with Pinocchio (``crba``,
``computeCoriolisMatrix``, ``nonLinearEffects``, ``computeGeneralizedGravity``,
``computePotentialEnergy``) at seeded random states; the largest absolute difference must be
below :data:`TOLERANCE`, else the model is not used and the reason says why.

The outcome is cached (:mod:`biped_pin.fast._cache`; :func:`biped_pin.fast.clear_cache`
empties it), keyed by ``bm.fingerprint`` (URDF and roles) plus the content of the current
Pinocchio model (so an edited ``bm.model`` is verified again); a second run on the same model
costs about 20 us. A passing verification is also kept on disk (:mod:`biped_pin._check_cache`,
keyed by the URDF fingerprint, the model's content, the coefficients and the package sources),
so a new process running the same model does not verify it again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from biped_pin import _check_cache
from biped_pin.dynamics.paper import LegParams, coriolis_matrix
from biped_pin.errors import ConfigError, ModelError
from biped_pin.fast._cache import content_key, new_cache
from biped_pin.model.joint_map import JOINT_KINDS, ROLES, SIDES
from biped_pin.model.loader import BipedModel

__all__ = ["SIDES", "TOLERANCE", "PlanarBiped", "planar_biped", "try_planar_biped"]

TOLERANCE = 1e-10
"""Largest accepted closed-form vs Pinocchio difference (M [kg m^2], C v, g [N m], U [J])."""

_N_STATES = 6
_SEED = 20141023

_CACHE: dict[tuple[str, bytes], PlanarBiped | str] = new_cache("planar")


@dataclass(frozen=True, eq=False)
class PlanarBiped:
    """The verified closed-form model of a biped: what the compiled kernel needs.

    ``legs``: right and left :class:`~biped_pin.dynamics.paper.LegParams`; ``index`` (2, 3): q
    indices
    of (hip, knee, ankle) of the right and left leg (from ``bm.roles``); ``packed`` (2, 12):
    per leg the constant coefficients ``k0 k1 k2 A B D`` [kg m^2], ``g b1 g b2 g b3`` [N m]
    and the armature [kg m^2]; ``potential_offset`` [J]: Pinocchio's potential energy minus the
    closed form's (hip height, locked bodies); ``max_error``: the verification's largest
    difference.
    """

    fingerprint: str
    legs: tuple[LegParams, LegParams]
    index: np.ndarray
    packed: np.ndarray
    potential_offset: float
    max_error: float


def try_planar_biped(bm: BipedModel) -> tuple[PlanarBiped | None, str]:
    """``(PlanarBiped, "")`` when the closed form applies to ``bm``, else ``(None, reason)``."""
    key = (bm.fingerprint, content_key(bm.model))
    hit = _CACHE.get(key)
    if hit is None:
        try:
            hit = _build(bm)
        except (ModelError, ConfigError) as exc:
            hit = f"model {bm.name!r} is not two planar hip-knee-ankle chains: {exc}"
        _CACHE[key] = hit
    return (None, hit) if isinstance(hit, str) else (hit, "")


def planar_biped(bm: BipedModel) -> PlanarBiped:
    """The verified closed-form model of ``bm``; :class:`ModelError` with the reason if none."""
    pb, reason = try_planar_biped(bm)
    if pb is None:
        raise ModelError(reason)
    return pb


def _coefficients(p: LegParams) -> list[float]:
    a3 = p.m3 * p.lc3**2 + p.I3
    a2 = p.m2 * p.lc2**2 + p.m3 * p.l2**2 + p.I2
    a1 = p.m1 * p.lc1**2 + (p.m2 + p.m3) * p.l1**2 + p.I1
    b1 = p.m1 * p.lc1 + (p.m2 + p.m3) * p.l1
    b2 = p.m2 * p.lc2 + p.m3 * p.l2
    b3 = p.m3 * p.lc3
    return [
        a1 + a2 + a3,
        a2 + a3,
        a3,
        p.l1 * (p.m2 * p.lc2 + p.m3 * p.l2),
        p.m3 * p.lc3 * p.l2,
        p.m3 * p.lc3 * p.l1,
        p.g * b1,
        p.g * b2,
        p.g * b3,
        *p.armature,
    ]


def _build(bm: BipedModel) -> PlanarBiped:
    roles = list(ROLES)
    missing = [r for r in roles if r not in bm.roles]
    if missing:
        raise ModelError(f"roles {missing} are missing (the closed form needs all six)")
    if bm.nq != 6 or int(bm.model.nv) != 6:
        raise ModelError(f"nq = {bm.nq}: the closed form covers exactly the six leg joints")
    legs = (LegParams.from_model(bm, "right"), LegParams.from_model(bm, "left"))
    index = np.array([[bm.roles[f"{s}_{k}"].index for k in JOINT_KINDS] for s in SIDES], np.int64)
    packed = np.array([_coefficients(p) for p in legs], dtype=float)
    offset, err = _verified(bm, legs, index, packed)
    if err >= TOLERANCE:
        raise ModelError(
            f"the closed form differs from Pinocchio by {err:.3e} (> {TOLERANCE:g}) at a "
            "random state (M, C, g or potential energy)"
        )
    for a in (index, packed):
        a.setflags(write=False)
    return PlanarBiped(bm.fingerprint, legs, index, packed, offset, err)


def _verified(
    bm: BipedModel, legs: tuple[LegParams, LegParams], index: np.ndarray, packed: np.ndarray
) -> tuple[float, float]:
    """:func:`_verify`, its passing outcome kept in the on-disk cache of checks
    (:mod:`biped_pin._check_cache`) under the URDF fingerprint, the model's content, the
    closed form's coefficients, the package sources and Pinocchio's version."""
    digest = _check_cache.key(
        "planar",
        _check_cache.stamp(f"pinocchio {pin.__version__}", f"numpy {np.__version__}"),
        bm.fingerprint,
        content_key(bm.model),
        index.tobytes(),
        packed.tobytes(),
    )
    hit = _check_cache.load("planar", digest)
    if (
        isinstance(hit, list)
        and len(hit) == 2
        and all(isinstance(x, float) and np.isfinite(x) for x in hit)
        and 0.0 <= hit[1] < TOLERANCE
    ):
        return float(hit[0]), float(hit[1])
    offset, err = _verify(bm, legs, index, packed)
    if err < TOLERANCE:
        _check_cache.store("planar", digest, [offset, err])
    return offset, err


def _verify(
    bm: BipedModel, legs: tuple[LegParams, LegParams], index: np.ndarray, packed: np.ndarray
) -> tuple[float, float]:
    """Potential offset [J] and the largest difference to Pinocchio over seeded states."""
    from biped_pin.fast import points

    model, data = bm.model, bm.model.createData()
    rng = np.random.default_rng(_SEED)
    offset = float(pin.computePotentialEnergy(model, data, np.zeros(6))) - points.potential(
        packed, index, 0.0, np.zeros(6)
    )
    worst = 0.0
    for _ in range(_N_STATES):
        q, v = rng.uniform(-np.pi, np.pi, 6), rng.uniform(-5.0, 5.0, 6)
        M, h, g = points.terms(packed, index, q, v)
        C = np.zeros((6, 6))
        for leg, p in enumerate(legs):
            ix = np.ix_(index[leg], index[leg])
            C[ix] = coriolis_matrix(p, q[index[leg]], v[index[leg]])
        M_pin = pin.crba(model, data, q)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        g_pin = np.array(pin.computeGeneralizedGravity(model, data, q))
        errs = (
            M - M_pin,
            C - np.array(pin.computeCoriolisMatrix(model, data, q, v)),
            h + g - np.array(pin.nonLinearEffects(model, data, q, v)),
            g - g_pin,
            points.potential(packed, index, offset, q)
            - float(pin.computePotentialEnergy(model, data, q)),
        )
        worst = max(worst, *(float(np.max(np.abs(e))) for e in errs))
    return offset, worst
