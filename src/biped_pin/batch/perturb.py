"""Per-link mass, length and inertia scale factors applied to a loaded model.

The *body of a role* is the rigid body the role's joint moves: ``model.inertias[joint_id]`` of
the loaded (reduced) model, which includes every locked link it carries (for the shipped biped:
hip -> thigh, knee -> shank, ankle -> foot). For a body with spatial inertia
``(m [kg], c [m], I_c [kg m^2])`` (mass, COM lever in the joint frame, rotational inertia about
the COM) the factors act as:

==========  =============================================================================
``mass``    ``s``: ``m -> s m``, ``I_c -> s I_c``, ``c`` unchanged (denser material: every
            gravity and inertial torque of the body scales by ``s``)
``length``  ``s``: the body is stretched geometrically about its joint at fixed mass:
            ``c -> s c``, ``I_c -> s^2 I_c``, and every child joint placement and every frame
            on the body (toe, sole, sensor frames) moves from ``p`` to ``s p``
``inertia`` ``s``: ``I_c -> s I_c`` only (mass distribution about the COM)
==========  =============================================================================

Targets: ``all``; a role (``right_knee``) or its segment (``right_shank``); a joint kind
(``knee``) or segment kind (``shank``) for both sides. A kind or ``all`` applies to the roles
the robot has (bolt has no ankle); a side-specific target the robot lacks is an error.
Several targets on one body multiply. Armature, limits and the visual geometry are unchanged.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Mapping

import numpy as np
import pinocchio as pin

from biped_pin.errors import ConfigError
from biped_pin.model.joint_map import ROLES, SIDES
from biped_pin.model.loader import BipedModel

__all__ = ["SCALE_KINDS", "SEGMENTS", "body_factors", "check_scale_target", "scale_model"]

SCALE_KINDS: tuple[str, ...] = ("mass", "length", "inertia")
SEGMENTS: Mapping[str, str] = {"thigh": "hip", "shank": "knee", "foot": "ankle"}
"""Segment name -> the joint kind that moves it."""

Scale = Mapping[str, Mapping[str, float]]


def _roles_of(target: str) -> tuple[tuple[str, ...], bool]:
    """Roles a target names and whether it is side-specific."""
    if target == "all":
        return ROLES, False
    side, _, rest = target.partition("_")
    if side in SIDES and rest:
        kind = SEGMENTS.get(rest, rest)
        role = f"{side}_{kind}"
        return ((role,), True) if role in ROLES else ((), True)
    kind = SEGMENTS.get(target, target)
    return tuple(r for r in ROLES if r.endswith("_" + kind)), False


def check_scale_target(target: str) -> None:
    """Raise ConfigError if ``target`` names no role, segment, kind or ``all``."""
    roles, _ = _roles_of(target)
    if not roles:
        kinds = sorted({r.split("_", 1)[1] for r in ROLES} | set(SEGMENTS))
        raise ConfigError(
            f"scale target {target!r} is unknown; use 'all', a role ({', '.join(ROLES)}), "
            f"<side>_<segment>, or one of {kinds}"
        )


def body_factors(bm: BipedModel, scale: Scale) -> dict[str, dict[str, float]]:
    """Combined factor per role present and per kind: ``{role: {"mass": s, ...}}``."""
    out = {role: dict.fromkeys(SCALE_KINDS, 1.0) for role in bm.roles}
    for kind, targets in scale.items():
        if kind not in SCALE_KINDS:
            raise ConfigError(f"scale kind {kind!r} is unknown; choose one of {SCALE_KINDS}")
        for target, factor in targets.items():
            check_scale_target(target)
            f = float(factor)
            if not (np.isfinite(f) and f > 0):
                raise ConfigError(f"scale.{kind}.{target} = {factor!r} must be finite and > 0")
            roles, specific = _roles_of(target)
            present = [r for r in roles if r in bm.roles]
            if specific and not present:
                raise ConfigError(
                    f"scale.{kind}.{target}: model {bm.name!r} has no {roles[0]!r}; "
                    f"its roles are {list(bm.roles)}"
                )
            for role in present:
                out[role][kind] *= f
    return out


def scale_model(bm: BipedModel, scale: Scale) -> BipedModel:
    """A copy of ``bm`` with scaled bodies (see the module docstring); ``bm`` is untouched.

    The copy's ``fingerprint`` hashes the original's with the factors, so results of a
    perturbed model are told apart from the nominal one.
    """
    factors = body_factors(bm, scale)
    if all(v == 1.0 for f in factors.values() for v in f.values()):
        return bm
    model = bm.model.copy()
    for role, f in factors.items():
        jid = bm.roles[role].joint_id
        s_m, s_l, s_i = f["mass"], f["length"], f["inertia"]
        body = model.inertias[jid]
        model.inertias[jid] = pin.Inertia(
            s_m * body.mass,
            s_l * np.array(body.lever),
            (s_m * s_l**2 * s_i) * np.array(body.inertia),
        )
        if s_l == 1.0:
            continue
        for child in range(1, model.njoints):
            if model.parents[child] == jid:
                M = model.jointPlacements[child]
                model.jointPlacements[child] = pin.SE3(M.rotation, s_l * M.translation)
        for i in range(len(model.frames)):
            frame = model.frames[i]
            if frame.parentJoint == jid:
                frame.placement = pin.SE3(
                    frame.placement.rotation, s_l * frame.placement.translation
                )
                model.frames[i] = frame
    scaled = dataclasses.replace(bm, model=model, data=model.createData())
    text = json.dumps({"base": bm.fingerprint, "scale": scale}, sort_keys=True)
    scaled.__dict__["fingerprint"] = hashlib.sha256(text.encode()).hexdigest()[:16]
    return scaled
