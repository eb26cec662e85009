"""Compiled fast path: closed-form planar-leg dynamics in numba, single runs and batches.

:func:`biped_pin.simulate` selects it automatically (``kernel="auto"``) when the model's legs
are the paper's planar chains (checked against Pinocchio, :mod:`biped_pin.fast.planar`), the
controller is PD + gravity, PD or computed torque, the integrator RK4 and the reference a
piecewise quintic or a set point. :func:`simulate_batch` runs many gain sets in parallel
threads and returns per-run metrics (and optionally decimated trajectories).
The package imports lazily (numba only with a module that uses it: the common planar run
is generated code and needs none); numba caches every kernel on disk, keyed by the sources
of the whole package (:mod:`biped_pin.fast._disk_cache`). See ``docs/performance.md``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from biped_pin._lazy import lazy_exports
from biped_pin.fast._disk_cache import seal

if TYPE_CHECKING:
    from biped_pin.fast._cache import cache_sizes as cache_sizes
    from biped_pin.fast._cache import clear_cache as clear_cache
    from biped_pin.fast.batch import BatchResult as BatchResult
    from biped_pin.fast.batch import simulate_batch as simulate_batch
    from biped_pin.fast.planar import PlanarBiped as PlanarBiped
    from biped_pin.fast.planar import planar_biped as planar_biped
    from biped_pin.fast.planar import try_planar_biped as try_planar_biped

__getattr__, __dir__, __all__ = lazy_exports(__name__, __file__)

seal()  # before any kernel is called: a cached kernel loads only for these exact sources
