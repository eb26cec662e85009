"""numba copies of the environment's laws, made from the very Python functions.

:mod:`biped_pin.environment.contact` and :mod:`biped_pin.environment.resistance` define each
law once, in plain Python (importing them imports no numba). This module compiles each of those
functions as it is (its own code object), with the laws it calls bound to their numba copies,
for the environment kernel (:mod:`biped_pin.fast._env_laws`); tests assert each copy gives the
Python definition's numbers (tests/test_environment_compiled.py).
"""

from __future__ import annotations

import types
from typing import Any

from numba import njit

from biped_pin.environment import contact as _contact
from biped_pin.environment import resistance as _resistance

__all__ = [
    "contact_forces",
    "hertz_energy",
    "hollars_friction",
    "hunt_crossley",
    "joint_friction",
    "riener_edrich",
    "stretch_reflex",
]


def _copy(fn: Any, **calls: Any) -> Any:
    """``njit`` of ``fn``'s own code with this module as its home (sealed in the package's
    cache) and the functions it calls replaced by ``calls`` (their numba copies)."""
    scope = dict(fn.__globals__, __name__=__name__, **calls)
    clone = types.FunctionType(fn.__code__, scope, fn.__name__, fn.__defaults__, fn.__closure__)
    clone.__qualname__ = fn.__qualname__
    clone.__doc__ = fn.__doc__
    return njit(cache=True, error_model="numpy")(clone)


hunt_crossley = _copy(_contact.hunt_crossley)
hertz_energy = _copy(_contact.hertz_energy)
hollars_friction = _copy(_contact.hollars_friction)
contact_forces = _copy(
    _contact.contact_forces, hunt_crossley=hunt_crossley, hollars_friction=hollars_friction
)
riener_edrich = _copy(_resistance.riener_edrich)
joint_friction = _copy(_resistance.joint_friction)
stretch_reflex = _copy(_resistance.stretch_reflex)
