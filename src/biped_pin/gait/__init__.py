"""Desired motions: quintic trajectories, normative gait references and their tables.

The names below are re-exported lazily (:mod:`biped_pin._lazy`); the modules hold the rest.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from biped_pin._lazy import lazy_exports

if TYPE_CHECKING:
    from biped_pin.gait.normative import FitQuality as FitQuality
    from biped_pin.gait.normative import GaitReference as GaitReference
    from biped_pin.gait.normative import GaitTable as GaitTable
    from biped_pin.gait.normative import check_cycles as check_cycles
    from biped_pin.gait.normative import fit_quality as fit_quality
    from biped_pin.gait.normative import gait_reference as gait_reference
    from biped_pin.gait.normative import gait_sources as gait_sources
    from biped_pin.gait.normative import load_gait_table as load_gait_table
    from biped_pin.gait.reference import SetPoint as SetPoint
    from biped_pin.gait.reference import as_reference as as_reference

_EXPORTS: dict[str, str] = {
    "FitQuality": "biped_pin.gait.normative",
    "GaitReference": "biped_pin.gait.normative",
    "GaitTable": "biped_pin.gait.normative",
    "SetPoint": "biped_pin.gait.reference",
    "as_reference": "biped_pin.gait.reference",
    "check_cycles": "biped_pin.gait.normative",
    "fit_quality": "biped_pin.gait.normative",
    "gait_reference": "biped_pin.gait.normative",
    "gait_sources": "biped_pin.gait.normative",
    "load_gait_table": "biped_pin.gait.normative",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
