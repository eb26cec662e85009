"""Control: the joint-space laws, the Lyapunov certificate of eq. 29, the RK4 step check.

The names of the ``TYPE_CHECKING`` block are the public API, re-exported lazily
(:mod:`biped_pin._lazy`); the modules hold the rest.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from biped_pin._lazy import lazy_exports

if TYPE_CHECKING:
    from biped_pin.control.feedforward import FeedforwardTable as FeedforwardTable
    from biped_pin.control.feedforward import feedforward_table as feedforward_table
    from biped_pin.control.feedforward import inertial_torque as inertial_torque
    from biped_pin.control.gains import bandwidth_gains as bandwidth_gains
    from biped_pin.control.laws import PD as PD
    from biped_pin.control.laws import BoundController as BoundController
    from biped_pin.control.laws import ComputedTorque as ComputedTorque
    from biped_pin.control.laws import Controller as Controller
    from biped_pin.control.laws import GainLaw as GainLaw
    from biped_pin.control.laws import PDGravity as PDGravity
    from biped_pin.control.laws import TorqueLaw as TorqueLaw
    from biped_pin.control.laws import as_gain_matrix as as_gain_matrix
    from biped_pin.control.laws import bind_controller as bind_controller
    from biped_pin.control.laws import builtin_law as builtin_law
    from biped_pin.control.laws import make_controller as make_controller
    from biped_pin.control.laws import uses_stance_feedforward as uses_stance_feedforward
    from biped_pin.control.lyapunov import lyapunov_certificate as lyapunov_certificate
    from biped_pin.control.stability import check_rk4_step as check_rk4_step


__getattr__, __dir__, __all__ = lazy_exports(__name__, __file__)
