"""Rigid-body dynamics: Pinocchio's terms (:mod:`.rigid_body`), the paper's closed form
(:mod:`.paper`; its leg parameters :mod:`.leg_params`, its entries as printed
:mod:`.paper_printed`) and the model check against it (:mod:`.verify`).

The names of the ``TYPE_CHECKING`` block are the public API, re-exported lazily
(:mod:`biped_pin._lazy`); the modules hold the rest.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from biped_pin._lazy import lazy_exports

if TYPE_CHECKING:
    from biped_pin.dynamics.rigid_body import coriolis_matrix as coriolis_matrix
    from biped_pin.dynamics.rigid_body import forward_dynamics as forward_dynamics
    from biped_pin.dynamics.rigid_body import forward_kinematics as forward_kinematics
    from biped_pin.dynamics.rigid_body import gravity as gravity
    from biped_pin.dynamics.rigid_body import inverse_dynamics as inverse_dynamics
    from biped_pin.dynamics.rigid_body import kinetic_energy as kinetic_energy
    from biped_pin.dynamics.rigid_body import mass_matrix as mass_matrix
    from biped_pin.dynamics.rigid_body import mass_matrix_derivative as mass_matrix_derivative
    from biped_pin.dynamics.rigid_body import nonlinear_effects as nonlinear_effects
    from biped_pin.dynamics.rigid_body import potential_energy as potential_energy
    from biped_pin.dynamics.rigid_body import total_energy as total_energy
    from biped_pin.dynamics.verify import verify_model as verify_model


__getattr__, __dir__, __all__ = lazy_exports(__name__, __file__)
