"""Simulation: the closed loop integrated in time (:func:`simulate`) and its result.

The names below are re-exported lazily (:mod:`biped_pin._lazy`); the modules hold the rest.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from biped_pin._lazy import lazy_exports

if TYPE_CHECKING:
    from biped_pin.sim.closed_loop import check_run_size as check_run_size
    from biped_pin.sim.closed_loop import simulate as simulate
    from biped_pin.sim.result import RunInfo as RunInfo
    from biped_pin.sim.result import SimulationResult as SimulationResult

_EXPORTS: dict[str, str] = {
    "RunInfo": "biped_pin.sim.result",
    "SimulationResult": "biped_pin.sim.result",
    "check_run_size": "biped_pin.sim.closed_loop",
    "simulate": "biped_pin.sim.closed_loop",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
