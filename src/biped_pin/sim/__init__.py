"""Simulation: the closed loop integrated in time (:func:`simulate`) and its result.

The names of the ``TYPE_CHECKING`` block are the public API, re-exported lazily
(:mod:`biped_pin._lazy`); the modules hold the rest.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from biped_pin._lazy import lazy_exports

if TYPE_CHECKING:
    from biped_pin.sim.closed_loop import check_run_size as check_run_size
    from biped_pin.sim.closed_loop import simulate as simulate
    from biped_pin.sim.environment_record import EnvironmentRecord as EnvironmentRecord
    from biped_pin.sim.result import RunInfo as RunInfo
    from biped_pin.sim.result import SimulationResult as SimulationResult


__getattr__, __dir__, __all__ = lazy_exports(__name__, __file__)
