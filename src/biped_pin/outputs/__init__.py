"""Outputs of a run: the actuator-sizing summary and the figures.

The names of the ``TYPE_CHECKING`` block are the public API, re-exported lazily
(:mod:`biped_pin._lazy`); the modules hold the rest.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from biped_pin._lazy import lazy_exports

if TYPE_CHECKING:
    from biped_pin.outputs.figures import FIGURES as FIGURES
    from biped_pin.outputs.figures import save_figures as save_figures
    from biped_pin.outputs.statistics import summarize as summarize
    from biped_pin.outputs.summary import Summary as Summary


__getattr__, __dir__, __all__ = lazy_exports(__name__, __file__)
