"""Array helpers of the closed-form leg model (:mod:`.paper`, :mod:`.paper_printed`): a
``(..., 3)`` state checked, a matrix stacked from entries with a batch axis."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from biped_pin.errors import ConfigError

__all__ = ["Array", "mat", "vec3"]

Array = NDArray[np.float64]


def vec3(x: ArrayLike, name: str) -> Array:
    """``x`` as a float array of shape (..., 3); :class:`ConfigError` naming it otherwise."""
    a = np.asarray(x, dtype=float)
    if a.ndim == 0 or a.shape[-1] != 3:
        raise ConfigError(f"{name} must have shape (..., 3), got {a.shape}")
    return a


def mat(rows: Sequence[Sequence[Array | float]], like: Array) -> Array:
    """The matrix of entries ``rows`` (each a number or an array of ``like``'s batch shape),
    shape ``like.shape[:-1] + (n, m)``."""
    z = np.zeros(like.shape[:-1])
    return np.stack([np.stack([z + e for e in r], axis=-1) for r in rows], axis=-2)
