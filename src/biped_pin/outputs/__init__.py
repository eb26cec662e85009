"""Outputs of a run: the actuator-sizing summary and the figures.

The names below are re-exported lazily (:mod:`biped_pin._lazy`); the modules hold the rest.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from biped_pin._lazy import lazy_exports

if TYPE_CHECKING:
    from biped_pin.outputs.figures import FIGURES as FIGURES
    from biped_pin.outputs.figures import save_figures as save_figures
    from biped_pin.outputs.summary import Summary as Summary
    from biped_pin.outputs.summary import summarize as summarize

_EXPORTS: dict[str, str] = {
    "FIGURES": "biped_pin.outputs.figures",
    "Summary": "biped_pin.outputs.summary",
    "save_figures": "biped_pin.outputs.figures",
    "summarize": "biped_pin.outputs.summary",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
