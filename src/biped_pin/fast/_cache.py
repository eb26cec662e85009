"""The caches of verified models of :mod:`biped_pin.fast`, keyed by the content they depend on.

A compiled kernel runs a model only after checking its dynamics against Pinocchio; that check
is cached. The key is the content of the Pinocchio model the check read (:func:`content_key`:
joint types, axes, tree, placements, inertias, armature, gravity), never the object's
identity, so a model edited in place (``bm.model.armature[:] = ...``) is checked again.
Every cache is made by :func:`new_cache`, so :func:`clear_cache` empties all of them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["cache_sizes", "clear_cache", "content_key", "new_cache"]

_CACHES: dict[str, dict[Any, Any]] = {}


def new_cache(name: str) -> dict[Any, Any]:
    """A fresh cache registered under ``name`` (emptied by :func:`clear_cache`)."""
    cache: dict[Any, Any] = {}
    _CACHES[name] = cache
    return cache


def clear_cache() -> None:
    """Forget every verified (or rejected) model of every compiled kernel, and every entry of
    the on-disk cache of checks (:func:`biped_pin._check_cache.clear`: URDF validations and
    kernel verifications)."""
    from biped_pin import _check_cache

    for cache in _CACHES.values():
        cache.clear()
    _check_cache.clear()


def cache_sizes() -> dict[str, int]:
    """Number of cached models per cache (planar closed form, tree)."""
    return {name: len(cache) for name, cache in _CACHES.items()}


def content_key(m: Any) -> bytes:
    """Bytes of everything of the Pinocchio model ``m`` its dynamics depend on: joint names,
    types and axes, parents, joint placements, body inertias, armature and gravity."""
    head = []
    axes = []
    for i in range(1, m.njoints):
        joint = m.joints[i]
        kind = joint.shortname()
        head.append(f"{m.names[i]}:{kind}:{int(m.parents[i])}:{joint.idx_q}:{joint.idx_v};")
        if kind == "JointModelRevoluteUnaligned":
            axes.append(np.asarray(joint.extract().axis, dtype=float))
    parts = [np.asarray(m.gravity.vector, dtype=float), np.asarray(m.armature, dtype=float)]
    parts += axes
    parts += [np.asarray(inertia.toDynamicParameters(), dtype=float) for inertia in m.inertias]
    parts += [np.asarray(place.homogeneous, dtype=float).ravel() for place in m.jointPlacements]
    return "".join(head).encode() + np.concatenate(parts).tobytes()
