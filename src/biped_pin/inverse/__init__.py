"""Inverse dynamics from gait-lab data: stance loads of walking, on the biped.

Kinematics (OpenSim IK ``.mot``/``.sto`` or CSV) and force plates (``.mot`` + ExternalLoads
``.xml``, or CSV) -> :func:`load_trial`; the biped scaled to the subject with a moving pelvis
-> :func:`inverse_dynamics` (joint moments extensor +, powers, pelvis residual, events);
:func:`sizing_table`; :func:`write_inverse_outputs` (``.sto``, CSV, ``.mat``, figures against
Schwartz 2008). Method and checks: ``docs/inverse.md``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from biped_pin._lazy import lazy_exports

if TYPE_CHECKING:
    from biped_pin.inverse.events import FootEvents as FootEvents
    from biped_pin.inverse.events import foot_events as foot_events
    from biped_pin.inverse.export import write_inverse_outputs as write_inverse_outputs
    from biped_pin.inverse.model import FloatingBiped as FloatingBiped
    from biped_pin.inverse.model import floating_biped as floating_biped
    from biped_pin.inverse.sizing import SizingRow as SizingRow
    from biped_pin.inverse.sizing import SizingTable as SizingTable
    from biped_pin.inverse.sizing import sizing_table as sizing_table
    from biped_pin.inverse.solve import InverseOptions as InverseOptions
    from biped_pin.inverse.solve import InverseResult as InverseResult
    from biped_pin.inverse.solve import inverse_dynamics as inverse_dynamics
    from biped_pin.inverse.solve import spatial_loads as spatial_loads
    from biped_pin.inverse.trial import FootLoad as FootLoad
    from biped_pin.inverse.trial import GaitTrial as GaitTrial
    from biped_pin.inverse.trial import load_trial as load_trial
    from biped_pin.inverse.trial import trial_from_tables as trial_from_tables

__getattr__, __dir__, __all__ = lazy_exports(__name__, __file__)
