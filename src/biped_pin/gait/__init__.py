"""Desired motions: quintic trajectories, the gait roles, normative gait references and tables, a
user's gait file (:mod:`~biped_pin.gait.files`, :mod:`~biped_pin.gait.trial`).

The names of the ``TYPE_CHECKING`` block are the public API, re-exported lazily
(:mod:`biped_pin._lazy`); the modules hold the rest.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from biped_pin._lazy import lazy_exports

if TYPE_CHECKING:
    from biped_pin.gait.files import GaitFile as GaitFile
    from biped_pin.gait.files import read_gait_file as read_gait_file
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
    from biped_pin.gait.trial import TrialReference as TrialReference
    from biped_pin.gait.trial import file_reference as file_reference


__getattr__, __dir__, __all__ = lazy_exports(__name__, __file__)
